// The procedural demo bunny: parts as analytic primitives (ellipsoids and capsules), tessellated into
// closed meshes, or sampled into Gaussian splats on the union's visible surface.
//
// [SECTION] Parts: the bunny's design, normalised to 2 units tall and centred
// [SECTION] Meshes: latitude–longitude tessellation (poles are single vertices, so each part is closed)
// [SECTION] Splats: stratified samples on part triangles, projected onto the analytic surface,
//           inside-other-part samples dropped, thinned to the exact count, SH from zonal projection
#include "anamorph/model/demo_model.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

// ---------------------------------------------------------------------------------------------------
// [SECTION] Parts
// ---------------------------------------------------------------------------------------------------

enum class Shape { kEllipsoid, kCapsule };

struct Part {
  std::string name;
  Shape shape = Shape::kEllipsoid;
  Eigen::Vector3f center = Eigen::Vector3f::Zero();
  Eigen::Matrix3f axes = Eigen::Matrix3f::Identity();  // columns: local x, y (pole axis), z
  Eigen::Vector3f radii = Eigen::Vector3f::Ones();     // ellipsoid semi-axes; capsule (r, half length, r)
  Eigen::Vector3f color = Eigen::Vector3f::Ones();
  float gloss = 0.f;  // white highlight seen head-on
  float rim = 0.f;    // lighter fringe at grazing angles, tinted by the colour

  float bound_radius() const {  // a sphere around the part, for cheap rejection
    return shape == Shape::kCapsule ? radii.x() + radii.y() : radii.maxCoeff();
  }
  // Signed distance-like value: < 0 inside, 0 on the surface (scaled distance for ellipsoids).
  float inside_value(const Eigen::Vector3f& p) const {
    const Eigen::Vector3f q = axes.transpose() * (p - center);
    if (shape == Shape::kEllipsoid) return q.cwiseQuotient(radii).norm() - 1.f;
    const float y = std::clamp(q.y(), -radii.y(), radii.y());
    return (q - Eigen::Vector3f(0.f, y, 0.f)).norm() / radii.x() - 1.f;
  }
  // Closest-ish point on the surface (radial projection) and the outward unit normal there.
  void project(const Eigen::Vector3f& p, Eigen::Vector3f* on, Eigen::Vector3f* normal) const {
    Eigen::Vector3f q = axes.transpose() * (p - center);
    if (shape == Shape::kEllipsoid) {
      Eigen::Vector3f u = q.cwiseQuotient(radii);
      const float len = u.norm();
      u = len > 0.f ? Eigen::Vector3f(u / len) : Eigen::Vector3f::UnitY();
      *on = center + axes * u.cwiseProduct(radii);
      *normal = (axes * u.cwiseQuotient(radii)).normalized();
    } else {
      const float y = std::clamp(q.y(), -radii.y(), radii.y());
      Eigen::Vector3f d = q - Eigen::Vector3f(0.f, y, 0.f);
      const float len = d.norm();
      d = len > 0.f ? Eigen::Vector3f(d / len) : Eigen::Vector3f::UnitX();
      *on = center + axes * (Eigen::Vector3f(0.f, y, 0.f) + radii.x() * d);
      *normal = axes * d;
    }
  }
};

// A right-handed frame whose local y is `up`, local z as close to +Z (the front) as possible.
Eigen::Matrix3f frame_with_up(const Eigen::Vector3f& up_in) {
  const Eigen::Vector3f y = up_in.normalized();
  Eigen::Vector3f z = Eigen::Vector3f::UnitZ() - y.z() * y;
  if (z.norm() < 1e-4f) z = Eigen::Vector3f::UnitX().cross(y);
  z.normalize();
  Eigen::Matrix3f m;
  m.col(0) = y.cross(z);
  m.col(1) = y;
  m.col(2) = z;
  return m;
}

Part ellipsoid(std::string name, Eigen::Vector3f c, Eigen::Vector3f r, Eigen::Vector3f color, float gloss,
               float rim, const Eigen::Matrix3f& axes = Eigen::Matrix3f::Identity()) {
  Part p;
  p.name = std::move(name);
  p.center = c, p.radii = r, p.color = color, p.gloss = gloss, p.rim = rim, p.axes = axes;
  return p;
}

