// Packing a deformation field into flat tables for a shader (see anamorph/field/field_gpu_data.h).
#include "anamorph/field/field_gpu_data.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/field/turn_layer.h"

namespace anamorph {

namespace {

constexpr int kLayerTexels = 8;
constexpr int kHeaderWords = 8;
constexpr float kTurnKind = 3.f;  // texel 5's .w of a turn layer (a rig layer's range mode is 0–2)

size_t round_up(size_t n, size_t w) { return std::max<size_t>(1, (n + w - 1) / w) * w; }

std::string who(const DeformationField& f, size_t k) {
  return "GPU field: layer " + std::to_string(k) + " '" + f.layer(k).name + "'";
}

// Writes triangle t's pose record (A − I, φ(p0) − p0: two texels) to dst; zeros for a degenerate rest
// triangle (never listed in the grid).
void write_map(const AffineTriangulation& m, Eigen::Index t, float* dst) {
  const Eigen::Vector2d p0 = m.rest.row(m.triangles(t, 0)), p1 = m.rest.row(m.triangles(t, 1)),
                        p2 = m.rest.row(m.triangles(t, 2));
  const Eigen::Vector2d o = m.deformed.row(m.triangles(t, 0)), a = m.deformed.row(m.triangles(t, 1)),
                        b = m.deformed.row(m.triangles(t, 2));
  Eigen::Matrix2d E, D;
  E << p1 - p0, p2 - p0;
  D << a - o, b - o;
  std::fill(dst, dst + 8, 0.f);
  if (E.determinant() == 0.0) return;
  const Eigen::Matrix2d A = D * E.inverse();
  dst[0] = static_cast<float>(A(0, 0) - 1.0);
  dst[1] = static_cast<float>(A(0, 1));
  dst[2] = static_cast<float>(A(1, 0));
  dst[3] = static_cast<float>(A(1, 1) - 1.0);
  dst[4] = static_cast<float>(o.x() - p0.x());
  dst[5] = static_cast<float>(o.y() - p0.y());
}

// A turn layer's record (field_gpu_data.h): box frame rows with the pivot, box centre and falloff,
// axes and the kind.
void write_turn_record(const TurnLayer& t, const OrbitView& view, float* r) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[4 * i + j] = static_cast<float>(t.box_frame(i, j));
    r[4 * i + 3] = static_cast<float>(t.pivot[i]);
    r[12 + i] = static_cast<float>(t.box_centre[i]);
    r[16 + i] = static_cast<float>(t.box_half[i]);
  }
  r[15] = static_cast<float>(t.falloff * t.falloff);
  r[19] = static_cast<float>(1.0 / t.falloff);
  const Eigen::Vector3d a = t.axis ? *t.axis : Eigen::Vector3d(0, 1, 0);
  const Eigen::Vector3d ap(-std::cos(view.azimuth), 0, std::sin(view.azimuth));
  for (int i = 0; i < 3; ++i) {
    r[20 + i] = static_cast<float>(a[i]);
    r[24 + i] = static_cast<float>(ap[i]);
  }
  r[23] = kTurnKind;
  r[27] = t.axis ? 1.f : 0.f;
}

void check_triangulation(const AffineTriangulation& m, const std::string& what) {
  const Eigen::Index np = m.rest.rows();
  if (m.triangles.rows() == 0 || np == 0) throw InputError(what + ": the warp has no triangles");
  if (m.deformed.rows() != np) throw InputError(what + ": rest and deformed point counts differ");
  if (m.triangles.minCoeff() < 0 || m.triangles.maxCoeff() >= np)
    throw InputError(what + ": triangle index out of range");
  if (!m.rest.allFinite() || !m.deformed.allFinite() || !m.box.allFinite() || !(m.box[2] > m.box[0]) ||
      !(m.box[3] > m.box[1]))
    throw InputError(what + ": non-finite points or an empty box");
}

}  // namespace

bool field_gpu_supported(const DeformationField& field) {
  const bool vdg = field.options().mode == BlendMode::kVdg;
  for (const FieldLayer& l : field.layers()) {
    if (l.turn) {
      if (vdg) return false;
      continue;
    }
    if (!l.warp || !l.warp->affine_triangulation(nullptr)) return false;
  }
  return true;
}

