// Writing the Inria 3DGS PLY. The header is written exactly as the reference 3DGS code (plyfile)
// writes it, so reading a standard file and writing it again reproduces it byte for byte.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <charconv>
#include <cstring>
#include <fstream>
#include <memory>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "ply_extra_elements.h"
#include "splat_internal.h"

namespace anamorph {

namespace {

using ply::Type;

struct ExtraLayout {
  Type type;
  size_t size;
};

// Validates the cloud's shapes and returns the extras' parsed types.
std::vector<ExtraLayout> check_cloud(const std::filesystem::path& path, const SplatCloud& c) {
  splat_detail::check_cloud_shape(path, c);
  const std::string where = "cannot write '" + path.string() + "': ";
  std::vector<ExtraLayout> out;
  for (const auto& e : c.extras) {
    const auto t = ply::parse_type(e.type);
    if (!t) throw InputError(where + "extra property '" + e.name + "' has unknown type '" + e.type + "'");
    const size_t ts = ply::type_size(*t);
    if (e.bytes.size() != c.size() * ts)
      throw InputError(where + "extra property '" + e.name + "' holds " + std::to_string(e.bytes.size()) +
                       " bytes, expected " + std::to_string(c.size() * ts));
    if (e.name.empty() || e.name.find_first_of(" \t\r\n") != std::string::npos)
      throw InputError(where + "extra property name '" + e.name + "' is empty or has spaces");
    out.push_back({*t, ts});
  }
  if (c.extra_elements_before > c.extra_elements.size())
    throw InputError(where + "extra_elements_before (" + std::to_string(c.extra_elements_before) +
                     ") exceeds the " + std::to_string(c.extra_elements.size()) + " extra elements");
  for (const auto& x : c.extra_elements) ply::check_extra_element(path, x);
  for (const auto& line : c.ply_comments)
    if (line.find_first_of("\r\n") != std::string::npos ||
        (line.rfind("comment", 0) != 0 && line.rfind("obj_info", 0) != 0))
      throw InputError(where + "PLY comment '" + line.substr(0, 40) +
                       "' does not start with 'comment' or 'obj_info' or spans lines");
  return out;
}

std::string make_header(const SplatCloud& c, PlyEncoding enc) {
  std::string h = "ply\nformat ";
  h += enc == PlyEncoding::kAscii             ? "ascii"
       : enc == PlyEncoding::kBinaryBigEndian ? "binary_big_endian"
                                              : "binary_little_endian";
  h += " 1.0\n";
  for (const auto& line : c.ply_comments) h += line + "\n";
  for (size_t e = 0; e < c.extra_elements_before; ++e) h += ply::extra_element_header(c.extra_elements[e]);
  h += "element vertex " + std::to_string(c.size()) + "\n";
  auto prop = [&](const std::string& name) { h += "property float " + name + "\n"; };
  for (const char* n : {"x", "y", "z"}) prop(n);
  if (c.normals.rows() != 0)
    for (const char* n : {"nx", "ny", "nz"}) prop(n);
  for (int i = 0; i < 3; ++i) prop("f_dc_" + std::to_string(i));
  for (Eigen::Index i = 0; i < c.sh_rest.cols(); ++i) prop("f_rest_" + std::to_string(i));
  prop("opacity");
  for (int i = 0; i < 3; ++i) prop("scale_" + std::to_string(i));
  for (int i = 0; i < 4; ++i) prop("rot_" + std::to_string(i));
  for (const auto& e : c.extras) h += "property " + e.type + " " + e.name + "\n";
  for (size_t e = c.extra_elements_before; e < c.extra_elements.size(); ++e)
    h += ply::extra_element_header(c.extra_elements[e]);
  h += "end_header\n";
  return h;
}

// Float sources of one row, in file order: pointer to the first value and element stride.
struct Source {
  const float* base;
  size_t stride;
};

std::vector<Source> float_sources(const SplatCloud& c) {
  std::vector<Source> s;
  auto cols = [&](const auto& m) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) s.push_back({m.data() + j, static_cast<size_t>(m.cols())});
  };
  cols(c.positions);
  if (c.normals.rows() != 0) cols(c.normals);
  cols(c.sh_dc);
  // Memory: coefficient-major (column 3·(k−1)+ch). File: channel-major (f_rest_{ch·(K−1) + k−1}).
  const size_t per = static_cast<size_t>(sh_coeff_count(c.sh_degree) - 1);
  for (size_t ch = 0; ch < 3; ++ch)
    for (size_t k = 0; k < per; ++k)
      s.push_back({c.sh_rest.data() + 3 * k + ch, static_cast<size_t>(c.sh_rest.cols())});
  s.push_back({c.opacity_logits.data(), 1});
  cols(c.log_scales);
  cols(c.rotations);
  return s;
}