Part capsule(std::string name, Eigen::Vector3f a, Eigen::Vector3f b, float radius, Eigen::Vector3f color,
             float gloss, float rim) {
  Part p;
  p.name = std::move(name);
  p.shape = Shape::kCapsule;
  p.center = 0.5f * (a + b);
  p.axes = frame_with_up(a - b);  // local +y towards a
  p.radii = {radius, 0.5f * (a - b).norm(), radius};
  p.color = color, p.gloss = gloss, p.rim = rim;
  return p;
}

// The design, in design units; bunny_parts() normalises it.
std::vector<Part> design_parts() {
  const Eigen::Vector3f fur(0.80f, 0.66f, 0.52f), cream(0.97f, 0.92f, 0.84f), pink(0.95f, 0.62f, 0.68f),
      nose(0.86f, 0.30f, 0.42f), eye(0.06f, 0.05f, 0.07f);
  const float fur_gloss = 0.05f, fur_rim = 0.12f;
  std::vector<Part> parts;
  parts.push_back(ellipsoid("body", {0.f, -0.35f, 0.f}, {0.42f, 0.48f, 0.38f}, fur, fur_gloss, fur_rim));
  parts.push_back(ellipsoid("belly", {0.f, -0.38f, 0.16f}, {0.30f, 0.36f, 0.26f}, cream, fur_gloss, 0.10f));
  parts.push_back(ellipsoid("head", {0.f, 0.38f, 0.04f}, {0.40f, 0.35f, 0.36f}, fur, fur_gloss, fur_rim));
  parts.push_back(ellipsoid("muzzle", {0.f, 0.28f, 0.33f}, {0.19f, 0.13f, 0.12f}, cream, fur_gloss, 0.10f));
  parts.push_back(ellipsoid("nose", {0.f, 0.35f, 0.43f}, {0.065f, 0.045f, 0.045f}, nose, 0.35f, 0.f));
  for (int side : {1, -1}) {  // +1: the bunny's left (+X)
    const float s = static_cast<float>(side);
    const std::string lr = side > 0 ? "left_" : "right_";
    parts.push_back(
        ellipsoid(lr + "eye", {0.15f * s, 0.47f, 0.34f}, Eigen::Vector3f::Constant(0.055f), eye, 0.45f, 0.f));
    const float tilt = 12.f * std::numbers::pi_v<float> / 180.f;
    const Eigen::Vector3f axis(std::sin(tilt) * s, std::cos(tilt), 0.f);
    const Eigen::Matrix3f frame = frame_with_up(axis);
    const Eigen::Vector3f ear_c = Eigen::Vector3f(0.15f * s, 0.68f, -0.02f) + 0.30f * axis;
    parts.push_back(ellipsoid(lr + "ear", ear_c, {0.10f, 0.34f, 0.055f}, fur, fur_gloss, fur_rim, frame));
    parts.push_back(ellipsoid(lr + "inner_ear", ear_c + 0.02f * axis + 0.03f * frame.col(2),
                              {0.06f, 0.26f, 0.035f}, pink, 0.08f, 0.f, frame));
    parts.push_back(capsule(lr + "arm", {0.30f * s, 0.0f, 0.06f}, {0.50f * s, -0.32f, 0.18f}, 0.09f, fur,
                            fur_gloss, fur_rim));
    parts.push_back(capsule(lr + "leg", {0.20f * s, -0.55f, 0.0f}, {0.23f * s, -0.82f, 0.08f}, 0.14f, fur,
                            fur_gloss, fur_rim));
    parts.push_back(
        ellipsoid(lr + "foot", {0.24f * s, -0.90f, 0.16f}, {0.13f, 0.08f, 0.22f}, fur, fur_gloss, fur_rim));
  }
  parts.push_back(
      ellipsoid("tail", {0.f, -0.55f, -0.40f}, Eigen::Vector3f::Constant(0.12f), cream, 0.f, 0.15f));
  return parts;
}

void part_box(const Part& p, Eigen::Vector3f* lo, Eigen::Vector3f* hi) {
  Eigen::Vector3f half;
  if (p.shape == Shape::kEllipsoid) {
    for (int i = 0; i < 3; ++i) half[i] = p.axes.row(i).cwiseProduct(p.radii.transpose()).norm();
    *lo = p.center - half, *hi = p.center + half;
  } else {
    const Eigen::Vector3f a = p.center + p.radii.y() * p.axes.col(1),
                          b = p.center - p.radii.y() * p.axes.col(1);
    *lo = a.cwiseMin(b).array() - p.radii.x();
    *hi = a.cwiseMax(b).array() + p.radii.x();
  }
}