FieldGpuData pack_field_gpu(const DeformationField& field, const FieldGpuOptions& options) {
  const int w = options.width;
  if (w < 64 || w > 4096 || (w & (w - 1)) != 0)
    throw InputError("GPU field: table width must be a power of two in [64, 4096], got " + std::to_string(w));
  if (!(options.cell_px > 0.0) || !std::isfinite(options.cell_px))
    throw InputError("GPU field: cell_px must be > 0, got " + std::to_string(options.cell_px));
  FieldGpuData d;
  d.width = w;
  d.width_log2 = 0;
  while ((1 << d.width_log2) < w) ++d.width_log2;
  d.cell_px = options.cell_px;
  const size_t nl = field.layer_count();
  d.info.resize(nl);
  d.layers.assign(round_up(nl * kLayerTexels, static_cast<size_t>(w)) * 4, 0.f);
  std::vector<uint32_t> words(nl * kHeaderWords, 0u);
  std::vector<float> rest, maps;
  const double inv_cell = 1.0 / options.cell_px;

  for (size_t k = 0; k < nl; ++k) {
    const FieldLayer& L = field.layer(k);
    if (L.turn) {  // no triangles: its own record, its header words zero
      if (field.options().mode == BlendMode::kVdg)
        throw InputError(who(field, k) + ": a turn layer, which the VDG blend mode does not take");
      d.info[k].tri_begin = rest.size() / 8;
      d.info[k].cells_begin = d.info[k].index_begin = words.size();
      write_turn_record(*L.turn, L.view, d.layers.data() + 4 * kLayerTexels * k);
      continue;
    }
    AffineTriangulation m;
    if (!L.warp || !L.warp->affine_triangulation(&m))
      throw InputError(who(field, k) +
                       ": its 2D warp is not piecewise affine (the GPU field takes warps with an affine "
                       "triangulation, such as rig warps)");
    check_triangulation(m, who(field, k));
    FieldGpuLayerInfo& info = d.info[k];
    const Eigen::Index nt = m.triangles.rows();
    info.tri_begin = rest.size() / 8;
    info.tri_count = static_cast<size_t>(nt);

    // Layer record: camera, box, grid scale, depth gate.
    float* r = d.layers.data() + 4 * kLayerTexels * k;
    const Camera& c = L.camera;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r[4 * i + j] = static_cast<float>(c.R(i, j));
      r[12 + i] = static_cast<float>(c.t[i]);
    }
    r[3] = static_cast<float>(c.fx);
    r[7] = static_cast<float>(c.fy);
    r[11] = static_cast<float>(c.cx);
    r[15] = static_cast<float>(c.cy);
    for (int i = 0; i < 4; ++i) r[16 + i] = static_cast<float>(m.box[i]);
    const LayerDepth& dp = L.depth;
    r[20] = static_cast<float>(inv_cell);
    r[21] = static_cast<float>(dp.min_depth);
    r[22] = static_cast<float>(1.0 / dp.min_depth_falloff);
    r[23] = !dp.use_range ? 0.f : (dp.falloff <= 0.0 ? 1.f : 2.f);
    r[24] = static_cast<float>(dp.near);
    r[25] = static_cast<float>(dp.far);
    r[26] = static_cast<float>(dp.near - dp.falloff);
    r[27] = static_cast<float>(dp.far + dp.falloff);
    r[28] = dp.falloff > 0.0 ? static_cast<float>(1.0 / dp.falloff) : 0.f;

    // Triangles: rest-side records (containment test) and pose records.
    rest.resize(rest.size() + 8 * static_cast<size_t>(nt), 0.f);
    maps.resize(maps.size() + 8 * static_cast<size_t>(nt), 0.f);
    std::vector<bool> ok(static_cast<size_t>(nt));
    for (Eigen::Index t = 0; t < nt; ++t) {
      const Eigen::Vector2d p0 = m.rest.row(m.triangles(t, 0)),
                            e1 = m.rest.row(m.triangles(t, 1)).transpose() - p0,
                            e2 = m.rest.row(m.triangles(t, 2)).transpose() - p0;
      const double det = e1.x() * e2.y() - e1.y() * e2.x();
      float* a = rest.data() + 8 * (info.tri_begin + static_cast<size_t>(t));
      a[0] = static_cast<float>(p0.x());
      a[1] = static_cast<float>(p0.y());
      ok[static_cast<size_t>(t)] = det != 0.0;
      if (det != 0.0) {  // [λ1; λ2] = [e1 e2]⁻¹ (q − p0)
        a[2] = static_cast<float>(e2.y() / det);
        a[3] = static_cast<float>(-e2.x() / det);
        a[4] = static_cast<float>(-e1.y() / det);
        a[5] = static_cast<float>(e1.x() / det);
      }
      write_map(m, t, maps.data() + 8 * (info.tri_begin + static_cast<size_t>(t)));
    }

    // Grid over the box: each cell lists the non-degenerate triangles overlapping it (separating
    // axes: the triangle's bounding box, then its three edge normals; grown by 1e-4 cell).
    const double x0 = m.box[0], y0 = m.box[1];
    const int nx = std::max(1, static_cast<int>(std::ceil((m.box[2] - x0) * inv_cell)));
    const int ny = std::max(1, static_cast<int>(std::ceil((m.box[3] - y0) * inv_cell)));
    if (static_cast<double>(nx) * ny > 64e6)
      throw InputError(who(field, k) + ": location grid of " + std::to_string(nx) + "x" + std::to_string(ny) +
                       " cells is too large; raise cell_px");
    info.nx = nx;
    info.ny = ny;
    const size_t cells = static_cast<size_t>(nx) * static_cast<size_t>(ny);
    std::vector<uint32_t> start(cells + 1, 0u), items;
    const double grow = 1e-4;
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<uint32_t> cursor;
      if (pass == 1) {
        for (size_t i = 1; i <= cells; ++i) start[i] += start[i - 1];
        items.resize(start[cells]);
        cursor.assign(start.begin(), start.end() - 1);
      }
      for (Eigen::Index t = 0; t < nt; ++t) {
        if (!ok[static_cast<size_t>(t)]) continue;
        Eigen::Vector2d v[3];
        for (int i = 0; i < 3; ++i)
          v[i] = ((m.rest.row(m.triangles(t, i)).transpose() - Eigen::Vector2d(x0, y0)) * inv_cell);
        const double bx0 = std::min({v[0].x(), v[1].x(), v[2].x()}),
                     bx1 = std::max({v[0].x(), v[1].x(), v[2].x()});
        const double by0 = std::min({v[0].y(), v[1].y(), v[2].y()}),
                     by1 = std::max({v[0].y(), v[1].y(), v[2].y()});
        const int i0 = std::clamp(static_cast<int>(std::floor(bx0 - grow)), 0, nx - 1);
        const int i1 = std::clamp(static_cast<int>(std::floor(bx1 + grow)), 0, nx - 1);
        const int j0 = std::clamp(static_cast<int>(std::floor(by0 - grow)), 0, ny - 1);
        const int j1 = std::clamp(static_cast<int>(std::floor(by1 + grow)), 0, ny - 1);
        Eigen::Vector2d n[3];
        double off[3];
        for (int e = 0; e < 3; ++e) {
          const Eigen::Vector2d p = v[e], q = v[(e + 1) % 3], apex = v[(e + 2) % 3];
          n[e] = Eigen::Vector2d(q.y() - p.y(), p.x() - q.x());
          if (n[e].dot(apex - p) < 0) n[e] = -n[e];  // inside: n·(x − p) ≥ 0
          off[e] = n[e].dot(p);
        }
        for (int j = j0; j <= j1; ++j)
          for (int i = i0; i <= i1; ++i) {
            bool over = true;
            for (int e = 0; e < 3 && over; ++e) {  // the cell's corner farthest along n must be inside
              const double fx = n[e].x() >= 0 ? i + 1 + grow : i - grow,
                           fy = n[e].y() >= 0 ? j + 1 + grow : j - grow;
              over = n[e].x() * fx + n[e].y() * fy - off[e] >= 0.0;
            }
            if (!over) continue;
            const size_t cell = static_cast<size_t>(j) * static_cast<size_t>(nx) + static_cast<size_t>(i);
            if (pass == 0)
              ++start[cell + 1];
            else
              items[cursor[cell]++] = static_cast<uint32_t>(t);
          }
      }
    }
    info.cells_begin = words.size();
    words.insert(words.end(), start.begin(), start.end());
    info.index_begin = words.size();
    info.index_count = items.size();
    words.insert(words.end(), items.begin(), items.end());
    uint32_t* h = words.data() + kHeaderWords * k;
    h[0] = static_cast<uint32_t>(info.cells_begin);
    h[1] = static_cast<uint32_t>(info.index_begin);
    h[2] = static_cast<uint32_t>(info.tri_begin);
    h[3] = static_cast<uint32_t>(nx);
    h[4] = static_cast<uint32_t>(ny);
    h[5] = static_cast<uint32_t>(nt);
    if (words.size() > 0xFFFFFFF0u)
      throw InputError(who(field, k) + ": the location tables exceed 2^32 words");
  }
  words.resize(round_up(words.size(), static_cast<size_t>(w)), 0u);
  rest.resize(round_up(rest.size() / 4, static_cast<size_t>(w)) * 4, 0.f);
  maps.resize(rest.size(), 0.f);
  d.uints = std::move(words);
  d.tri_rest = std::move(rest);
  d.tri_map = std::move(maps);
  return d;
}

