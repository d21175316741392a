// Mirrored layers and the model's reflection plane (anamorph/project/mirror.h).
#include "anamorph/project/mirror.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <string>

#include "anamorph/core/error.h"

namespace anamorph {

namespace {

// A k-d tree over 3D points (median splits, leaves of up to 8 points), exact nearest neighbour.
class KdTree {
 public:
  explicit KdTree(const std::vector<Eigen::Vector3d>& pts) : pts_(pts), idx_(pts.size()) {
    std::iota(idx_.begin(), idx_.end(), 0);
    nodes_.reserve(2 * pts.size() / kLeaf + 2);
    build(0, idx_.size());
  }
  // Index of the point nearest to q and its squared distance.
  size_t nearest(const Eigen::Vector3d& q, double& best_d2) const {
    best_d2 = std::numeric_limits<double>::infinity();
    size_t best = 0;
    search(0, q, best, best_d2);
    return best;
  }

 private:
  static constexpr size_t kLeaf = 8;
  struct Node {
    size_t begin, end;  // range of idx_
    int axis = -1;      // −1: leaf
    double split = 0;
    int left = -1, right = -1;
  };
  int build(size_t b, size_t e) {
    const int id = static_cast<int>(nodes_.size());
    nodes_.push_back({b, e});
    if (e - b <= kLeaf) return id;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (size_t i = b; i < e; ++i) lo = lo.cwiseMin(pts_[idx_[i]]), hi = hi.cwiseMax(pts_[idx_[i]]);
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const size_t m = b + (e - b) / 2;
    std::nth_element(idx_.begin() + static_cast<long>(b), idx_.begin() + static_cast<long>(m),
                     idx_.begin() + static_cast<long>(e),
                     [&](size_t x, size_t y) { return pts_[x][axis] < pts_[y][axis]; });
    const double split = pts_[idx_[m]][axis];
    const int left = build(b, m);
    const int right = build(m, e);
    nodes_[static_cast<size_t>(id)].axis = axis;
    nodes_[static_cast<size_t>(id)].split = split;
    nodes_[static_cast<size_t>(id)].left = left;
    nodes_[static_cast<size_t>(id)].right = right;
    return id;
  }
  void search(int id, const Eigen::Vector3d& q, size_t& best, double& best_d2) const {
    const Node& n = nodes_[static_cast<size_t>(id)];
    if (n.axis < 0) {
      for (size_t i = n.begin; i < n.end; ++i) {
        const double d2 = (pts_[idx_[i]] - q).squaredNorm();
        if (d2 < best_d2) best_d2 = d2, best = idx_[i];
      }
      return;
    }
    const double diff = q[n.axis] - n.split;
    search(diff < 0 ? n.left : n.right, q, best, best_d2);
    if (diff * diff < best_d2) search(diff < 0 ? n.right : n.left, q, best, best_d2);
  }
  const std::vector<Eigen::Vector3d>& pts_;
  std::vector<size_t> idx_;
  std::vector<Node> nodes_;
};

struct IcpResult {
  MirrorPlane plane;
  double rms = 0;
  int iterations = 0;
};

// Trimmed RMS of the reflected points' nearest-neighbour distances, and the refit plane.
double match(const std::vector<Eigen::Vector3d>& pts, const KdTree& tree, const MirrorPlane& plane,
             MirrorPlane* refit) {
  const size_t n = pts.size();
  std::vector<double> d2(n);
  std::vector<size_t> nn(n);
  for (size_t i = 0; i < n; ++i) nn[i] = tree.nearest(plane.reflect(pts[i]), d2[i]);
  std::vector<double> sorted = d2;
  const size_t keep = std::max<size_t>(1, n * 9 / 10);
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(keep - 1), sorted.end());
  const double cut = sorted[keep - 1];
  double sum = 0;
  size_t used = 0;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mid = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n && used < keep; ++i) {
    if (d2[i] > cut) continue;
    sum += d2[i];
    ++used;
    // p and its partner m lie mirrored: p − m is along the normal, (p + m)/2 on the plane.
    const Eigen::Vector3d diff = pts[i] - pts[nn[i]];
    C += diff * diff.transpose();
    mid += 0.5 * (pts[i] + pts[nn[i]]);
  }
  if (refit) {
    mid /= static_cast<double>(used);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    Eigen::Vector3d nrm =
        es.eigenvalues()[2] > 1e-300 ? Eigen::Vector3d(es.eigenvectors().col(2)) : plane.normal;
    if (nrm.dot(plane.normal) < 0) nrm = -nrm;
    refit->normal = nrm.normalized();
    refit->d = refit->normal.dot(mid);
  }
  return std::sqrt(sum / static_cast<double>(used));
}