// Parts scaled to 2 units tall and translated so the bounding box is centred at the origin.
const std::vector<Part>& bunny_parts() {
  static const std::vector<Part> parts = [] {
    std::vector<Part> ps = design_parts();
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
    for (const Part& p : ps) {
      Eigen::Vector3f a, b;
      part_box(p, &a, &b);
      lo = lo.cwiseMin(a), hi = hi.cwiseMax(b);
    }
    const Eigen::Vector3f mid = 0.5f * (lo + hi);
    const float s = 2.f / (hi.y() - lo.y());
    for (Part& p : ps) p.center = s * (p.center - mid), p.radii *= s;
    return ps;
  }();
  return parts;
}

const Part& part_named(const std::string& name) {
  for (const Part& p : bunny_parts())
    if (p.name == name) return p;
  throw InputError("demo model has no part '" + name + "'");
}

void check_options(const DemoOptions& o) {
  if (o.mesh_resolution < 8 || o.mesh_resolution > 1024)
    throw InputError("demo mesh_resolution must be in [8, 1024], got " + std::to_string(o.mesh_resolution));
  if (o.splat_count < 1 || o.splat_count > 50'000'000)
    throw InputError("demo splat_count must be in [1, 50000000], got " + std::to_string(o.splat_count));
  if (o.sh_degree < 0 || o.sh_degree > 3)
    throw InputError("demo sh_degree must be in [0, 3], got " + std::to_string(o.sh_degree));
}

// ---------------------------------------------------------------------------------------------------
// [SECTION] Meshes
// ---------------------------------------------------------------------------------------------------

TriMesh tessellate(const Part& part, int segments) {
  const int rings = std::max(4, (segments / 2) & ~1);  // even, so a capsule's equator splits evenly
  const float pi = std::numbers::pi_v<float>;
  // Rings between the poles: (polar angle from local +y, offset along local y).
  std::vector<std::pair<float, float>> ring;
  const float h = part.shape == Shape::kCapsule ? part.radii.y() : 0.f;
  for (int i = 1; i < rings; ++i) {
    const float theta = pi * static_cast<float>(i) / static_cast<float>(rings);
    if (part.shape == Shape::kCapsule && i == rings / 2) ring.emplace_back(theta, h);  // cylinder top
    ring.emplace_back(theta, part.shape == Shape::kCapsule ? (i < rings / 2 ? h : -h) : 0.f);
  }
  const auto nr = static_cast<int>(ring.size());
  TriMesh m;
  m.name = part.name;
  const int nv = 2 + nr * segments;
  m.vertices.resize(nv, 3);
  m.normals.resize(nv, 3);
  auto put = [&](int v, float theta, float phi, float offset) {
    const Eigen::Vector3f u(std::sin(theta) * std::cos(phi), std::cos(theta),
                            std::sin(theta) * std::sin(phi));
    Eigen::Vector3f p, n;
    if (part.shape == Shape::kEllipsoid) {
      p = part.center + part.axes * u.cwiseProduct(part.radii);
      n = (part.axes * u.cwiseQuotient(part.radii)).normalized();
    } else {
      p = part.center + part.axes * (part.radii.x() * u + Eigen::Vector3f(0.f, offset, 0.f));
      n = part.axes * u;
    }
    m.vertices.row(v) = p.transpose();
    m.normals.row(v) = n.transpose();
  };
  put(0, 0.f, 0.f, h);
  for (int r = 0; r < nr; ++r)
    for (int j = 0; j < segments; ++j)
      put(1 + r * segments + j, ring[r].first,
          2.f * pi * static_cast<float>(j) / static_cast<float>(segments), ring[r].second);
  put(nv - 1, pi, 0.f, -h);
  m.faces.resize(2 * segments * nr, 3);
  int f = 0;
  auto at = [&](int r, int j) { return 1 + r * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) m.faces.row(f++) << 0, at(0, j + 1), at(0, j);
  for (int r = 0; r + 1 < nr; ++r)
    for (int j = 0; j < segments; ++j) {
      m.faces.row(f++) << at(r, j), at(r, j + 1), at(r + 1, j + 1);
      m.faces.row(f++) << at(r, j), at(r + 1, j + 1), at(r + 1, j);
    }
  for (int j = 0; j < segments; ++j) m.faces.row(f++) << nv - 1, at(nr - 1, j), at(nr - 1, j + 1);
  // Orientation: outward counter-clockwise means positive signed volume.
  double vol = 0;
  for (int k = 0; k < m.faces.rows(); ++k) {
    const Eigen::Vector3d a = m.vertices.row(m.faces(k, 0)).cast<double>(),
                          b = m.vertices.row(m.faces(k, 1)).cast<double>(),
                          c = m.vertices.row(m.faces(k, 2)).cast<double>();
    vol += a.dot(b.cross(c));
  }
  if (vol < 0) m.faces.col(1).swap(m.faces.col(2));
  m.colors.resize(nv, 4);
  m.colors.leftCols(3).rowwise() = part.color.transpose();
  m.colors.col(3).setOnes();
  return m;
}

