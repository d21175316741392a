// Authoring a turn layer from a selected part (see anamorph/project/turn.h).
#include "anamorph/project/turn.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/project/mirror.h"
#include "anamorph/project/pipeline.h"

namespace anamorph {

std::vector<Eigen::Vector3d> part_points(const Model& seen, const Camera& camera, const Image& mask,
                                         const Eigen::Vector2d& range, const std::vector<float>& depth) {
  if (mask.width != camera.width || mask.height != camera.height || mask.channels != 1)
    throw InputError("turn layer: the selection mask must be 1 channel of the camera's size");
  const auto inside = [&](const Eigen::Vector2d& px) {
    const long i = static_cast<long>(std::floor(px.x())), j = static_cast<long>(std::floor(px.y()));
    if (i < 0 || j < 0 || i >= mask.width || j >= mask.height) return false;
    return mask.data[static_cast<size_t>(j) * static_cast<size_t>(mask.width) + static_cast<size_t>(i)] > 127;
  };
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3d& p : model_points(seen)) {
    const Eigen::Vector3d c = camera.to_camera(p);
    if (!(c.z() > 0) || c.z() < range[0] || c.z() > range[1]) continue;
    if (inside(camera.project_camera(c))) out.push_back(p);
  }
  if (depth.size() == static_cast<size_t>(mask.width) * static_cast<size_t>(mask.height))
    for (int j = 0; j < mask.height; ++j)
      for (int i = 0; i < mask.width; ++i) {
        const size_t k = static_cast<size_t>(j) * static_cast<size_t>(mask.width) + static_cast<size_t>(i);
        if (mask.data[k] <= 127 || !std::isfinite(depth[k])) continue;
        out.push_back(camera.to_world(camera.unproject({i + 0.5, j + 0.5}, depth[k])));
      }
  return out;
}

TurnLayer make_turn(const TurnRequest& r, const Camera& camera, const std::vector<Eigen::Vector3d>& points,
                    const Eigen::Vector3d& centroid) {
  if (points.empty()) throw InputError("turn layer: the selection holds no point of the model");
  if (!std::isfinite(r.gain_azimuth)) throw InputError("turn layer: --gain-az must be a finite number");
  if (!std::isfinite(r.gain_elevation)) throw InputError("turn layer: --gain-el must be a finite number");
  if (!r.limit_azimuth_deg.allFinite() || r.limit_azimuth_deg[0] > r.limit_azimuth_deg[1])
    throw InputError("turn layer: --limit-az must be MIN,MAX degrees with MIN <= MAX");
  if (!r.limit_elevation_deg.allFinite() || r.limit_elevation_deg[0] > r.limit_elevation_deg[1])
    throw InputError("turn layer: --limit-el must be MIN,MAX degrees with MIN <= MAX");
  if (!std::isfinite(r.falloff) || r.falloff < 0)
    throw InputError("turn layer: --falloff must be a positive number of world units (or auto)");
  TurnLayer t;
  t.box_frame = camera.R;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d q = camera.R * p;
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  t.box_centre = camera.R.transpose() * (0.5 * (lo + hi));
  t.box_half = 0.5 * (hi - lo);
  t.falloff = r.falloff > 0 ? r.falloff : 0.5 * t.box_half.maxCoeff();
  if (!(t.falloff > 0)) t.falloff = 1e-3 * std::max(1.0, camera.eye().norm());  // a single point
  if (r.pivot) {
    t.pivot = *r.pivot;
  } else {  // the point of the box nearest the model's centroid: the base of a part that sticks out
    const Eigen::Vector3d q = t.box_frame * (centroid - t.box_centre);
    t.pivot = t.box_centre + t.box_frame.transpose() * q.cwiseMax(-t.box_half).cwiseMin(t.box_half);
  }
  if (r.axis) {
    if (!r.axis->allFinite() || !(r.axis->norm() > 0))
      throw InputError("turn layer: --axis must be a non-zero vector X,Y,Z");
    t.axis = r.axis->normalized();
  }
  t.gain_azimuth = r.gain_azimuth;
  t.gain_elevation = r.gain_elevation;
  t.min_azimuth = deg_to_rad(r.limit_azimuth_deg[0]);
  t.max_azimuth = deg_to_rad(r.limit_azimuth_deg[1]);
  t.min_elevation = deg_to_rad(r.limit_elevation_deg[0]);
  t.max_elevation = deg_to_rad(r.limit_elevation_deg[1]);
  t.always_on = r.always_on;
  validate_turn(t);
  return t;
}

ProjectLayer turn_project_layer(const TurnRequest& r, const TurnLayer& turn, size_t layer_count) {
  validate_turn(turn);
  validate_basis(r.basis);
  ProjectLayer l;
  l.name = r.name.empty() ? "turn " + std::to_string(layer_count + 1) : r.name;
  l.basis = r.basis;
  l.rig.view = r.view;
  l.rig.camera = r.camera;
  l.turn = turn;
  l.clip = r.clip;
  l.time = r.clip.empty() ? 0.0 : r.time;
  l.anchor = r.anchor;
  return l;
}

ProjectLayer author_turn_layer(const TurnRequest& r, const Model& seen, const Image& mask,
                               const Eigen::Vector2d& depth_range, const std::vector<float>& depth,
                               size_t layer_count, size_t* part_count) {
  const Camera camera = make_orbit_camera(r.view, r.camera);
  const std::vector<Eigen::Vector3d> part = part_points(seen, camera, mask, depth_range, depth);
  if (part_count) *part_count = part.size();
  const std::vector<Eigen::Vector3d> all = model_points(seen);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : all) centroid += p;
  if (!all.empty()) centroid /= static_cast<double>(all.size());
  return turn_project_layer(r, make_turn(r, camera, part, centroid), layer_count);
}

std::string describe_turn(const TurnLayer& t) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "pivot %.4g,%.4g,%.4g; box half extents %.4g,%.4g,%.4g about %.4g,%.4g,%.4g; falloff %.4g; "
                "gains %.4g,%.4g; limits az %.4g..%.4g el %.4g..%.4g degrees; %s%s",
                t.pivot.x(), t.pivot.y(), t.pivot.z(), t.box_half.x(), t.box_half.y(), t.box_half.z(),
                t.box_centre.x(), t.box_centre.y(), t.box_centre.z(), t.falloff, t.gain_azimuth,
                t.gain_elevation, rad_to_deg(t.min_azimuth), rad_to_deg(t.max_azimuth),
                rad_to_deg(t.min_elevation), rad_to_deg(t.max_elevation),
                t.always_on ? "always on" : "weighted by its basis", t.axis ? "; fixed axis" : "");
  return buf;
}

LayerRequest turn_layer_place(const TurnRequest& request) {
  LayerRequest req;
  req.view = request.view;
  req.camera = request.camera;
  req.clip = request.clip;
  req.time = request.time;
  req.anchor = request.anchor;
  return req;
}

}  // namespace anamorph
