// Looking at a model file once (see src/io/file_probe.h).
#include "file_probe.h"

#include <algorithm>
#include <cstring>
#include <system_error>

#include "anamorph/core/error.h"

namespace anamorph::io_detail {

namespace fs = std::filesystem;

namespace {

// Appends up to n bytes from f to s; returns how many came.
size_t append(std::FILE* f, std::string& s, size_t n) {
  const size_t old = s.size();
  s.resize(old + n);
  const size_t got = std::fread(s.data() + old, 1, n, f);
  s.resize(old + got);
  return got;
}

}  // namespace

FileProbe probe_file(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("cannot open '" + path.string() + "': no such file");
  if (!fs::is_regular_file(path, ec))
    throw IoError("cannot open '" + path.string() + "': not a regular file");
  FileProbe p;
  p.path = path;
  p.size = fs::file_size(path, ec);
  if (ec) throw IoError("cannot stat '" + path.string() + "': " + ec.message());
  p.file.reset(std::fopen(path.c_str(), "rb"), [](std::FILE* f) {
    if (f) std::fclose(f);
  });
  if (!p.file) throw IoError("cannot open '" + path.string() + "'");
  append(p.file.get(), p.head, 16);
  if (!ply::has_ply_magic(reinterpret_cast<const uint8_t*>(p.head.data()), p.head.size())) return p;
  // Read on until the header's end, in small steps so that little of the body is read ahead (the
  // streaming splat reader reads the body itself); bounded, since parse_header refuses longer
  // headers.
  constexpr size_t kChunk = 16 << 10;
  size_t searched = 0;
  while (true) {
    const size_t at = p.head.find("\nend_header", searched);
    if (at != std::string::npos && p.head.find('\n', at + 1) != std::string::npos) break;
    if (p.head.size() > ply::kMaxHeaderBytes) break;
    searched = at != std::string::npos ? at : p.head.size() - std::min<size_t>(p.head.size(), 11);
    if (append(p.file.get(), p.head, kChunk) == 0) break;  // end of file
  }
  p.ply = ply::parse_header(reinterpret_cast<const uint8_t*>(p.head.data()), p.head.size(), path);
  return p;
}

FileBytes read_whole(const FileProbe& probe) {
  const size_t size = static_cast<size_t>(std::max<uint64_t>(probe.size, probe.head.size()));
  FileBytes out;
  out.data = detail::ByteBuffer(size);
  std::memcpy(out.data.data(), probe.head.data(), probe.head.size());
  const size_t rest = size - probe.head.size();
  const size_t got = rest ? std::fread(out.data.data() + probe.head.size(), 1, rest, probe.file.get()) : 0;
  if (got != rest)
    throw IoError("cannot read '" + probe.path.string() + "': got " +
                  std::to_string(probe.head.size() + got) + " of " + std::to_string(size) +
                  " bytes (changed while being read?)");
  out.size = size;
  return out;
}

}  // namespace anamorph::io_detail
