// The surface under a pixel: splats composited front to back with their drawn footprints, meshes by
// ray–triangle intersection.
#include "anamorph/render/surface_pick.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/render/splat_projection.h"

namespace anamorph {

namespace {

// Camera depth of the nearest triangle the ray through px hits (z > 0), or +inf.
double mesh_hit_depth(const Model& model, const Camera& camera, const Eigen::Vector2d& px) {
  const Eigen::Vector3d dir = camera.unproject(px, 1.0);  // camera space, z = 1
  double best = std::numeric_limits<double>::infinity();
  for (const TriMesh& m : model.meshes) {
    for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
      Eigen::Vector3d p[3];
      bool ok = true;
      for (int k = 0; k < 3; ++k) {
        const int v = m.faces(f, k);
        if (v < 0 || v >= m.vertices.rows()) {
          ok = false;
          break;
        }
        p[k] = camera.to_camera(m.vertices.row(v).transpose().cast<double>());
      }
      if (!ok || !p[0].allFinite() || !p[1].allFinite() || !p[2].allFinite()) continue;
      // Möller–Trumbore with the ray o = 0, d = dir: t is the camera depth (d.z = 1). Both windings.
      const Eigen::Vector3d e1 = p[1] - p[0], e2 = p[2] - p[0], h = dir.cross(e2);
      const double a = e1.dot(h);
      if (std::abs(a) < 1e-14) continue;
      const Eigen::Vector3d s = -p[0];
      const double u = s.dot(h) / a;
      if (u < 0 || u > 1) continue;
      const Eigen::Vector3d q = s.cross(e1);
      const double v = dir.dot(q) / a;
      if (v < 0 || u + v > 1) continue;
      const double t = e2.dot(q) / a;
      if (t > 0 && t < best) best = t;
    }
  }
  return best;
}

}  // namespace

std::optional<SurfacePick> pick_surface(const Model& model, const Camera& camera, const Eigen::Vector2d& px,
                                        double opacity) {
  if (camera.width < 1 || camera.height < 1)
    throw InputError("pick: the camera has no image size (" + std::to_string(camera.width) + "x" +
                     std::to_string(camera.height) + ")");
  if (!(opacity > 0 && opacity < 1))
    throw InputError("pick: the opacity threshold must lie in (0, 1), got " + std::to_string(opacity));
  if (!px.allFinite() || px.x() < 0 || px.y() < 0 || px.x() > camera.width || px.y() > camera.height)
    return std::nullopt;
  const double mesh_z = mesh_hit_depth(model, camera, px);
  // Splats whose footprint may cover px (a cheap conservative bound first, then the drawn ellipse).
  const SplatCloud& s = model.splats;
  const Eigen::Matrix3f W = camera.R.cast<float>();
  const Eigen::Vector3f t = camera.t.cast<float>();
  const float fmax = static_cast<float>(std::max(camera.fx, camera.fy));
  const float kmax = splat_extent_sigmas(kSplatMaxAlpha);
  // |x/z|, |y/z| are clamped to 1.3× the frustum in the footprint's Jacobian (kSplatFrustumClamp).
  const float tan_x = kSplatFrustumClamp *
                      static_cast<float>(std::max(camera.cx, camera.width - camera.cx) / camera.fx),
              tan_y = kSplatFrustumClamp *
                      static_cast<float>(std::max(camera.cy, camera.height - camera.cy) / camera.fy);
  const float jac_factor = std::sqrt(2.f + tan_x * tan_x + tan_y * tan_y);  // ‖J‖_F · z / f
  std::vector<std::pair<float, float>> hits;                                // (depth, α)
  for (size_t i = 0; i < s.size(); ++i) {
    const auto row = static_cast<Eigen::Index>(i);
    const Eigen::Vector3f p = W * s.positions.row(row).transpose() + t;
    if (!(p.z() > kSplatNearZ) || !(p.z() < mesh_z)) continue;
    const float sigma = std::exp(s.log_scales.row(row).maxCoeff());
    const float r_px = fmax / p.z() * jac_factor * sigma;
    const float bound = kmax * std::sqrt(r_px * r_px + kSplatLowPass) + 1.f;
    const Eigen::Vector2d c = camera.project_camera(p.cast<double>());
    if (!std::isfinite(bound) || !c.allFinite() || (c - px).norm() > bound) continue;
    const ProjectedSplat ps = project_splat(s, i, camera);
    if (!ps.visible) continue;
    const Eigen::Vector2f d = px.cast<float>() - ps.center;
    const float alpha = std::min(kSplatMaxAlpha, ps.opacity * std::exp(-0.5f * d.dot(ps.conic * d)));
    if (alpha >= kSplatMinAlpha) hits.emplace_back(ps.depth, alpha);
  }
  std::sort(hits.begin(), hits.end());
  double transmittance = 1.0;
  for (const auto& [depth, alpha] : hits) {
    transmittance *= 1.0 - alpha;
    if (1.0 - transmittance >= opacity) {
      SurfacePick pick;
      pick.depth = depth;
      pick.point = camera.to_world(camera.unproject(px, depth));
      return pick;
    }
  }
  if (std::isfinite(mesh_z)) {
    SurfacePick pick;
    pick.depth = mesh_z;
    pick.point = camera.to_world(camera.unproject(px, mesh_z));
    pick.on_mesh = true;
    return pick;
  }
  return std::nullopt;
}

}  // namespace anamorph