IcpResult reflective_icp(const std::vector<Eigen::Vector3d>& pts, const KdTree& tree, MirrorPlane plane,
                         int max_iterations) {
  IcpResult r;
  for (r.iterations = 0; r.iterations < max_iterations; ++r.iterations) {
    MirrorPlane next;
    match(pts, tree, plane, &next);
    const double change = (next.normal - plane.normal).norm() + std::abs(next.d - plane.d);
    plane = next;
    if (change < 1e-10) break;
  }
  r.plane = plane;
  r.rms = match(pts, tree, plane, nullptr);
  return r;
}

}  // namespace

MirrorPlane make_mirror_plane(const Eigen::Vector4d& nd) {
  if (!nd.allFinite()) throw InputError("mirror plane: nx, ny, nz and d must be finite numbers");
  const double len = nd.head<3>().norm();
  if (!(len > 1e-12)) throw InputError("mirror plane: the normal (nx, ny, nz) is zero");
  MirrorPlane p;
  p.normal = nd.head<3>() / len;
  p.d = nd[3] / len;
  return p;
}

std::vector<Eigen::Vector3d> model_points(const Model& model) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(model.splats.size());
  for (Eigen::Index i = 0; i < model.splats.positions.rows(); ++i)
    out.emplace_back(model.splats.positions.row(i).transpose().cast<double>());
  for (const TriMesh& m : model.meshes)
    for (Eigen::Index i = 0; i < m.vertices.rows(); ++i)
      out.emplace_back(m.vertices.row(i).transpose().cast<double>());
  return out;
}

MirrorPlane axis_mirror_plane(const std::vector<Eigen::Vector3d>& points, int axis) {
  if (points.empty()) throw InputError("mirror plane: the model has no points");
  if (axis < 0 || axis > 2) throw InputError("mirror plane: axis must be x, y or z");
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  MirrorPlane plane;
  plane.normal = Eigen::Vector3d::Unit(axis);
  plane.d = 0.5 * (lo[axis] + hi[axis]);
  return plane;
}

SymmetryFit fit_mirror_plane(const std::vector<Eigen::Vector3d>& all, int max_points, int max_iterations) {
  if (all.size() < 4) throw InputError("mirror plane: need at least 4 points to fit a plane");
  for (const auto& p : all)
    if (!p.allFinite()) throw InputError("mirror plane: the model has non-finite points");
  std::vector<Eigen::Vector3d> pts;
  const size_t cap = static_cast<size_t>(std::max(4, max_points));
  const size_t step = (all.size() + cap - 1) / cap;
  for (size_t i = 0; i < all.size(); i += step) pts.push_back(all[i]);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), lo = pts[0], hi = pts[0];
  for (const auto& p : pts) mean += p, lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) C += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  const KdTree tree(pts);
  SymmetryFit best;
  best.residual = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    MirrorPlane start;
    start.normal = es.eigenvectors().col(k).normalized();
    start.d = start.normal.dot(mean);
    const IcpResult r = reflective_icp(pts, tree, start, max_iterations);
    if (r.rms < best.residual) {
      best.plane = r.plane;
      best.residual = r.rms;
      best.iterations = r.iterations;
    }
  }
  // A canonical sign: the normal's largest component positive.
  int axis = 0;
  best.plane.normal.cwiseAbs().maxCoeff(&axis);
  if (best.plane.normal[axis] < 0) best.plane.normal = -best.plane.normal, best.plane.d = -best.plane.d;
  const double diag = (hi - lo).norm();
  best.relative = diag > 0 ? best.residual / diag : 0.0;
  return best;
}

