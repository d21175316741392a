// PLY meshes (see src/io/mesh_ply.h). The body is walked element by element in file order; every
// count is checked against the bytes left before anything is allocated for it, so a lying header is
// a FormatError, never a large allocation or a long loop.
#include "mesh_ply.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "anamorph/core/error.h"
#include "ply_elements.h"

namespace anamorph::mesh_detail {

namespace fs = std::filesystem;

namespace {

using ply::Type;

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
  throw FormatError("cannot read mesh '" + path.string() + "': " + what);
}

bool is_float(Type t) { return t == Type::kFloat32 || t == Type::kFloat64; }

// Where a vertex property goes.
enum class Slot : uint8_t { kNone, kPos, kNormal, kColor, kUv };
struct Target {
  Slot slot = Slot::kNone;
  int col = 0;
};

struct VertexLayout {
  std::vector<Target> targets;  // per vertex property
  bool normals = false, colors = false, alpha = false, uvs = false;
};

int find_scalar(const ply::Element& e, std::initializer_list<const char*> names) {
  for (const char* n : names) {
    const int i = e.find(n);
    if (i >= 0 && !e.properties[static_cast<size_t>(i)].is_list) return i;
  }
  return -1;
}

VertexLayout vertex_layout(const ply::Element& v) {
  VertexLayout l;
  l.targets.resize(v.properties.size());
  auto set = [&](int i, Slot s, int col) {
    if (i >= 0) l.targets[static_cast<size_t>(i)] = {s, col};
  };
  const int x = find_scalar(v, {"x"}), y = find_scalar(v, {"y"}), z = find_scalar(v, {"z"});
  set(x, Slot::kPos, 0), set(y, Slot::kPos, 1), set(z, Slot::kPos, 2);
  const int nx = find_scalar(v, {"nx"}), ny = find_scalar(v, {"ny"}), nz = find_scalar(v, {"nz"});
  if (nx >= 0 && ny >= 0 && nz >= 0) {
    l.normals = true;
    set(nx, Slot::kNormal, 0), set(ny, Slot::kNormal, 1), set(nz, Slot::kNormal, 2);
  }
  const int r = find_scalar(v, {"red", "r"}), g = find_scalar(v, {"green", "g"}),
            b = find_scalar(v, {"blue", "b"}), a = find_scalar(v, {"alpha", "a"});
  if (r >= 0 && g >= 0 && b >= 0) {
    l.colors = true;
    l.alpha = a >= 0;
    set(r, Slot::kColor, 0), set(g, Slot::kColor, 1), set(b, Slot::kColor, 2), set(a, Slot::kColor, 3);
  }
  const int u = find_scalar(v, {"s", "u", "texture_u", "texture_s"});
  const int t = find_scalar(v, {"t", "v", "texture_v", "texture_t"});
  if (u >= 0 && t >= 0) {
    l.uvs = true;
    set(u, Slot::kUv, 0), set(t, Slot::kUv, 1);
  }
  return l;
}

// Colour channels: integers scaled by their type's maximum (negative ones clamp to 0), floats as
// stored (assimp's convention for the common types).
float color_value(double v, Type t) {
  switch (t) {
    case Type::kUInt8:
      return static_cast<float>(v / 255.0);
    case Type::kUInt16:
      return static_cast<float>(v / 65535.0);
    case Type::kUInt32:
      return static_cast<float>(v / 4294967295.0);
    case Type::kInt8:
      return static_cast<float>(std::max(0.0, v / 127.0));
    case Type::kInt16:
      return static_cast<float>(std::max(0.0, v / 32767.0));
    case Type::kInt32:
      return static_cast<float>(std::max(0.0, v / 2147483647.0));
    default:
      return static_cast<float>(v);
  }
}

int face_list_index(const ply::Element& f) {
  for (const char* n : {"vertex_indices", "vertex_index"}) {
    const int i = f.find(n);
    if (i >= 0 && f.properties[static_cast<size_t>(i)].is_list) return i;
  }
  return -1;
}

// What was read, before it is checked and turned into a TriMesh.
struct Raw {
  std::vector<float> pos, normals, colors, uvs;  // row-major, 3/3/4/2 per vertex
  std::vector<std::array<int64_t, 3>> tris;
  uint64_t vertex_count = 0;
  uint64_t short_faces = 0;  // fewer than 3 corners
  uint64_t max_index_seen = 0;
  bool has_vertices = false;
};

void size_vertex_arrays(const ply::ErrorPrefix& err, Raw& raw, const VertexLayout& l, uint64_t n) {
  if (n > static_cast<uint64_t>(std::numeric_limits<int>::max()))
    err.fail(std::to_string(n) + " vertices are more than a mesh can index");
  raw.vertex_count = n;
  raw.has_vertices = true;
  const auto sz = static_cast<size_t>(n);
  raw.pos.assign(3 * sz, 0.f);
  if (l.normals) raw.normals.assign(3 * sz, 0.f);
  if (l.colors) raw.colors.assign(4 * sz, 1.f);  // alpha stays 1 when absent
  if (l.uvs) raw.uvs.assign(2 * sz, 0.f);
}

void store_vertex_value(Raw& raw, const Target& t, Type type, size_t row, double v) {
  switch (t.slot) {
    case Slot::kPos:
      raw.pos[3 * row + static_cast<size_t>(t.col)] = static_cast<float>(v);
      break;
    case Slot::kNormal:
      raw.normals[3 * row + static_cast<size_t>(t.col)] = static_cast<float>(v);
      break;
    case Slot::kColor:
      raw.colors[4 * row + static_cast<size_t>(t.col)] = color_value(v, type);
      break;
    case Slot::kUv:
      raw.uvs[2 * row + static_cast<size_t>(t.col)] = static_cast<float>(v);
      break;
    case Slot::kNone:
      break;
  }
}

// Fan-triangulates one polygon of `n` corners given by index(k).
template <typename IndexAt>
void add_polygon(Raw& raw, uint64_t n, IndexAt index) {
  if (n < 3) {
    ++raw.short_faces;
    return;
  }
  const int64_t first = index(0);
  int64_t prev = index(1);
  for (uint64_t k = 2; k < n; ++k) {
    const int64_t cur = index(k);
    raw.tris.push_back({first, prev, cur});
    prev = cur;
  }
}

// ---- rows ----

int64_t read_index(const uint8_t* p, Type t, bool swap) {
  if (is_float(t)) return -1;  // refused by check_mesh_ply_header; never an index
  return static_cast<int64_t>(ply::read_as_double(p, t, swap));
}

// One element's rows: the vertex element's values into raw (is_vertex), the face list's polygons
// (property index face_list, else -1); other properties and elements are walked over.
size_t read_binary_element(const ply::Element& e, bool is_vertex, int face_list, const VertexLayout& l,
                           const uint8_t* data, size_t size, size_t off, bool swap,
                           const ply::ErrorPrefix& err, Raw& raw) {
  if (is_vertex) {
    ply::check_binary_rows_fit(e, off <= size ? size - off : 0, err);  // before sizing the arrays
    size_vertex_arrays(err, raw, l, e.count);
  }
  return ply::read_binary_rows(
      e, data, size, off, swap, err,
      [&](uint64_t r, size_t i, const uint8_t* p) {
        if (is_vertex && l.targets[i].slot != Slot::kNone) {
          const Type t = e.properties[i].type;
          store_vertex_value(raw, l.targets[i], t, static_cast<size_t>(r), ply::read_as_double(p, t, swap));
        }
      },
      [&](uint64_t, size_t i, uint64_t n, const uint8_t* p) {
        if (static_cast<int>(i) != face_list) return;
        const Type t = e.properties[i].type;
        const size_t ts = ply::type_size(t);
        add_polygon(raw, n, [&](uint64_t k) { return read_index(p + k * ts, t, swap); });
      });
}

void read_ascii_element(const ply::Element& e, bool is_vertex, int face_list, const VertexLayout& l,
                        ply::AsciiCursor& cur, const ply::ErrorPrefix& err, Raw& raw) {
  if (is_vertex) {
    ply::check_ascii_rows_fit(e, cur.remaining(), err);  // before sizing the arrays
    size_vertex_arrays(err, raw, l, e.count);
  }
  std::vector<int64_t> corners;
  ply::read_ascii_rows(
      e, cur, err,
      [&](uint64_t r, size_t i, std::string_view tok) {
        const ply::Property& p = e.properties[i];
        double v = 0;
        if (!ply::parse_number(tok, v))
          err.fail("invalid value '" + ply::shown(tok) + "' for property '" + p.name + "' of element '" +
                   e.name + "' at row " + std::to_string(r));
        if (is_vertex && l.targets[i].slot != Slot::kNone)
          store_vertex_value(raw, l.targets[i], p.type, static_cast<size_t>(r), v);
      },
      [&](uint64_t r, size_t i, const std::vector<std::string_view>& entries) {
        if (static_cast<int>(i) != face_list) return;
        corners.clear();
        for (const std::string_view tok : entries) {
          int64_t idx = 0;
          if (!ply::parse_number(tok, idx))
            err.fail("invalid vertex index '" + ply::shown(tok) + "' in face " + std::to_string(r));
          corners.push_back(idx);
        }
        add_polygon(raw, corners.size(), [&](uint64_t k) { return corners[static_cast<size_t>(k)]; });
      });
}

TriMesh to_mesh(const fs::path& path, Raw& raw) {
  const auto nv = static_cast<Eigen::Index>(raw.vertex_count);
  TriMesh t;
  t.vertices.resize(nv, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    const float* p = raw.pos.data() + 3 * i;
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      fail(path, "vertex " + std::to_string(i) + " is not finite (NaN or infinite coordinate)");
    t.vertices.row(i) << p[0], p[1], p[2];
  }
  if (!raw.normals.empty()) {
    t.normals.resize(nv, 3);
    for (Eigen::Index i = 0; i < nv; ++i) {
      Eigen::Vector3f n(raw.normals[3 * i], raw.normals[3 * i + 1], raw.normals[3 * i + 2]);
      const float len = n.norm();
      if (len > 0 && std::isfinite(len))
        n /= len;
      else
        n.setZero();
      t.normals.row(i) = n.transpose();
    }
  }
  if (!raw.colors.empty())
    t.colors =
        Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, 4, Eigen::RowMajor>>(raw.colors.data(), nv, 4);
  if (!raw.uvs.empty())
    t.uvs = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor>>(raw.uvs.data(), nv, 2);
  t.faces.resize(static_cast<Eigen::Index>(raw.tris.size()), 3);
  for (size_t f = 0; f < raw.tris.size(); ++f)
    for (int j = 0; j < 3; ++j) {
      const int64_t idx = raw.tris[f][static_cast<size_t>(j)];
      if (idx < 0 || idx >= nv)
        fail(path, "triangle " + std::to_string(f) + " refers to vertex " + std::to_string(idx) + " of " +
                       std::to_string(nv) + " (index out of range)");
      t.faces(static_cast<Eigen::Index>(f), j) = static_cast<int>(idx);
    }
  return t;
}

}  // namespace