// ---------------------------------------------------------------------------------------------------
// [SECTION] Splats
// ---------------------------------------------------------------------------------------------------

uint64_t mix(uint64_t x) {  // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
uint64_t hash3(uint64_t seed, uint64_t stream, uint64_t i) { return mix(mix(mix(seed) ^ stream) ^ i); }
float unit_float(uint64_t h) { return static_cast<float>(h >> 40) * (1.f / 16777216.f); }  // [0, 1)

// Legendre coefficients f̂_l = 2π ∫ f(t) P_l(t) dt, l = 0..3, of the view-dependent term, where t is
// the cosine between the viewing direction reversed and the outward normal (t = 1: seen head-on).
std::array<float, 4> zonal_coefficients(float gloss, float rim) {
  std::array<double, 4> acc{};
  const int steps = 4096;
  for (int s = 0; s < steps; ++s) {
    const double t = -1.0 + (s + 0.5) * 2.0 / steps;
    const double front = std::max(0.0, t);
    const double f = gloss * front * front * front + rim * front * (1.0 - t * t) * 2.0;
    const double p[4] = {1.0, t, 0.5 * (3 * t * t - 1), 0.5 * (5 * t * t * t - 3 * t)};
    for (int l = 0; l < 4; ++l) acc[l] += f * p[l] * (2.0 / steps);
  }
  std::array<float, 4> out{};
  for (int l = 0; l < 4; ++l) out[l] = static_cast<float>(2.0 * std::numbers::pi * acc[l]);
  return out;
}

struct Candidate {
  Eigen::Vector3f position, normal;
  int part = -1;
  bool visible = false;
};

}  // namespace

std::vector<TriMesh> make_demo_parts(const DemoOptions& options) {
  check_options(options);
  std::vector<TriMesh> out;
  for (const Part& p : bunny_parts()) out.push_back(tessellate(p, options.mesh_resolution));
  return out;
}

TriMesh make_demo_mesh(const DemoOptions& options) {
  const std::vector<TriMesh> parts = make_demo_parts(options);
  Eigen::Index nv = 0, nf = 0;
  for (const TriMesh& p : parts) nv += p.vertices.rows(), nf += p.faces.rows();
  TriMesh m;
  m.name = "bun";
  m.vertices.resize(nv, 3), m.normals.resize(nv, 3), m.colors.resize(nv, 4), m.faces.resize(nf, 3);
  Eigen::Index v = 0, f = 0;
  for (const TriMesh& p : parts) {
    m.vertices.middleRows(v, p.vertices.rows()) = p.vertices;
    m.normals.middleRows(v, p.vertices.rows()) = p.normals;
    m.colors.middleRows(v, p.vertices.rows()) = p.colors;
    m.faces.middleRows(f, p.faces.rows()) = p.faces.array() + static_cast<int>(v);
    v += p.vertices.rows(), f += p.faces.rows();
  }
  return m;
}