MirrorPlane upright_mirror_plane(const MirrorPlane& plane, const Eigen::Vector3d& centre, double* tilt_deg) {
  const Eigen::Vector3d on = centre - (plane.normal.dot(centre) - plane.d) * plane.normal;
  MirrorPlane out;
  const Eigen::Vector3d flat(plane.normal.x(), 0.0, plane.normal.z());
  if (std::abs(plane.normal.y()) > flat.norm())
    out.normal = Eigen::Vector3d(0.0, plane.normal.y() > 0 ? 1.0 : -1.0, 0.0);
  else
    out.normal = flat.normalized();
  out.d = out.normal.dot(on);
  if (tilt_deg) *tilt_deg = rad_to_deg(std::acos(std::clamp(out.normal.dot(plane.normal), -1.0, 1.0)));
  return out;
}

ProjectLayer mirror_layer(const ProjectLayer& layer, const MirrorPlane& plane) {
  if (layer.turn)
    throw InputError("layer '" + layer.name + "' is a turn layer: mirroring a turn layer is not supported");
  const Rig& rig = layer.rig;
  const Camera cam = make_orbit_camera(rig.view, rig.camera);
  const Eigen::Matrix3d S = Eigen::Matrix3d::Identity() - 2.0 * plane.normal * plane.normal.transpose();
  // The reflected camera made proper by the image flip x' = W − x.
  const Eigen::Matrix3d F = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  const Eigen::Matrix3d r_m = F * cam.R * S;
  OrbitParams params = rig.camera;
  params.target = plane.reflect(rig.camera.target);
  const Eigen::Vector3d eye = plane.reflect(cam.eye());
  const Eigen::Vector3d dir = (eye - params.target).normalized();
  OrbitView view;
  view.polar = std::asin(std::clamp(dir.y(), -1.0, 1.0));
  if (std::abs(std::cos(view.polar)) > 1e-9) {
    view.azimuth = std::atan2(dir.x(), dir.z());
  } else {  // straight up or down: the azimuth is the one whose right vector is the reflected camera's
    const Eigen::Vector3d r = r_m.row(0).transpose();
    view.azimuth = std::atan2(-r.z(), r.x());
  }
  view.azimuth = wrap_angle(view.azimuth);
  const Camera orbit = make_orbit_camera(view, params);
  // Camera-space map from the reflected camera to the orbit camera: a roll about the optical axis.
  const Eigen::Matrix3d roll = orbit.R * r_m.transpose();
  const Eigen::Matrix2d A = roll.topLeftCorner<2, 2>() * Eigen::Vector2d(-1, 1).asDiagonal();
  // The image map M(p) = c + A (p − c) must be a flip along an image axis (the rig's skirt fills an
  // axis-aligned box): x flip for a vertical plane, y flip for a horizontal one.
  Eigen::Matrix2d a_round = A.array().round().matrix();
  if ((A - a_round).cwiseAbs().maxCoeff() > 1e-6 || std::abs(a_round.determinant() + 1) > 1e-9 ||
      a_round(0, 1) != 0 || a_round(1, 0) != 0)
    throw InputError(
        "mirror layer '" + layer.name +
        "': the plane is neither vertical nor horizontal (its reflection turns the view's up direction); "
        "a mirrored layer needs a plane with a horizontal normal or a vertical one");
  const Eigen::Vector2d c(0.5 * rig.camera.width, 0.5 * rig.camera.height);
  const auto M = [&](const Eigen::Vector2d& p) -> Eigen::Vector2d { return c + a_round * (p - c); };
  const auto map_rows = [&](Eigen::MatrixX2d& P) {
    for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) = M(P.row(i).transpose()).transpose();
  };
  const auto map_outlines = [&](std::vector<Outline>& outlines) {
    for (Outline& o : outlines) {
      map_rows(o.points);
      o.points = o.points.colwise().reverse().eval();  // keep the winding
    }
  };

  ProjectLayer out = layer;
  out.name = layer.name + " (mirror)";
  Rig& m = out.rig;
  m.view = view;
  m.camera = params;
  map_rows(m.mesh.vertices);
  map_rows(m.mesh.skirt_points);
  m.mesh.triangles.col(1).swap(m.mesh.triangles.col(2));  // a reflection turns each triangle over
  m.mesh.skirt_triangles.col(1).swap(m.mesh.skirt_triangles.col(2));
  const Eigen::Vector2d b0 = M(rig.mesh.skirt_box.head<2>()), b1 = M(rig.mesh.skirt_box.tail<2>());
  m.mesh.skirt_box << std::min(b0.x(), b1.x()), std::min(b0.y(), b1.y()), std::max(b0.x(), b1.x()),
      std::max(b0.y(), b1.y());
  map_outlines(m.silhouette.outlines);
  for (Eigen::Vector2d& s : m.silhouette.hole_seeds) s = M(s);
  map_outlines(m.silhouette.region.outlines);
  if (m.silhouette.region.kind == "pick") m.silhouette.region.pick = M(m.silhouette.region.pick);
  // T'_j = M T_j M: rest c'_j = M(c_j), translation A t_j, rotation −θ_j (A is a reflection).
  for (RigHandle& h : m.handles) {
    h.rest = M(h.rest);
    h.translation = a_round * h.translation;
    h.rotation = -h.rotation;
  }
  return out;
}

