// Reading the Inria 3DGS PLY (binary little/big endian and ASCII). Properties are found by name;
// every scalar type is accepted and converted to float; unknown vertex properties go to `extras`
// byte-exactly. Binary vertex rows are streamed from the file in 4 MiB blocks and decoded in
// parallel over row ranges, by an unrolled kernel for the standard all-float layout or else by a
// precomputed per-property copy plan (the reference the kernel is tested against).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

#include "anamorph/core/error.h"
#include "ply_elements.h"
#include "ply_extra_elements.h"
#include "splat_internal.h"

namespace anamorph::splat_detail {

namespace {

using ply::Type;

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw FormatError("splat PLY '" + path.string() + "': " + what);
}

// Where one vertex property goes.
struct Field {
  size_t src_off = 0;  // byte offset within a binary row
  size_t prop = 0;     // property index in the vertex element
  Type type = Type::kFloat32;
  float* base = nullptr;  // float target: base[row * stride]; null for extras
  size_t stride = 0;
  int extra = -1;  // index into cloud.extras
};

// A run of consecutive binary fields with consecutive float targets.
struct Run {
  size_t src_off;
  Type type;
  float* base;
  size_t stride;
  size_t count;
};

struct Plan {
  std::vector<Field> fields;  // in file order
  int sh_degree = 0;
  bool normals = false;
};

// Maps vertex properties to the cloud's arrays; throws for non-splat or inconsistent layouts.
Plan make_plan(const std::filesystem::path& path, const ply::Header& h, const ply::Element& v) {
  Plan plan;
  std::vector<int> rest_index(v.properties.size(), -1);
  size_t rest_count = 0;
  for (size_t i = 0; i < v.properties.size(); ++i) {
    const auto& p = v.properties[i];
    if (p.is_list) fail(path, "vertex property '" + p.name + "' is a list; splat PLYs hold scalars");
    for (size_t j = 0; j < i; ++j)
      if (v.properties[j].name == p.name) fail(path, "vertex property '" + p.name + "' appears twice");
    if (p.name.rfind("f_rest_", 0) == 0) {
      int k = -1;
      const char* b = p.name.data() + 7;
      const char* e = p.name.data() + p.name.size();
      const auto r = std::from_chars(b, e, k);
      if (r.ec == std::errc() && r.ptr == e && k >= 0) {
        rest_index[i] = k;
        ++rest_count;
      }
    }
  }
  const bool xyz = v.find("x") >= 0 && v.find("y") >= 0 && v.find("z") >= 0;
  if (!xyz) {
    std::string missing;
    for (const char* n : {"x", "y", "z"})
      if (v.find(n) < 0) missing += std::string(missing.empty() ? "" : ", ") + n;
    fail(path, "vertex element lacks the required position properties (" + missing + ")");
  }
  if (v.find("scale_0") < 0 && v.find("rot_0") < 0 && v.find("opacity") < 0) {
    std::string others;
    for (const auto& e : h.elements)
      if (e.name != "vertex") others += " '" + e.name + "'";
    fail(path,
         "not a Gaussian-splat file: the vertex element has no scale_*/rot_*/opacity "
         "properties (a mesh or point-cloud PLY?" +
             (others.empty() ? std::string() : " other elements:" + others) + ")");
  }
  std::string missing;
  for (const char* n : {"f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2", "rot_0",
                        "rot_1", "rot_2", "rot_3"})
    if (v.find(n) < 0) missing += std::string(missing.empty() ? "" : ", ") + n;
  if (!missing.empty()) fail(path, "vertex element lacks required Gaussian properties: " + missing);

  plan.sh_degree = sh_degree_for_rest_count(rest_count);
  if (plan.sh_degree < 0)
    fail(path, "has " + std::to_string(rest_count) +
                   " f_rest_* properties; expected 0, 9, 24 or 45 (SH degree 0–3)");
  for (size_t i = 0; i < v.properties.size(); ++i)
    if (rest_index[i] >= static_cast<int>(rest_count))
      fail(path, "f_rest indices are not contiguous: found '" + v.properties[i].name + "' among " +
                     std::to_string(rest_count) + " f_rest properties");
  plan.normals = v.find("nx") >= 0 && v.find("ny") >= 0 && v.find("nz") >= 0;

  size_t off = 0;
  for (size_t i = 0; i < v.properties.size(); ++i) {
    Field f;
    f.prop = i;
    f.src_off = off;
    f.type = v.properties[i].type;
    off += ply::type_size(f.type);
    plan.fields.push_back(f);
  }
  return plan;
}

// Points the plan's fields at the (already sized) cloud arrays; unknown properties become extras.
void bind_plan(Plan& plan, const ply::Element& v, SplatCloud& c) {
  const size_t n = c.size();
  const size_t rest_per_channel = static_cast<size_t>(sh_coeff_count(plan.sh_degree) - 1);
  auto bind = [](Field& f, auto& m, size_t col) {
    f.base = m.size() > 0 ? m.data() + col : nullptr;  // an empty matrix's data() is null: no offset on it
    f.stride = static_cast<size_t>(m.cols());
  };
  for (auto& f : plan.fields) {
    const auto& p = v.properties[f.prop];
    const std::string& nm = p.name;
    if (nm == "x" || nm == "y" || nm == "z")
      bind(f, c.positions, static_cast<size_t>(nm[0] - 'x'));
    else if (plan.normals && (nm == "nx" || nm == "ny" || nm == "nz"))
      bind(f, c.normals, static_cast<size_t>(nm[1] - 'x'));
    else if (nm.size() == 6 && nm.rfind("f_dc_", 0) == 0 && nm[5] >= '0' && nm[5] <= '2')
      bind(f, c.sh_dc, static_cast<size_t>(nm[5] - '0'));
    else if (nm == "opacity") {
      f.base = c.opacity_logits.data();
      f.stride = 1;
    } else if (nm.size() == 7 && nm.rfind("scale_", 0) == 0 && nm[6] >= '0' && nm[6] <= '2')
      bind(f, c.log_scales, static_cast<size_t>(nm[6] - '0'));
    else if (nm.size() == 5 && nm.rfind("rot_", 0) == 0 && nm[4] >= '0' && nm[4] <= '3')
      bind(f, c.rotations, static_cast<size_t>(nm[4] - '0'));
    else {
      int k = -1;
      if (nm.rfind("f_rest_", 0) == 0) {
        const auto r = std::from_chars(nm.data() + 7, nm.data() + nm.size(), k);
        if (r.ec != std::errc() || r.ptr != nm.data() + nm.size()) k = -1;
      }
      if (k >= 0) {
        // File: channel-major (all red coefficients, then green, then blue). Memory:
        // coefficient-major.
        const size_t ch = static_cast<size_t>(k) / rest_per_channel;
        const size_t coeff = static_cast<size_t>(k) % rest_per_channel;  // coefficient index − 1
        bind(f, c.sh_rest, 3 * coeff + ch);
      } else {
        ExtraProperty e;
        e.name = nm;
        e.type = p.type_text;
        e.bytes.resize(n * ply::type_size(p.type));
        f.extra = static_cast<int>(c.extras.size());
        c.extras.push_back(std::move(e));
      }
    }
  }
}

std::vector<Run> make_runs(const Plan& plan) {
  std::vector<Run> runs;
  for (const auto& f : plan.fields) {
    if (!f.base) continue;
    if (!runs.empty()) {
      Run& r = runs.back();
      const size_t ts = ply::type_size(r.type);
      if (r.type == f.type && r.stride == f.stride && r.src_off + r.count * ts == f.src_off &&
          r.base + r.count == f.base) {
        ++r.count;
        continue;
      }
    }
    runs.push_back(Run{f.src_off, f.type, f.base, f.stride, 1});
  }
  return runs;
}

inline void swap_bytes(uint8_t* p, size_t n) { std::reverse(p, p + n); }

// The standard Inria layout (all float, file order x y z [nx ny nz] f_dc f_rest opacity scale rot,
// no extras, host byte order): a fully unrolled row copy per SH degree.
bool is_standard_layout(const Plan& plan, const ply::Element& v, bool swap) {
  if (swap) return false;
  std::vector<std::string> names = {"x", "y", "z"};
  if (plan.normals) names.insert(names.end(), {"nx", "ny", "nz"});
  for (int i = 0; i < 3; ++i) names.push_back("f_dc_" + std::to_string(i));
  for (int i = 0; i < 3 * (sh_coeff_count(plan.sh_degree) - 1); ++i)
    names.push_back("f_rest_" + std::to_string(i));
  names.push_back("opacity");
  for (int i = 0; i < 3; ++i) names.push_back("scale_" + std::to_string(i));
  for (int i = 0; i < 4; ++i) names.push_back("rot_" + std::to_string(i));
  if (names.size() != v.properties.size()) return false;
  for (size_t i = 0; i < names.size(); ++i)
    if (v.properties[i].name != names[i] || v.properties[i].type != Type::kFloat32) return false;
  return true;
}

template <int kDegree, bool kNormals>
void decode_standard_rows(const uint8_t* body, SplatCloud& c, size_t first, size_t rows) {
  constexpr int kPer = (kDegree + 1) * (kDegree + 1) - 1;  // f_rest per channel
  constexpr size_t kFloats = (kNormals ? 17 : 14) + 3 * kPer;
  float* pos = c.positions.data();
  float* nrm = c.normals.data();
  float* dc = c.sh_dc.data();
  float* rest = c.sh_rest.data();
  float* op = c.opacity_logits.data();
  float* sc = c.log_scales.data();
  float* rot = c.rotations.data();
  tbb::parallel_for(tbb::blocked_range<size_t>(0, rows, 2048), [&](const tbb::blocked_range<size_t>& rg) {
    for (size_t j = rg.begin(); j != rg.end(); ++j) {
      float r[kFloats];
      std::memcpy(r, body + j * kFloats * 4, sizeof(r));
      const size_t i = first + j;
      const float* p = r;
      std::memcpy(pos + 3 * i, p, 12);
      p += 3;
      if constexpr (kNormals) {
        std::memcpy(nrm + 3 * i, p, 12);
        p += 3;
      }
      std::memcpy(dc + 3 * i, p, 12);
      p += 3;
      if constexpr (kPer > 0) {
        float* d = rest + 3 * kPer * i;
        for (int k = 0; k < kPer; ++k)
          for (int ch = 0; ch < 3; ++ch) d[3 * k + ch] = p[ch * kPer + k];
      }
      p += 3 * kPer;
      op[i] = *p++;
      std::memcpy(sc + 3 * i, p, 12);
      std::memcpy(rot + 4 * i, p + 3, 16);
    }
  });
}

void decode_standard(int degree, bool normals, const uint8_t* body, SplatCloud& c, size_t first,
                     size_t rows) {
  switch (degree * 2 + (normals ? 1 : 0)) {
    case 0:
      return decode_standard_rows<0, false>(body, c, first, rows);
    case 1:
      return decode_standard_rows<0, true>(body, c, first, rows);
    case 2:
      return decode_standard_rows<1, false>(body, c, first, rows);
    case 3:
      return decode_standard_rows<1, true>(body, c, first, rows);
    case 4:
      return decode_standard_rows<2, false>(body, c, first, rows);
    case 5:
      return decode_standard_rows<2, true>(body, c, first, rows);
    case 6:
      return decode_standard_rows<3, false>(body, c, first, rows);
    default:
      return decode_standard_rows<3, true>(body, c, first, rows);
  }
}

// Decodes `rows` binary rows starting at cloud row `first`; `body` points at that row's bytes.
void decode_binary(const Plan& plan, const ply::Element& v, const uint8_t* body, SplatCloud& c, bool swap,
                   size_t first, size_t rows) {
  if (is_standard_layout(plan, v, swap))
    return decode_standard(plan.sh_degree, plan.normals, body, c, first, rows);
  const std::vector<Run> runs = make_runs(plan);
  const size_t row_bytes = v.row_bytes();
  std::vector<Field> extras;
  for (const auto& f : plan.fields)
    if (f.extra >= 0) extras.push_back(f);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, rows, 2048), [&](const tbb::blocked_range<size_t>& rg) {
    for (size_t j = rg.begin(); j != rg.end(); ++j) {
      const uint8_t* row = body + j * row_bytes;
      const size_t i = first + j;
      for (const Run& r : runs) {
        float* dst = r.base + i * r.stride;
        const uint8_t* src = row + r.src_off;
        if (r.type == Type::kFloat32 && !swap) {
          if (r.count == 1)
            std::memcpy(dst, src, 4);
          else
            std::memcpy(dst, src, 4 * r.count);
        } else if (r.type == Type::kFloat32) {
          for (size_t k = 0; k < r.count; ++k) {
            uint8_t b[4] = {src[4 * k + 3], src[4 * k + 2], src[4 * k + 1], src[4 * k]};
            std::memcpy(dst + k, b, 4);
          }
        } else {
          const size_t ts = ply::type_size(r.type);
          for (size_t k = 0; k < r.count; ++k)
            dst[k] = static_cast<float>(ply::read_as_double(src + k * ts, r.type, swap));
        }
      }
      for (const Field& f : extras) {
        const size_t ts = ply::type_size(f.type);
        uint8_t* dst = c.extras[static_cast<size_t>(f.extra)].bytes.data() + i * ts;
        std::memcpy(dst, row + f.src_off, ts);
        if (swap) swap_bytes(dst, ts);
      }
    }
  });
}