std::pair<int, int> repack_layer_maps(FieldGpuData& d, size_t layer, const Warp2D& warp) {
  if (layer >= d.info.size()) throw InputError("GPU field: no packed layer " + std::to_string(layer));
  AffineTriangulation m;
  if (!warp.affine_triangulation(&m))
    throw InputError("GPU field: layer " + std::to_string(layer) + ": its 2D warp is not piecewise affine");
  const FieldGpuLayerInfo& info = d.info[layer];
  if (info.tri_count == 0)
    throw InputError("GPU field: layer " + std::to_string(layer) +
                     " is packed without triangles (a turn layer); re-pack the field");
  if (static_cast<size_t>(m.triangles.rows()) != info.tri_count)
    throw InputError("GPU field: layer " + std::to_string(layer) + " has " +
                     std::to_string(m.triangles.rows()) + " triangles, the packed layer " +
                     std::to_string(info.tri_count) + " (re-pack the field)");
  check_triangulation(m, "GPU field: layer " + std::to_string(layer));
  for (Eigen::Index t = 0; t < m.triangles.rows(); ++t)
    write_map(m, t, d.tri_map.data() + 8 * (info.tri_begin + static_cast<size_t>(t)));
  const size_t first = 2 * info.tri_begin, last = 2 * (info.tri_begin + info.tri_count) - 1;
  return {static_cast<int>(first >> d.width_log2), static_cast<int>(last >> d.width_log2)};
}

FieldGpuView field_gpu_view(const DeformationField& field, const FieldView& v) {
  FieldGpuView out;
  out.vdg = field.options().mode == BlendMode::kVdg;
  const std::vector<size_t> idx = field.active_layers(v);
  const std::vector<double> w = field.weights(v);
  for (size_t i : idx) {
    out.layers.push_back(static_cast<int>(i));
    out.weights.push_back(static_cast<float>(w[i]));
    const FieldLayer& l = field.layer(i);
    Eigen::Vector2d ang = Eigen::Vector2d::Zero();
    if (l.turn) {
      ang = turn_angles(*l.turn, l.view, v.about(l.target));
      if (l.turn->axis) ang = Eigen::Vector2d(ang[0] + ang[1], 0.0);
    }
    out.turn.push_back(static_cast<float>(ang[0]));
    out.turn.push_back(static_cast<float>(ang[1]));
  }
  if (out.layers.size() > static_cast<size_t>(kFieldGpuMaxActive))
    throw InputError("GPU field: " + std::to_string(out.layers.size()) +
                     " layers act at this view; one pass takes " + std::to_string(kFieldGpuMaxActive));
  return out;
}

}  // namespace anamorph