SplatCloud make_demo_splats(const DemoOptions& options) {
  check_options(options);
  const std::vector<Part>& parts = bunny_parts();
  const std::vector<TriMesh> meshes = make_demo_parts(options);
  const auto np = static_cast<int>(parts.size());
  const uint64_t seed = options.seed;

  auto hidden = [&](const Eigen::Vector3f& p, int own) {
    for (int q = 0; q < np; ++q)
      if (q != own &&
          (p - parts[q].center).squaredNorm() < parts[q].bound_radius() * parts[q].bound_radius() &&
          parts[q].inside_value(p) < -1e-4f)
        return true;
    return false;
  };

  // Triangles of all parts with their areas; visible fraction per part from a pilot sample.
  std::vector<std::pair<int, int>> tris;  // (part, face)
  std::vector<double> area;
  std::vector<double> part_area(np, 0.0);
  for (int p = 0; p < np; ++p)
    for (Eigen::Index f = 0; f < meshes[p].faces.rows(); ++f) {
      const TriMesh& m = meshes[p];
      const Eigen::Vector3f a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                            c = m.vertices.row(m.faces(f, 2));
      tris.emplace_back(p, static_cast<int>(f));
      area.push_back(0.5 * (b - a).cross(c - a).norm());
      part_area[p] += area.back();
    }
  auto sample = [&](size_t t, uint64_t index, uint64_t stream, Candidate* out) {
    const auto [p, f] = tris[t];
    const TriMesh& m = meshes[p];
    const float r1 = std::sqrt(unit_float(hash3(seed, stream, 2 * index))),
                r2 = unit_float(hash3(seed, stream, 2 * index + 1));
    const Eigen::Vector3f a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                          c = m.vertices.row(m.faces(f, 2));
    parts[p].project((1.f - r1) * a + r1 * (1.f - r2) * b + r1 * r2 * c, &out->position, &out->normal);
    out->part = p;
    out->visible = !hidden(out->position, p);
  };
  std::vector<size_t> part_first(np + 1, 0);
  for (int p = 0; p < np; ++p)
    part_first[p + 1] = part_first[p] + static_cast<size_t>(meshes[p].faces.rows());
  std::vector<double> cum_area(tris.size() + 1, 0.0);
  for (size_t t = 0; t < tris.size(); ++t) cum_area[t + 1] = cum_area[t] + area[t];
  // Visible area: each part's area times the fraction of an area-weighted pilot sample not hidden.
  std::vector<double> part_visible(np, 0.0);
  tbb::parallel_for(0, np, [&](int p) {
    const int pilot = 4096;
    int seen = 0;
    for (int s = 0; s < pilot; ++s) {
      const double target = cum_area[part_first[p]] + unit_float(hash3(seed, 101 + p, s)) * part_area[p];
      size_t t =
          static_cast<size_t>(std::upper_bound(cum_area.begin(), cum_area.end(), target) - cum_area.begin());
      t = std::clamp(t == 0 ? size_t{0} : t - 1, part_first[p], part_first[p + 1] - 1);
      Candidate cand;
      sample(t, static_cast<uint64_t>(s), 202 + p, &cand);
      seen += cand.visible;
    }
    part_visible[p] = part_area[p] * (seen + 0.5) / (pilot + 1.0);
  });
  double visible_area = 0.0;
  for (double v : part_visible) visible_area += v;
  const size_t n = options.splat_count;
  std::vector<Candidate> cands;
  std::vector<size_t> chosen;
  for (double oversample = 1.08;; oversample *= 1.5) {
    // Stratified: triangle t gets floor(C_{t+1}) − floor(C_t) candidates (C: cumulative expected count).
    const double density = oversample * static_cast<double>(n) / visible_area;
    std::vector<size_t> offset(tris.size() + 1, 0);
    double cum = unit_float(hash3(seed, 303, static_cast<uint64_t>(oversample * 1000)));
    for (size_t t = 0; t < tris.size(); ++t) {
      const double next = cum + density * area[t];
      offset[t + 1] = offset[t] + static_cast<size_t>(std::floor(next) - std::floor(cum));
      cum = next;
    }
    cands.assign(offset.back(), Candidate{});
    tbb::parallel_for(tbb::blocked_range<size_t>(0, tris.size(), 256),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t t = r.begin(); t != r.end(); ++t)
                          for (size_t k = offset[t]; k < offset[t + 1]; ++k) sample(t, k, 404, &cands[k]);
                      });
    // Thin the visible candidates to exactly n: keep the n with the smallest random keys.
    std::vector<std::pair<uint64_t, size_t>> keyed;
    keyed.reserve(cands.size());
    for (size_t k = 0; k < cands.size(); ++k)
      if (cands[k].visible) keyed.emplace_back(hash3(seed, 505, k), k);
    if (keyed.size() < n) continue;
    std::nth_element(keyed.begin(), keyed.begin() + static_cast<std::ptrdiff_t>(n - 1), keyed.end());
    chosen.resize(n);
    for (size_t i = 0; i < n; ++i) chosen[i] = keyed[i].second;
    std::sort(chosen.begin(), chosen.end());
    break;
  }

  // Splat attributes.
  const int degree = options.sh_degree;
  const int coeffs = sh_coeff_count(degree);
  std::vector<std::array<float, 4>> zonal_gloss(np), zonal_rim(np);
  for (int p = 0; p < np; ++p) {
    zonal_gloss[p] = zonal_coefficients(parts[p].gloss, 0.f);
    zonal_rim[p] = zonal_coefficients(0.f, parts[p].rim);
  }
  const float sigma = 0.9f * static_cast<float>(std::sqrt(visible_area / static_cast<double>(n)));
  const float log_tangent = std::log(sigma), log_normal = std::log(0.05f * sigma);
  const float logit = std::log(0.95f / 0.05f);
  SplatCloud cloud;
  cloud.resize(n, degree);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const tbb::blocked_range<size_t>& r) {
    float basis[16];
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const Candidate& c = cands[chosen[i]];
      const auto row = static_cast<Eigen::Index>(i);
      const Part& part = parts[c.part];
      cloud.positions.row(row) = c.position.transpose();
      // Orthonormal tangent frame (Duff et al. 2017); the normal is the third, thinnest axis.
      const Eigen::Vector3f& nrm = c.normal;
      const float sign = std::copysign(1.f, nrm.z());
      const float a = -1.f / (sign + nrm.z()), b = nrm.x() * nrm.y() * a;
      Eigen::Matrix3f frame;
      frame.col(0) << 1.f + sign * nrm.x() * nrm.x() * a, sign * b, -sign * nrm.x();
      frame.col(1) << b, sign + nrm.y() * nrm.y() * a, -nrm.y();
      frame.col(2) = nrm;
      const Eigen::Quaternionf q(frame);
      cloud.rotations.row(row) << q.w(), q.x(), q.y(), q.z();
      cloud.log_scales.row(row) << log_tangent, log_tangent, log_normal;
      cloud.opacity_logits[row] = logit;
      cloud.sh_dc.row(row) = ((part.color.array() - 0.5f) / kShC0).matrix().transpose();
      if (degree == 0) continue;
      // f(t) with t = a·d, a = −normal: its SH coefficients are f̂_l · Y_lm(a) (addition theorem).
      eval_sh_basis(degree, -nrm, basis);
      for (int k = 1; k < coeffs; ++k) {
        const int l = k < 4 ? 1 : (k < 9 ? 2 : 3);
        for (int ch = 0; ch < 3; ++ch)
          cloud.sh_rest(row, 3 * (k - 1) + ch) =
              basis[k] * (zonal_gloss[c.part][l] + zonal_rim[c.part][l] * part.color[ch]);
      }
    }
  });
  return cloud;
}