namespace anamorph {

std::vector<float> surface_depth_image(const Model& model, const Camera& camera, double opacity) {
  if (camera.width < 1 || camera.height < 1)
    throw InputError("depth image: the camera has no image size (" + std::to_string(camera.width) + "x" +
                     std::to_string(camera.height) + ")");
  if (!(opacity > 0 && opacity < 1))
    throw InputError("depth image: the opacity threshold must lie in (0, 1), got " + std::to_string(opacity));
  const int w = camera.width, h = camera.height;
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  const float inf = std::numeric_limits<float>::infinity();
  // Meshes: a z-buffer. 1/z is affine in screen space, so it is interpolated barycentrically.
  std::vector<float> mesh_z(n, inf);
  for (const TriMesh& m : model.meshes)
    for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
      Eigen::Vector3d p[3];
      Eigen::Vector2d q[3];
      bool ok = true;
      for (int k = 0; k < 3 && ok; ++k) {
        const int v = m.faces(f, k);
        ok = v >= 0 && v < m.vertices.rows();
        if (!ok) break;
        p[k] = camera.to_camera(m.vertices.row(v).transpose().cast<double>());
        ok = p[k].allFinite() && p[k].z() > 1e-9;  // triangles crossing the camera plane are left out
        if (ok) q[k] = camera.project_camera(p[k]);
      }
      if (!ok) continue;
      const double area = (q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x();
      if (std::abs(area) < 1e-12) continue;
      const double x0 = std::min({q[0].x(), q[1].x(), q[2].x()}),
                   x1 = std::max({q[0].x(), q[1].x(), q[2].x()});
      const double y0 = std::min({q[0].y(), q[1].y(), q[2].y()}),
                   y1 = std::max({q[0].y(), q[1].y(), q[2].y()});
      const int i0 = std::max(0, static_cast<int>(std::floor(x0 - 0.5))),
                i1 = std::min(w - 1, static_cast<int>(std::ceil(x1 - 0.5)));
      const int j0 = std::max(0, static_cast<int>(std::floor(y0 - 0.5))),
                j1 = std::min(h - 1, static_cast<int>(std::ceil(y1 - 0.5)));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const Eigen::Vector2d c(i + 0.5, j + 0.5);
          double b[3];
          for (int k = 0; k < 3; ++k) {
            const Eigen::Vector2d &a = q[(k + 1) % 3], &e = q[(k + 2) % 3];
            b[k] = ((e - a).x() * (c - a).y() - (e - a).y() * (c - a).x()) / area;
          }
          if (b[0] < 0 || b[1] < 0 || b[2] < 0) continue;
          const double z = 1.0 / (b[0] / p[0].z() + b[1] / p[1].z() + b[2] / p[2].z());
          float& dst = mesh_z[static_cast<size_t>(j) * w + i];
          dst = std::min(dst, static_cast<float>(z));
        }
    }
  // Splats: front to back, each pixel's transmittance until its opacity reaches the threshold.
  const SplatCloud& s = model.splats;
  std::vector<ProjectedSplat> ps;
  ps.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    ProjectedSplat p = project_splat(s, i, camera);
    if (p.visible) ps.push_back(p);
  }
  std::sort(ps.begin(), ps.end(),
            [](const ProjectedSplat& a, const ProjectedSplat& b) { return a.depth < b.depth; });
  std::vector<float> transmittance(n, 1.f), out(n, std::numeric_limits<float>::quiet_NaN());
  std::vector<uint8_t> done(n, 0);
  const float stop = static_cast<float>(1.0 - opacity);
  for (const ProjectedSplat& p : ps) {
    const int i0 = std::max(0, static_cast<int>(std::floor(p.center.x())) - p.radius),
              i1 = std::min(w - 1, static_cast<int>(std::floor(p.center.x())) + p.radius);
    const int j0 = std::max(0, static_cast<int>(std::floor(p.center.y())) - p.radius),
              j1 = std::min(h - 1, static_cast<int>(std::floor(p.center.y())) + p.radius);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const size_t k = static_cast<size_t>(j) * w + i;
        if (done[k] || !(p.depth < mesh_z[k])) continue;
        const Eigen::Vector2f d = Eigen::Vector2f(i + 0.5f, j + 0.5f) - p.center;
        const float alpha = std::min(kSplatMaxAlpha, p.opacity * std::exp(-0.5f * d.dot(p.conic * d)));
        if (alpha < kSplatMinAlpha) continue;
        transmittance[k] *= 1.f - alpha;
        if (transmittance[k] <= stop) {
          out[k] = p.depth;
          done[k] = 1;
        }
      }
  }
  for (size_t k = 0; k < n; ++k)
    if (!done[k] && std::isfinite(mesh_z[k])) out[k] = mesh_z[k];
  return out;
}

}  // namespace anamorph