// Streams the vertex rows of a binary file through a fixed buffer: no copy of the whole file, and
// the decode of each block runs while its bytes are still in cache.
void stream_binary(const std::filesystem::path& path, const Plan& plan, const ply::Element& v, size_t begin,
                   SplatCloud& c, bool swap) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw IoError("cannot open '" + path.string() + "'");
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  if (fseeko(f, static_cast<off_t>(begin), SEEK_SET) != 0)
    throw IoError("cannot seek in '" + path.string() + "'");
  const size_t row_bytes = v.row_bytes();
  const size_t n = c.size();
  const size_t block_rows = std::max<size_t>(1, (size_t{4} << 20) / std::max<size_t>(row_bytes, 1));
  std::unique_ptr<uint8_t[]> buf(new uint8_t[block_rows * row_bytes + 1]);
  for (size_t first = 0; first < n; first += block_rows) {
    const size_t rows = std::min(block_rows, n - first);
    const size_t want = rows * row_bytes;
    if (std::fread(buf.get(), 1, want, f) != want)
      fail(path, "file ended while reading vertex rows " + std::to_string(first) + ".." +
                     std::to_string(first + rows) + " (changed while being read?)");
    decode_binary(plan, v, buf.get(), c, swap, first, rows);
  }
}

// Bytes [offset, offset + count) of the file.
std::vector<uint8_t> read_file_range(const std::filesystem::path& path, size_t offset, size_t count) {
  std::vector<uint8_t> out(count);
  if (count == 0) return out;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw IoError("cannot open '" + path.string() + "'");
  const bool ok =
      fseeko(f, static_cast<off_t>(offset), SEEK_SET) == 0 && std::fread(out.data(), 1, count, f) == count;
  std::fclose(f);
  if (!ok)
    fail(path, "file ended while reading bytes " + std::to_string(offset) + ".." +
                   std::to_string(offset + count) + " (changed while being read?)");
  return out;
}