void check_mesh_ply_header(const ply::Header& h, const fs::path& path) {
  const std::string head = "'" + path.string() + "' is neither a Gaussian-splat PLY nor a mesh PLY: ";
  const int vi = h.find("vertex");
  if (vi < 0) {
    std::string names;
    for (const auto& e : h.elements) names += " '" + e.name + "'" + h.where(e.line);
    throw FormatError(head + "it has no 'vertex' element" +
                      (names.empty() ? "" : " (elements:" + names + ")"));
  }
  const ply::Element& v = h.elements[static_cast<size_t>(vi)];
  for (const char* axis : {"x", "y", "z"}) {
    const int i = v.find(axis);
    if (i < 0)
      throw FormatError(head + "the vertex element" + h.where(v.line) + " has no '" + axis + "' property");
    const ply::Property& p = v.properties[static_cast<size_t>(i)];
    if (p.is_list) throw FormatError(head + "vertex property '" + p.name + "' is a list" + h.where(p.line));
    for (size_t j = static_cast<size_t>(i) + 1; j < v.properties.size(); ++j)
      if (v.properties[j].name == p.name)
        throw FormatError(head + "vertex property '" + p.name + "' appears twice" +
                          h.where(v.properties[j].line));
  }
  const int fi = h.find("face");
  if (fi < 0) return;
  const ply::Element& f = h.elements[static_cast<size_t>(fi)];
  const int li = face_list_index(f);
  if (li < 0)
    throw FormatError(head + "the face element" + h.where(f.line) +
                      " has no 'vertex_indices' (or 'vertex_index') list property");
  const ply::Property& p = f.properties[static_cast<size_t>(li)];
  if (is_float(p.type))
    throw FormatError(head + "face indices must be integers, not '" + p.type_text + "'" + h.where(p.line));
}

