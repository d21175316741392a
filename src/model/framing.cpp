// Framing a model (anamorph/model/framing.h).
#include "anamorph/model/framing.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

// The value below which a `q` share of the total weight lies (weights > 0).
float weighted_quantile(std::vector<std::pair<float, float>>& vw, double q) {
  std::sort(vw.begin(), vw.end());
  double total = 0;
  for (const auto& e : vw) total += e.second;
  const double goal = q * total;
  double acc = 0;
  for (const auto& e : vw) {
    acc += e.second;
    if (acc >= goal) return e.first;
  }
  return vw.back().first;
}

Bounds splat_bulk_bounds(const SplatCloud& s, const BulkOptions& o) {
  const size_t n = s.size();
  const size_t stride = std::max<size_t>(1, (n + o.max_samples - 1) / o.max_samples);
  std::vector<size_t> use;
  use.reserve(n / stride + 1);
  for (size_t i = 0; i < n; i += stride) {
    const float w = s.opacity(i);
    if (s.positions.row(static_cast<Eigen::Index>(i)).allFinite() && std::isfinite(w) && w > 0.f)
      use.push_back(i);
  }
  Bounds bulk;
  if (use.empty()) {  // every sampled splat transparent: fall back to the centres' bounding box
    for (size_t i = 0; i < n; ++i)
      if (s.positions.row(static_cast<Eigen::Index>(i)).allFinite())
        bulk.extend(s.positions.row(static_cast<Eigen::Index>(i)).transpose());
    return bulk;
  }
  std::vector<std::pair<float, float>> vw(use.size());
  for (int c = 0; c < 3; ++c) {
    for (size_t k = 0; k < use.size(); ++k)
      vw[k] = {s.positions(static_cast<Eigen::Index>(use[k]), c), s.opacity(use[k])};
    bulk.min[c] = weighted_quantile(vw, o.quantile);
    bulk.max[c] = weighted_quantile(vw, 1.0 - o.quantile);
  }
  bulk.valid = true;
  const float grow = static_cast<float>(o.margin) * (bulk.max - bulk.min).norm();
  const Eigen::Vector3f lo = bulk.min.array() - grow, hi = bulk.max.array() + grow;
  Bounds framed;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f p = s.positions.row(static_cast<Eigen::Index>(i)).transpose();
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) framed.extend(p);
  }
  return framed;
}

void validate_framing(const FramingOptions& o) {
  if (!(o.fov_deg > 0 && o.fov_deg < 180))
    throw InputError("field of view must lie in (0, 180) degrees, got " + std::to_string(o.fov_deg));
  if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
    throw InputError("image size must lie in [1, 16384] px, got " + std::to_string(o.width) + "x" +
                     std::to_string(o.height));
  if (o.radius && !(*o.radius > 0 && std::isfinite(*o.radius)))
    throw InputError("orbit radius must be positive and finite, got " + std::to_string(*o.radius));
  if (o.target && !o.target->allFinite()) throw InputError("orbit target must be finite");
}

}  // namespace

Bounds model_bulk_bounds(const Model& model, const BulkOptions& o) {
  if (!(o.quantile >= 0 && o.quantile < 0.5))
    throw InputError("framing: bulk quantile must lie in [0, 0.5), got " + std::to_string(o.quantile));
  if (!(o.margin >= 0 && std::isfinite(o.margin)))
    throw InputError("framing: bulk margin must be finite and >= 0, got " + std::to_string(o.margin));
  if (o.max_samples < 1) throw InputError("framing: max_samples must be at least 1");
  Bounds b = model.has_splats() ? splat_bulk_bounds(model.splats, o) : Bounds{};
  for (const TriMesh& m : model.meshes)
    for (Eigen::Index v = 0; v < m.vertices.rows(); ++v)
      if (m.vertices.row(v).allFinite()) b.extend(m.vertices.row(v).transpose());
  return b;
}

OrbitParams frame_bounds(const Bounds& b, const FramingOptions& o) {
  validate_framing(o);
  if (!b.valid || !b.min.allFinite() || !b.max.allFinite())
    throw InputError("framing: nothing to frame (empty box)");
  OrbitParams p;
  p.target = o.target ? *o.target : b.center().cast<double>();
  p.fov_y = deg_to_rad(o.fov_deg);
  p.width = o.width;
  p.height = o.height;
  if (o.radius) {
    p.radius = *o.radius;
    return p;
  }
  // The sphere about the target that holds the box: its farthest corner (the half diagonal about
  // the box's centre, computed as it always was so that framings stay bit-identical).
  double r = static_cast<double>(b.radius());
  if (o.target)
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1) ? b.max.x() : b.min.x(), (c & 2) ? b.max.y() : b.min.y(),
                                   (c & 4) ? b.max.z() : b.min.z());
      r = std::max(r, (corner - p.target).norm());
    }
  r = std::max(1e-6, r);
  const double half_v = 0.5 * p.fov_y;
  const double half_h = std::atan(std::tan(half_v) * o.width / o.height);
  p.radius = 1.05 * r / std::sin(std::min(half_v, half_h));
  return p;
}

OrbitParams frame_model(const Model& model, const FramingOptions& o) {
  validate_framing(o);
  const Bounds b = model_bulk_bounds(model, o.bulk);
  if (!b.valid) throw InputError("the model has no finite points to frame");
  return frame_bounds(b, o);
}

}  // namespace anamorph