// ---- ASCII ----

// The vertex rows (scalars only: make_plan refuses lists), one field per property.
void decode_ascii(const Plan& plan, const ply::Element& v, ply::AsciiCursor& cur, SplatCloud& c,
                  const ply::ErrorPrefix& err) {
  ply::read_ascii_rows(
      v, cur, err,
      [&](uint64_t row, size_t prop, std::string_view tok) {
        const Field& f = plan.fields[prop];
        const auto i = static_cast<size_t>(row);
        float* dst = f.base ? f.base + i * f.stride : nullptr;
        uint8_t* bytes = nullptr;
        if (f.extra >= 0)
          bytes = c.extras[static_cast<size_t>(f.extra)].bytes.data() + i * ply::type_size(f.type);
        if (!ply::parse_ascii_value(tok, f.type, dst, bytes))
          err.fail("invalid value '" + std::string(tok.substr(0, 40)) + "' for property '" +
                   v.properties[prop].name + "' at vertex row " + std::to_string(i));
      },
      [](uint64_t, size_t, const std::vector<std::string_view>&) {});
}

}  // namespace

bool can_stream_ply(const ply::Header& h) {
  if (h.encoding == PlyEncoding::kAscii) return false;
  for (const auto& e : h.elements) {
    if (e.name == "vertex") return true;
    if (e.has_lists()) return false;
  }
  return false;
}