std::vector<TriMesh> read_mesh_ply(const fs::path& path, const ply::Header& h, const uint8_t* data,
                                   size_t size, std::vector<std::string>* warnings) {
  check_mesh_ply_header(h, path);
  const int vi = h.find("vertex"), fi = h.find("face");
  const VertexLayout layout = vertex_layout(h.elements[static_cast<size_t>(vi)]);
  const int face_list = fi >= 0 ? face_list_index(h.elements[static_cast<size_t>(fi)]) : -1;
  std::vector<std::string> notes;
  Raw raw;
  const ply::ErrorPrefix err{"cannot read mesh '" + path.string() + "': "};
  const auto note_skipped = [&](const ply::Element& el, size_t e) {
    if (static_cast<int>(e) != vi && static_cast<int>(e) != fi && el.count > 0)
      notes.push_back("skipped element '" + el.name + "' (" + std::to_string(el.count) + " rows)");
  };
  if (h.encoding == PlyEncoding::kAscii) {
    ply::AsciiCursor cur{reinterpret_cast<const char*>(data) + h.body_offset,
                         reinterpret_cast<const char*>(data) + size};
    for (size_t e = 0; e < h.elements.size(); ++e) {
      note_skipped(h.elements[e], e);
      read_ascii_element(h.elements[e], static_cast<int>(e) == vi, static_cast<int>(e) == fi ? face_list : -1,
                         layout, cur, err, raw);
    }
    if (!cur.next().empty()) notes.push_back("trailing data after the last element was ignored");
  } else {
    const bool swap = (h.encoding == PlyEncoding::kBinaryBigEndian) == ply::host_is_little_endian();
    size_t off = std::min(h.body_offset, size);
    for (size_t e = 0; e < h.elements.size(); ++e) {
      const ply::Element& el = h.elements[e];
      note_skipped(el, e);
      if (static_cast<int>(e) == vi || static_cast<int>(e) == fi)
        off = read_binary_element(el, static_cast<int>(e) == vi, static_cast<int>(e) == fi ? face_list : -1,
                                  layout, data, size, off, swap, err, raw);
      else
        off = ply::binary_element_end(h, e, data, size, off, path);
    }
    if (off < size) notes.push_back(std::to_string(size - off) + " trailing bytes after the last element");
  }
  if (raw.short_faces > 0)
    notes.push_back("skipped " + std::to_string(raw.short_faces) + " faces with fewer than 3 corners");
  if (raw.tris.empty())
    fail(path,
         fi < 0 ? "no triangles (only vertices: a point cloud?)" : "no triangles (every face is empty)");
  TriMesh mesh = to_mesh(path, raw);
  if (warnings) warnings->insert(warnings->end(), notes.begin(), notes.end());
  std::vector<TriMesh> out;
  out.push_back(std::move(mesh));
  return out;
}

}  // namespace anamorph::mesh_detail