std::array<Eigen::Vector2d, 2> mirror_line_in_image(const MirrorPlane& plane, const Camera& camera,
                                                    const Eigen::Vector3d& centre) {
  const Eigen::Vector3d n = plane.normal.normalized();
  const Eigen::Vector3d p0 = centre - (n.dot(centre) - plane.d) * n, eye = camera.eye();
  const Eigen::Vector3d view = p0 - eye;
  const double dist = view.norm();
  if (!(dist > 0) || !(camera.to_camera(p0).z() > 0))
    throw InputError("mirror line: the mirror plane's centre is not in front of the camera");
  const Eigen::Vector3d across = n.cross(view / dist);
  if (!(across.norm() > std::sin(M_PI / 180.0)))
    throw InputError(
        "mirror line: the mirror plane is seen face on (its normal along the view): it has no line");
  const Eigen::Vector3d p1 = p0 + 0.1 * dist * across.normalized();
  return {camera.project(p0), camera.project(p1)};
}

std::array<Eigen::Vector2d, 2> model_mirror_line(const Model& model, const Camera& camera, SymmetryFit* fit) {
  const std::vector<Eigen::Vector3d> pts = model_points(model);
  const SymmetryFit f = fit_mirror_plane(pts);
  if (fit) *fit = f;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& q : pts) centre += q;
  centre /= static_cast<double>(pts.size());
  return mirror_line_in_image(f.plane, camera, centre);
}

MirrorPlane parse_mirror_plane(const std::string& text, const Model& model, SymmetryFit* fit,
                               double* tilt_deg) {
  const std::string what = "mirror plane: expected auto, x, y, z or NX,NY,NZ,D, got '" + text + "'";
  if (text == "x" || text == "y" || text == "z") return axis_mirror_plane(model_points(model), text[0] - 'x');
  if (text == "auto") {
    const std::vector<Eigen::Vector3d> pts = model_points(model);
    const SymmetryFit f = fit_mirror_plane(pts);
    if (fit) *fit = f;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& q : pts) centre += q;
    centre /= static_cast<double>(pts.size());
    double tilt = 0;
    const MirrorPlane upright = upright_mirror_plane(f.plane, centre, &tilt);
    if (tilt_deg) *tilt_deg = tilt;
    return upright;
  }
  Eigen::Vector4d v;
  size_t start = 0;
  for (int k = 0; k < 4; ++k) {
    const size_t comma = text.find(',', start);
    if ((k < 3) != (comma != std::string::npos)) throw InputError(what);
    const std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    char* end = nullptr;
    v[k] = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size()) throw InputError(what);
    start = comma + 1;
  }
  return make_mirror_plane(v);
}

}  // namespace anamorph