SplatCloud read_ply(const std::filesystem::path& path, const FileBytes* bytes, uint64_t file_size,
                    const ply::Header& h, SplatReadInfo* info) {
  const int vi = h.find("vertex");
  if (vi < 0) fail(path, "has no 'vertex' element (not a splat file)");
  const auto vertex = static_cast<size_t>(vi);
  const ply::Element& v = h.elements[vertex];
  Plan plan = make_plan(path, h, v);
  const uint8_t* data = bytes ? bytes->data.data() : nullptr;
  const size_t size = bytes ? bytes->size : static_cast<size_t>(file_size);
  if (!bytes && !can_stream_ply(h)) fail(path, "internal: this layout needs the whole file in memory");
  const ply::ErrorPrefix err{"splat PLY '" + path.string() + "': "};

  // The other elements are kept (SplatCloud::extra_elements), in file order.
  SplatCloud cloud;
  std::vector<ExtraElement> others(h.elements.size() - 1);
  const auto other = [&](size_t e) -> ExtraElement& { return others[e < vertex ? e : e - 1]; };
  if (h.encoding == PlyEncoding::kAscii) {
    ply::AsciiCursor cur{reinterpret_cast<const char*>(data) + h.body_offset,
                         reinterpret_cast<const char*>(data) + size};
    for (size_t e = 0; e < vertex; ++e) ply::read_extra_element_ascii(h.elements[e], cur, err, other(e));
    // Refuse lying counts before allocating anything.
    ply::check_ascii_rows_fit(v, cur.remaining(), err);
    cloud.resize(static_cast<size_t>(v.count), plan.sh_degree, plan.normals);
    bind_plan(plan, v, cloud);
    decode_ascii(plan, v, cur, cloud, err);
    for (size_t e = vertex + 1; e < h.elements.size(); ++e)
      ply::read_extra_element_ascii(h.elements[e], cur, err, other(e));
    if (!cur.next().empty()) info->warnings.push_back("trailing data after the last element was ignored");
  } else {
    const bool file_le = h.encoding == PlyEncoding::kBinaryLittleEndian;
    const bool swap = file_le != ply::host_is_little_endian();
    size_t begin = h.body_offset;
    for (size_t e = 0; e < vertex; ++e) begin = ply::binary_element_end(h, e, data, size, begin, path);
    const size_t end = ply::binary_element_end(h, vertex, data, size, begin, path);
    // Streamed: the bytes around the vertex rows are read on their own (elements before the vertices
    // have fixed rows there, so `begin` is known without them; after them the whole tail is read).
    std::vector<uint8_t> head, tail;
    const uint8_t* head_data = data ? data + h.body_offset : nullptr;
    const uint8_t* tail_data = data ? data + end : nullptr;
    if (!data) {
      head = read_file_range(path, h.body_offset, begin - h.body_offset);
      tail = read_file_range(path, end, size - end);
      head_data = head.data();
      tail_data = tail.data();
    }
    size_t off = 0;
    for (size_t e = 0; e < vertex; ++e)
      off = ply::read_extra_element_binary(h.elements[e], head_data, begin - h.body_offset, off, swap, err,
                                           other(e));
    cloud.resize(static_cast<size_t>(v.count), plan.sh_degree, plan.normals);
    bind_plan(plan, v, cloud);
    if (data)
      decode_binary(plan, v, data + begin, cloud, swap, 0, cloud.size());
    else
      stream_binary(path, plan, v, begin, cloud, swap);
    off = 0;
    for (size_t e = vertex + 1; e < h.elements.size(); ++e)
      off = ply::read_extra_element_binary(h.elements[e], tail_data, size - end, off, swap, err, other(e));
    if (off < size - end)
      info->warnings.push_back(std::to_string(size - end - off) + " trailing bytes after the last element");
  }
  cloud.ply_comments = h.comments;
  cloud.extra_elements = std::move(others);
  cloud.extra_elements_before = vertex;
  return cloud;
}

}  // namespace anamorph::splat_detail