size_t binary_row_bytes(const std::vector<Source>& src, const std::vector<ExtraLayout>& extras) {
  size_t row = 4 * src.size();
  for (const auto& e : extras) row += e.size;
  return row;
}

// Encodes rows [first, first + rows) into out (row_bytes each), in parallel.
void encode_binary_rows(const SplatCloud& c, const std::vector<Source>& src,
                        const std::vector<ExtraLayout>& extras, bool swap, size_t first, size_t rows,
                        uint8_t* out) {
  const size_t row = binary_row_bytes(src, extras);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, rows, 2048), [&](const tbb::blocked_range<size_t>& rg) {
    for (size_t j = rg.begin(); j != rg.end(); ++j) {
      const size_t i = first + j;
      uint8_t* p = out + j * row;
      for (const Source& s : src) {
        std::memcpy(p, s.base + i * s.stride, 4);
        if (swap) std::reverse(p, p + 4);
        p += 4;
      }
      for (size_t e = 0; e < extras.size(); ++e) {
        const size_t ts = extras[e].size;
        std::memcpy(p, c.extras[e].bytes.data() + i * ts, ts);
        if (swap) std::reverse(p, p + ts);
        p += ts;
      }
    }
  });
}

void append_float(std::string& out, float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);  // shortest round-trip form
  out.append(buf, r.ptr);
}

std::string encode_ascii(const SplatCloud& c, const std::vector<ExtraLayout>& extras) {
  const std::vector<Source> src = float_sources(c);
  std::string out;
  out.reserve(c.size() * (src.size() * 12 + extras.size() * 8));
  for (size_t i = 0; i < c.size(); ++i) {
    bool first = true;
    for (const Source& s : src) {
      if (!first) out += ' ';
      first = false;
      append_float(out, s.base[i * s.stride]);
    }
    for (size_t e = 0; e < extras.size(); ++e) {
      out += ' ';
      ply::append_ascii_value(out, c.extras[e].bytes.data() + i * extras[e].size, extras[e].type);
    }
    out += '\n';
  }
  return out;
}

void write_or_throw(std::ofstream& out, const std::filesystem::path& tmp, const char* data, size_t n) {
  out.write(data, static_cast<std::streamsize>(n));
  if (!out) throw IoError("cannot write '" + tmp.string() + "' (disk full?)");
}

}  // namespace

void write_splats_ply(const std::filesystem::path& path, const SplatCloud& cloud,
                      const PlyWriteOptions& options) {
  const std::vector<ExtraLayout> extras = check_cloud(path, cloud);
  const std::string header = make_header(cloud, options.encoding);
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError("cannot open '" + tmp.string() + "' for writing");
    write_or_throw(out, tmp, header.data(), header.size());
    // The other elements' rows, before or after the vertex rows (SplatCloud::extra_elements).
    const auto write_elements = [&](size_t first, size_t last) {
      std::string rows;
      for (size_t e = first; e < last; ++e) {
        if (options.encoding == PlyEncoding::kAscii)
          ply::append_extra_element_ascii(rows, cloud.extra_elements[e]);
        else
          ply::append_extra_element_binary(
              rows, cloud.extra_elements[e],
              (options.encoding == PlyEncoding::kBinaryLittleEndian) != ply::host_is_little_endian());
      }
      write_or_throw(out, tmp, rows.data(), rows.size());
    };
    write_elements(0, cloud.extra_elements_before);
    if (options.encoding == PlyEncoding::kAscii) {
      const std::string body = encode_ascii(cloud, extras);
      write_or_throw(out, tmp, body.data(), body.size());
    } else {
      // Encoded and written in blocks of about 4 MiB: no second full-size copy of the cloud.
      const bool swap =
          (options.encoding == PlyEncoding::kBinaryLittleEndian) != ply::host_is_little_endian();
      const std::vector<Source> src = float_sources(cloud);
      const size_t row = binary_row_bytes(src, extras);
      const size_t block = std::max<size_t>(1, (size_t{4} << 20) / row);
      std::unique_ptr<uint8_t[]> buf(new uint8_t[block * row]);
      for (size_t first = 0; first < cloud.size(); first += block) {
        const size_t rows = std::min(block, cloud.size() - first);
        encode_binary_rows(cloud, src, extras, swap, first, rows, buf.get());
        write_or_throw(out, tmp, reinterpret_cast<const char*>(buf.get()), rows * row);
      }
    }
    write_elements(cloud.extra_elements_before, cloud.extra_elements.size());
    out.flush();
    if (!out) throw IoError("cannot write '" + tmp.string() + "' (disk full?)");
  });
}

}  // namespace anamorph