Model make_demo_model(bool splats, const DemoOptions& options) {
  Model m;
  if (splats)
    m.splats = make_demo_splats(options);
  else
    m.meshes.push_back(make_demo_mesh(options));
  return m;
}

std::vector<FeaturePoint> demo_feature_points() {
  std::vector<FeaturePoint> out;
  auto tip = [&](const std::string& name, const std::string& part, const Eigen::Vector3f& local_dir) {
    const Part& p = part_named(part);
    Eigen::Vector3f on, normal;
    // A point far out along the direction, projected radially back onto the part's surface.
    p.project(p.center + p.axes * (4.f * p.radii.maxCoeff() * local_dir.normalized()), &on, &normal);
    out.push_back({name, on, normal});
  };
  const Eigen::Vector3f front = Eigen::Vector3f::UnitZ(), up = Eigen::Vector3f::UnitY();
  tip("nose_tip", "nose", front);
  tip("left_ear_tip", "left_ear", up);
  tip("right_ear_tip", "right_ear", up);
  for (const char* side : {"left", "right"}) {
    const Part& arm = part_named(std::string(side) + "_arm");  // local +y points to the shoulder
    tip(std::string(side) + "_hand", arm.name, -Eigen::Vector3f::UnitY());
    tip(std::string(side) + "_foot", std::string(side) + "_foot", front);
  }
  tip("tail", "tail", -front);
  tip("head_top", "head", up);
  tip("chin", "muzzle", -up);
  tip("belly", "belly", front);
  tip("left_eye", "left_eye", front);
  tip("right_eye", "right_eye", front);
  return out;
}

FeaturePoint demo_feature_point(std::string_view name) {
  std::string known;
  for (FeaturePoint& f : demo_feature_points()) {
    if (f.name == name) return f;
    known += (known.empty() ? "" : ", ") + f.name;
  }
  throw InputError("demo model has no feature point '" + std::string(name) + "' (known: " + known + ")");
}

}  // namespace anamorph
