// Internal to anamorph::io: a model file opened once — its size, its first bytes and, for a PLY,
// its parsed header — so that routing (load_model), the splat readers and the mesh readers detect
// the format once per load, and a reader that needs the whole file continues from what the probe
// read instead of reading it again.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "../core/huge_pages.h"
#include "ply_header.h"

namespace anamorph::io_detail {

struct FileProbe {
  std::filesystem::path path;
  uint64_t size = 0;
  std::string head;                 // the first bytes: up to 16, or what was read to find a PLY header
  std::optional<ply::Header> ply;   // set when the file starts with the PLY magic
  std::shared_ptr<std::FILE> file;  // still open, positioned just after `head`
};

// Throws IoError when the file is missing, not a regular file or unreadable, and FormatError when it
// starts with the PLY magic but its header is malformed (the message names the line).
FileProbe probe_file(const std::filesystem::path& path);

// A whole file in memory (no zero-initialisation of the buffer).
struct FileBytes {
  detail::ByteBuffer data;  // huge pages for a large file (core/huge_pages.h)
  size_t size = 0;
};
// The probed file's bytes: `head` followed by the rest, read from the probe's open handle (so the
// file is read once). Call at most once per probe. Throws IoError when the file shrank meanwhile.
FileBytes read_whole(const FileProbe& probe);

}  // namespace anamorph::io_detail
