// Rig construction, skinning and fold-over detection (see anamorph/rig/rig.h).
#include "anamorph/rig/rig.h"

#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/rig/region.h"

namespace anamorph {
namespace {

std::string fmt(const Eigen::Vector2d& p) {
  return "(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ")";
}

void check_points_in_image(const std::vector<Eigen::Vector2d>& pts, int w, int h, const char* fn) {
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d& p = pts[i];
    if (!p.allFinite() || p.x() < 0 || p.y() < 0 || p.x() > w || p.y() > h)
      throw InputError(std::string(fn) + ": handle point " + std::to_string(i) + " " + fmt(p) +
                       " is not finite or lies outside the " + std::to_string(w) + "x" + std::to_string(h) +
                       " image");
  }
}

// With a region, handles must lie inside it and off its border (where the map is fixed).
void check_points_in_region(const std::vector<Eigen::Vector2d>& pts, const SilhouetteRegion& region,
                            const char* fn, const std::string& source) {
  if (region.empty()) return;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (!region_contains(region, pts[i]))
      throw InputError(std::string(fn) + ": handle point " + std::to_string(i) + " " + fmt(pts[i]) +
                       " lies outside the layer's region (" + source + ")");
    if (region_border_distance(region, pts[i]) <= 0.5)
      throw InputError(std::string(fn) + ": handle point " + std::to_string(i) + " " + fmt(pts[i]) +
                       " lies on the border of the layer's region (" + source + "), where the map is fixed");
  }
}

}  // namespace

Eigen::Vector2d handle_transform(const RigHandle& h, const Eigen::Vector2d& x) {
  const double c = std::cos(h.rotation), s = std::sin(h.rotation);
  const Eigen::Vector2d d = x - h.rest;
  return Eigen::Vector2d(c * d.x() - s * d.y(), s * d.x() + c * d.y()) + h.rest + h.translation;
}

// Linear interpolation of per-vertex values W (#C × k) on the triangle mesh (C, F) at the points V
// (#V × 2); NaN rows for points in no triangle (beyond a 1e-6 barycentric slack, taking the triangle
// nearest to containing the point). Point location through a bucket grid of the triangles' boxes.
static Eigen::MatrixXd interpolate_on_mesh(const Eigen::MatrixX2d& C, const Eigen::MatrixX3i& F,
                                           const Eigen::MatrixXd& W, const Eigen::MatrixX2d& V) {
  Eigen::MatrixXd out(V.rows(), W.cols());
  if (F.rows() == 0 || V.rows() == 0) {
    out.setConstant(std::numeric_limits<double>::quiet_NaN());
    return out;
  }
  const Eigen::Vector2d lo = C.colwise().minCoeff().transpose(), hi = C.colwise().maxCoeff().transpose();
  // About one triangle per cell on average.
  const double cell = std::max(std::sqrt((hi - lo).prod() / static_cast<double>(F.rows())), 1e-9);
  const int nx = std::clamp(static_cast<int>((hi.x() - lo.x()) / cell) + 1, 1, 4096);
  const int ny = std::clamp(static_cast<int>((hi.y() - lo.y()) / cell) + 1, 1, 4096);
  auto cx = [&](double x) { return std::clamp(static_cast<int>((x - lo.x()) / cell), 0, nx - 1); };
  auto cy = [&](double y) { return std::clamp(static_cast<int>((y - lo.y()) / cell), 0, ny - 1); };
  std::vector<int> start(static_cast<size_t>(nx) * ny + 1, 0), items;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> cursor;
    if (pass == 1) {
      for (size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
      items.resize(static_cast<size_t>(start.back()));
      cursor.assign(start.begin(), start.end() - 1);
    }
    for (Eigen::Index t = 0; t < F.rows(); ++t) {
      const Eigen::Vector2d a = C.row(F(t, 0)), b = C.row(F(t, 1)), c = C.row(F(t, 2));
      const int i0 = cx(std::min({a.x(), b.x(), c.x()})), i1 = cx(std::max({a.x(), b.x(), c.x()}));
      const int j0 = cy(std::min({a.y(), b.y(), c.y()})), j1 = cy(std::max({a.y(), b.y(), c.y()}));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const size_t k = static_cast<size_t>(j) * nx + i;
          if (pass == 0)
            ++start[k + 1];
          else
            items[static_cast<size_t>(cursor[k]++)] = static_cast<int>(t);
        }
    }
  }
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const Eigen::Vector2d q = V.row(v);
    const size_t k = static_cast<size_t>(cy(q.y())) * nx + cx(q.x());
    int best = -1;
    double best_min = -1e-6, l1b = 0, l2b = 0;
    for (int e = start[k]; e < start[k + 1]; ++e) {
      const int t = items[static_cast<size_t>(e)];
      const Eigen::Vector2d a = C.row(F(t, 0)), e1 = C.row(F(t, 1)).transpose() - a,
                            e2 = C.row(F(t, 2)).transpose() - a, d = q - a;
      const double det = e1.x() * e2.y() - e1.y() * e2.x();
      const double l1 = (e2.y() * d.x() - e2.x() * d.y()) / det,
                   l2 = (-e1.y() * d.x() + e1.x() * d.y()) / det;
      const double mn = std::min({l1, l2, 1.0 - l1 - l2});
      if (mn >= best_min) {
        best_min = mn;
        best = t;
        l1b = l1;
        l2b = l2;
      }
    }
    if (best < 0) {
      out.row(v).setConstant(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    out.row(v) = (1 - l1b - l2b) * W.row(F(best, 0)) + l1b * W.row(F(best, 1)) + l2b * W.row(F(best, 2));
  }
  return out;
}

namespace {

constexpr double kOnSegment = 1e-6;  // px: a rig vertex this close to a bone or cage edge is on it

double param_on_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        double& dist) {
  const Eigen::Vector2d ab = b - a;
  const double l2 = ab.squaredNorm();
  double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  dist = (a + t * ab - p).norm();
  if (p == a) t = 0.0, dist = 0.0;
  if (p == b) t = 1.0, dist = 0.0;
  return t;
}

// Re-triangulates the rig with all its handles' rest points and its shapes' constraints and re-assigns
// the handles' vertices (a snapped point handle moves to the new nearest vertex). Bones' first points
// and cage corners must have been inserted exactly.
void remesh(Rig& rig) {
  std::vector<Eigen::Vector2d> pts;
  for (const RigHandle& h : rig.handles) pts.push_back(h.rest);
  Triangulation tri =
      triangulate_silhouette(rig.silhouette, pts, rig.mesh_options, rig_mesh_constraints(rig));
  rig.mesh = std::move(tri.mesh);
  for (size_t k = 0; k < rig.handles.size(); ++k) {
    rig.handles[k].vertex = tri.handle_vertices[k];
    rig.handles[k].rest = rig.mesh.vertices.row(tri.handle_vertices[k]).transpose();
  }
  for (size_t b = 0; b < rig.bones.size(); ++b)
    if ((rig.handles[static_cast<size_t>(rig.bones[b].handle)].rest - rig.bones[b].from).norm() > 1e-9)
      throw InputError("bone " + std::to_string(b) + ": its first point " + fmt(rig.bones[b].from) +
                       " does not lie inside the silhouette (more than 0.5 px from its outline)");
  for (size_t c = 0; c < rig.cages.size(); ++c)
    for (size_t k = 0; k < rig.cages[c].corners.size(); ++k)
      if ((rig.handles[static_cast<size_t>(rig.cages[c].handles[k])].rest - rig.cages[c].corners[k]).norm() >
          1e-9)
        throw InputError("cage " + std::to_string(c) + ": corner " + std::to_string(k) + " " +
                         fmt(rig.cages[c].corners[k]) +
                         " does not lie inside the silhouette (more than 0.5 px from its outline)");
}

// Coarse-to-fine seed for the active sets: the (unnormalised) weights of a kCoarsen× coarser mesh of
// the same silhouette, handles and shapes (itself seeded the same way while it is big), interpolated
// at the vertices V (NaN → no information). Empty when the coarse mesh cannot be built (e.g. two
// handles snap to one coarse vertex).
constexpr double kCoarsen = 4.0;
constexpr Eigen::Index kMinSeeded = 800;
constexpr double kSeedZero = 1e-4;

Eigen::MatrixXd coarse_guess(const Rig& rig, const Eigen::MatrixX2d& V, const BbwOptions& bbw) {
  try {
    Rig coarse;
    coarse.silhouette = rig.silhouette;
    coarse.mesh_options = rig.mesh_options;
    coarse.mesh_options.max_area_px2 *= kCoarsen;
    coarse.handles = rig.handles;
    coarse.bones = rig.bones;
    coarse.cages = rig.cages;
    coarse.cuts = rig.cuts;
    remesh(coarse);
    // A mesh that refinement keeps fine (small input angles, e.g. where a cut meets a cusp of the
    // outline) would make the recursion go on and on: no seed then.
    if (coarse.mesh.vertices.rows() * 2 > V.rows()) return {};
    BbwSolver solver(coarse.mesh.vertices, coarse.mesh.triangles, rig_bbw_constraints(coarse), bbw,
                     region_border_vertices(coarse.mesh, coarse.silhouette.region));
    Eigen::MatrixXd seed;
    if (coarse.mesh.vertices.rows() > kMinSeeded) seed = coarse_guess(coarse, coarse.mesh.vertices, bbw);
    Eigen::MatrixXd w_coarse;
    try {
      w_coarse = seed.size() ? solver.solve_unnormalized(seed) : solver.solve_unnormalized();
    } catch (const InputError&) {
      w_coarse = solver.solve_unnormalized();
    }
    Eigen::MatrixXd guess = interpolate_on_mesh(coarse.mesh.vertices, coarse.mesh.triangles, w_coarse, V);
    // Interpolation smears the coarse zero front into small positive values; reading those as zero
    // too gives smaller first systems, and the band sweeps release what should be free (measured:
    // docs/performance.md, "2D rig").
    for (Eigen::Index i = 0; i < guess.size(); ++i)
      if (guess.data()[i] < kSeedZero) guess.data()[i] = 0.0;
    return guess;
  } catch (const InputError&) {
    return {};
  }
}

void check_shapes(const Rig& rig, const RigShapes& shapes, const char* fn) {
  const int w = rig.silhouette.width, h = rig.silhouette.height;
  auto in_image = [&](const Eigen::Vector2d& p, const std::string& what) {
    if (!p.allFinite() || p.x() < 0 || p.y() < 0 || p.x() > w || p.y() > h)
      throw InputError(std::string(fn) + ": " + what + " " + fmt(p) + " is not finite or lies outside the " +
                       std::to_string(w) + "x" + std::to_string(h) + " image");
  };
  const size_t old_bones = rig.bones.size();
  for (size_t b = 0; b < shapes.bones.size(); ++b) {
    const RigBone& bone = shapes.bones[b];
    const std::string name = "bone " + std::to_string(old_bones + b);
    in_image(bone.from, name + " point");
    in_image(bone.to, name + " point");
    if ((bone.to - bone.from).norm() < 0.5)
      throw InputError(std::string(fn) + ": " + name + " is shorter than 0.5 px");
    if (bone.parent >= static_cast<int>(old_bones + b) || bone.parent < -1)
      throw InputError(std::string(fn) + ": " + name + ": parent " + std::to_string(bone.parent) +
                       " is not an earlier bone");
  }
  for (size_t c = 0; c < shapes.cages.size(); ++c) {
    const RigCage& cage = shapes.cages[c];
    const std::string name = "cage " + std::to_string(rig.cages.size() + c);
    if (cage.corners.size() < 3)
      throw InputError(std::string(fn) + ": " + name + " has fewer than 3 corners");
    for (const Eigen::Vector2d& p : cage.corners) in_image(p, name + " corner");
  }
  for (size_t c = 0; c < shapes.cuts.size(); ++c) {
    const std::string name = "cut " + std::to_string(rig.cuts.size() + c);
    if (shapes.cuts[c].points.size() < 2)
      throw InputError(std::string(fn) + ": " + name + " has fewer than 2 points");
    for (const Eigen::Vector2d& p : shapes.cuts[c].points) in_image(p, name + " point");
  }
}

// Appends the shapes' handles (bones, then cage corners) and the shapes; returns the indices of the
// new handles, bones and cages (the points' handles are appended by the caller first).
void append_shapes(Rig& rig, const RigShapes& shapes, AddedShapes& added) {
  for (const RigBone& b : shapes.bones) {
    RigBone bone = b;
    bone.handle = static_cast<int>(rig.handles.size());
    RigHandle h;
    h.rest = b.from;
    rig.handles.push_back(h);
    added.bones.push_back(static_cast<int>(rig.bones.size()));
    rig.bones.push_back(bone);
  }
  for (const RigCage& c : shapes.cages) {
    RigCage cage;
    cage.corners = c.corners;
    for (const Eigen::Vector2d& p : c.corners) {
      cage.handles.push_back(static_cast<int>(rig.handles.size()));
      RigHandle h;
      h.rest = p;
      rig.handles.push_back(h);
    }
    added.cages.push_back(static_cast<int>(rig.cages.size()));
    rig.cages.push_back(cage);
  }
  rig.cuts.insert(rig.cuts.end(), shapes.cuts.begin(), shapes.cuts.end());
}

}  // namespace

MeshConstraints rig_mesh_constraints(const Rig& rig) {
  MeshConstraints c;
  for (const RigBone& b : rig.bones) c.polylines.push_back({b.from, b.to});
  for (const RigCage& cage : rig.cages) {
    std::vector<Eigen::Vector2d> line = cage.corners;
    line.push_back(cage.corners.front());
    c.polylines.push_back(std::move(line));
  }
  for (const RigCut& cut : rig.cuts) c.cuts.push_back(cut.points);
  return c;
}

BbwConstraints rig_bbw_constraints(const Rig& rig) {
  const Eigen::Index nh = static_cast<Eigen::Index>(rig.handles.size());
  const Eigen::MatrixX2d& V = rig.mesh.vertices;
  std::vector<int> shaped(rig.handles.size(), 0);  // handles of bones and cage corners
  for (const RigBone& b : rig.bones) shaped[static_cast<size_t>(b.handle)] = 1;
  for (const RigCage& c : rig.cages)
    for (int h : c.handles) shaped[static_cast<size_t>(h)] = 1;
  std::vector<int> row_of(static_cast<size_t>(V.rows()), -1);
  BbwConstraints out;
  std::vector<Eigen::RowVectorXd> rows;
  std::vector<std::string> owner;
  auto set = [&](int v, const Eigen::RowVectorXd& row, const std::string& who) {
    int& r = row_of[static_cast<size_t>(v)];
    if (r >= 0) {
      if ((rows[static_cast<size_t>(r)] - row).cwiseAbs().maxCoeff() > 1e-12)
        throw InputError("rig vertex " + std::to_string(v) + " " + fmt(V.row(v).transpose()) + " is on " +
                         owner[static_cast<size_t>(r)] + " and on " + who +
                         " (handles may not cross or touch)");
      return;
    }
    r = static_cast<int>(rows.size());
    rows.push_back(row);
    owner.push_back(who);
    out.vertices.push_back(v);
  };
  for (Eigen::Index j = 0; j < nh; ++j)
    if (!shaped[static_cast<size_t>(j)])
      set(rig.handles[static_cast<size_t>(j)].vertex, Eigen::RowVectorXd::Unit(nh, j),
          "handle " + std::to_string(j));
  for (size_t b = 0; b < rig.bones.size(); ++b) {
    const RigBone& bone = rig.bones[b];
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
      double d = 0;
      param_on_segment(V.row(v).transpose(), bone.from, bone.to, d);
      if (d < kOnSegment)
        set(static_cast<int>(v), Eigen::RowVectorXd::Unit(nh, bone.handle), "bone " + std::to_string(b));
    }
  }
  for (size_t c = 0; c < rig.cages.size(); ++c) {
    const RigCage& cage = rig.cages[c];
    const size_t m = cage.corners.size();
    for (size_t k = 0; k < m; ++k) {
      const Eigen::Vector2d a = cage.corners[k], b = cage.corners[(k + 1) % m];
      const int ha = cage.handles[k], hb = cage.handles[(k + 1) % m];
      for (Eigen::Index v = 0; v < V.rows(); ++v) {
        double d = 0;
        const double t = param_on_segment(V.row(v).transpose(), a, b, d);
        if (d >= kOnSegment) continue;
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(nh);
        row[ha] += 1.0 - t;
        row[hb] += t;
        set(static_cast<int>(v), row, "cage " + std::to_string(c));
      }
    }
  }
  out.values.resize(static_cast<Eigen::Index>(rows.size()), nh);
  for (size_t r = 0; r < rows.size(); ++r) out.values.row(static_cast<Eigen::Index>(r)) = rows[r];
  return out;
}

void solve_weights(Rig& rig, const BbwOptions& bbw) {
  if (rig.handles.empty()) {
    rig.weights.resize(rig.mesh.vertices.rows(), 0);
    return;
  }
  const BbwConstraints constraints = rig_bbw_constraints(rig);
  // Big meshes: seed the active sets from a coarse solve (the optimum is the same, reached in fewer
  // factorisations: the active-set front otherwise walks in about a ring per iteration). The fine
  // solver's assembly runs meanwhile.
  const std::vector<int> pinned = region_border_vertices(rig.mesh, rig.silhouette.region);
  std::unique_ptr<BbwSolver> solver;
  Eigen::MatrixXd guess;
  auto assemble = [&] {
    solver = std::make_unique<BbwSolver>(rig.mesh.vertices, rig.mesh.triangles, constraints, bbw, pinned);
  };
  if (rig.mesh.vertices.rows() > kMinSeeded && !rig.silhouette.outlines.empty()) {
    auto seed = [&] { guess = coarse_guess(rig, rig.mesh.vertices, bbw); };
    if (bbw.parallel) {
      tbb::parallel_invoke(assemble, seed);
    } else {
      assemble();
      seed();
    }
  } else {
    assemble();
  }
  // A coarse mesh may lack what the fine one has (e.g. no border vertex): then no seed.
  const Eigen::Index cols = static_cast<Eigen::Index>(rig.handles.size() + (pinned.empty() ? 0 : 1));
  if (guess.size() && guess.cols() != cols) guess.resize(0, 0);
  rig.weights = guess.size() ? solver->solve(guess) : solver->solve();
}

Rig build_rig(const Image& mask, const OrbitView& view, const OrbitParams& camera,
              const std::vector<Eigen::Vector2d>& handle_points, const RigOptions& options,
              const RigShapes& shapes) {
  if (mask.width != camera.width || mask.height != camera.height)
    throw InputError("build_rig: mask is " + std::to_string(mask.width) + "x" + std::to_string(mask.height) +
                     " but the camera image is " + std::to_string(camera.width) + "x" +
                     std::to_string(camera.height));
  check_points_in_image(handle_points, mask.width, mask.height, "build_rig");
  Rig rig;
  rig.view = view;
  rig.camera = camera;
  rig.mesh_options = options.mesh;
  rig.silhouette = extract_silhouette(mask, options.silhouette);
  rig.silhouette.region = resolve_region(options.region, mask, options.silhouette);
  check_shapes(rig, shapes, "build_rig");
  for (const Eigen::Vector2d& p : handle_points) {
    RigHandle h;
    h.rest = p;
    rig.handles.push_back(h);
  }
  AddedShapes added;
  append_shapes(rig, shapes, added);
  try {
    remesh(rig);
  } catch (const InputError& e) {
    if (rig.silhouette.region.empty()) throw;
    throw InputError(options.region.source + ": " + e.what());
  }
  std::vector<Eigen::Vector2d> shaped_points;
  for (size_t j = handle_points.size(); j < rig.handles.size(); ++j)
    shaped_points.push_back(rig.handles[j].rest);
  check_points_in_region(handle_points, rig.silhouette.region, "build_rig", options.region.source);
  check_points_in_region(shaped_points, rig.silhouette.region, "build_rig", options.region.source);
  solve_weights(rig, options.bbw);
  return rig;
}

AddedShapes add_shapes(Rig& rig, const std::vector<Eigen::Vector2d>& points, const RigShapes& shapes,
                       const BbwOptions& bbw) {
  check_points_in_image(points, rig.silhouette.width, rig.silhouette.height, "add_handles");
  check_points_in_region(points, rig.silhouette.region, "add_handles",
                         "the rig's " + rig.silhouette.region.kind);
  for (size_t i = 0; i < points.size(); ++i)
    for (size_t j = 0; j < rig.handles.size(); ++j)
      if ((points[i] - rig.handles[j].rest).norm() < 0.5)
        throw InputError("add_handles: point " + fmt(points[i]) + " is within 0.5 px of handle " +
                         std::to_string(j) + " " + fmt(rig.handles[j].rest));
  check_shapes(rig, shapes, "add_shapes");
  AddedShapes added;
  if (points.empty() && shapes.empty()) return added;
  Rig next = rig;
  for (const Eigen::Vector2d& p : points) {
    RigHandle h;
    h.rest = p;
    added.handles.push_back(static_cast<int>(next.handles.size()));
    next.handles.push_back(h);
  }
  append_shapes(next, shapes, added);
  remesh(next);
  std::vector<Eigen::Vector2d> shaped_points;
  for (const int b : added.bones) shaped_points.push_back(next.bones[static_cast<size_t>(b)].from);
  for (const int c : added.cages)
    for (const Eigen::Vector2d& p : next.cages[static_cast<size_t>(c)].corners) shaped_points.push_back(p);
  check_points_in_region(shaped_points, next.silhouette.region, "add_shapes",
                         "the rig's " + next.silhouette.region.kind);
  solve_weights(next, bbw);
  rig = std::move(next);
  return added;
}

std::vector<int> add_handles(Rig& rig, const std::vector<Eigen::Vector2d>& points, const BbwOptions& bbw) {
  return add_shapes(rig, points, {}, bbw).handles;
}

void remove_rig_handle(Rig& rig, size_t j) {
  if (j >= rig.handles.size()) throw InputError("remove handle: no handle " + std::to_string(j));
  std::vector<uint8_t> drop(rig.handles.size(), 0);
  drop[j] = 1;
  std::vector<RigCage> cages;
  for (const RigCage& c : rig.cages) {
    if (std::find(c.handles.begin(), c.handles.end(), static_cast<int>(j)) == c.handles.end()) {
      cages.push_back(c);
      continue;
    }
    for (int h : c.handles) drop[static_cast<size_t>(h)] = 1;
  }
  int gone = -1;
  for (size_t b = 0; b < rig.bones.size(); ++b)
    if (rig.bones[b].handle == static_cast<int>(j)) gone = static_cast<int>(b);
  std::vector<RigBone> bones;
  for (size_t b = 0; b < rig.bones.size(); ++b) {
    if (static_cast<int>(b) == gone) continue;
    RigBone bone = rig.bones[b];
    if (gone >= 0 && bone.parent == gone) bone.parent = rig.bones[static_cast<size_t>(gone)].parent;
    if (gone >= 0 && bone.parent > gone) --bone.parent;
    bones.push_back(bone);
  }
  std::vector<int> new_index(rig.handles.size(), -1);
  std::vector<RigHandle> handles;
  for (size_t k = 0; k < rig.handles.size(); ++k)
    if (!drop[k]) {
      new_index[k] = static_cast<int>(handles.size());
      handles.push_back(rig.handles[k]);
    }
  for (RigBone& b : bones) b.handle = new_index[static_cast<size_t>(b.handle)];
  for (RigCage& c : cages)
    for (int& h : c.handles) h = new_index[static_cast<size_t>(h)];
  rig.handles = std::move(handles);
  rig.bones = std::move(bones);
  rig.cages = std::move(cages);
}

std::vector<HandlePose> handle_poses(const Rig& rig) {
  std::vector<HandlePose> out(rig.handles.size());
  for (size_t j = 0; j < rig.handles.size(); ++j) {
    const RigHandle& h = rig.handles[j];
    const double c = std::cos(h.rotation), s = std::sin(h.rotation);
    out[j].R << c, -s, s, c;
    out[j].offset = h.rest + h.translation - out[j].R * h.rest;  // T_j(x) = R x + (c_j + t_j − R c_j)
  }
  // Bones in order (a parent comes before its children): world = parent's world ∘ own.
  for (const RigBone& b : rig.bones) {
    if (b.parent < 0) continue;
    const HandlePose& p = out[static_cast<size_t>(rig.bones[static_cast<size_t>(b.parent)].handle)];
    HandlePose& own = out[static_cast<size_t>(b.handle)];
    own.offset = p.R * own.offset + p.offset;
    own.R = p.R * own.R;
  }
  return out;
}

double bone_rotation_towards(const Rig& rig, size_t bone, const Eigen::Vector2d& target) {
  if (bone >= rig.bones.size()) throw InputError("no bone " + std::to_string(bone));
  const RigBone& b = rig.bones[bone];
  const std::vector<HandlePose> poses = handle_poses(rig);
  const HandlePose& world = poses[static_cast<size_t>(b.handle)];
  const Eigen::Vector2d d = target - world(b.from);
  if (!(d.norm() > 1e-9))
    throw InputError("bone " + std::to_string(bone) + ": the target is its first point");
  const double parent =
      b.parent < 0
          ? 0.0
          : std::atan2(poses[static_cast<size_t>(rig.bones[static_cast<size_t>(b.parent)].handle)].R(1, 0),
                       poses[static_cast<size_t>(rig.bones[static_cast<size_t>(b.parent)].handle)].R(0, 0));
  const Eigen::Vector2d rest = b.to - b.from;
  return std::remainder(std::atan2(d.y(), d.x()) - std::atan2(rest.y(), rest.x()) - parent,
                        2.0 * std::numbers::pi);
}

Eigen::MatrixX2d deformed_vertices(const Rig& rig) {
  const Eigen::MatrixX2d& V = rig.mesh.vertices;
  if (rig.handles.empty()) return V;
  Eigen::MatrixX2d out = Eigen::MatrixX2d::Zero(V.rows(), 2);
  const std::vector<HandlePose> poses = handle_poses(rig);
  for (size_t j = 0; j < rig.handles.size(); ++j) {
    const Eigen::Matrix2d& R = poses[j].R;
    const Eigen::Vector2d& off = poses[j].offset;
    const auto wj = rig.weights.col(static_cast<Eigen::Index>(j));
    out += (wj.asDiagonal() * ((V * R.transpose()).rowwise() + off.transpose()));
  }
  // A rig cut to a region: the rest of each row is the weight of the identity (1 on the region's
  // border, where every handle's weight is exactly 0, so those vertices stay exactly at rest).
  if (!rig.silhouette.region.empty()) {
    const Eigen::VectorXd rest = Eigen::VectorXd::Ones(V.rows()) - rig.weights.rowwise().sum();
    out += rest.asDiagonal() * V;
  }
  return out;
}

std::vector<int> folded_triangles(const Rig& rig) {
  const Eigen::MatrixX2d X = deformed_vertices(rig);
  const Eigen::MatrixX2d& V = rig.mesh.vertices;
  std::vector<int> out;
  for (Eigen::Index f = 0; f < rig.mesh.triangles.rows(); ++f) {
    const int a = rig.mesh.triangles(f, 0), b = rig.mesh.triangles(f, 1), c = rig.mesh.triangles(f, 2);
    const Eigen::Vector2d r1 = V.row(b) - V.row(a), r2 = V.row(c) - V.row(a);
    const Eigen::Vector2d d1 = X.row(b) - X.row(a), d2 = X.row(c) - X.row(a);
    const double rest = r1.x() * r2.y() - r1.y() * r2.x();
    const double def = d1.x() * d2.y() - d1.y() * d2.x();
    if (!(def / rest > 0)) out.push_back(static_cast<int>(f));  // det A_t = def / rest
  }
  return out;
}

void validate_rig(const Rig& rig, const std::string& what) {
  auto bad = [&](const std::string& m) { throw FormatError(what + ": " + m); };
  const RigMesh& m = rig.mesh;
  const Eigen::Index nv = m.vertices.rows(), ns = m.skirt_points.rows();
  if (rig.camera.width <= 0 || rig.camera.height <= 0) bad("image size must be positive");
  if (rig.silhouette.width != rig.camera.width || rig.silhouette.height != rig.camera.height)
    bad("silhouette size differs from the camera image size");
  if (!std::isfinite(rig.view.azimuth) || !std::isfinite(rig.view.polar) || !rig.camera.target.allFinite() ||
      !std::isfinite(rig.camera.radius) || !std::isfinite(rig.camera.fov_y))
    bad("view or camera parameters are not finite");
  if (nv < 3 || m.triangles.rows() < 1) bad("mesh has fewer than 3 vertices or no triangle");
  if (!m.vertices.allFinite() || !m.skirt_points.allFinite() || !m.skirt_box.allFinite())
    bad("mesh positions are not finite");
  // The skirt fills the box around the rig (the warp's location grid spans the box): every point of
  // the mesh lies in it.
  const Eigen::Vector4d& box = m.skirt_box;
  if (!(box[0] < box[2] && box[1] < box[3]))
    bad("skirt box is empty (expected [x0, y0, x1, y1], x0 < x1, y0 < y1)");
  const auto outside = [&](const Eigen::MatrixX2d& pts, const char* name) {
    const double tol = 1e-6 * std::max(box[2] - box[0], box[3] - box[1]);
    for (Eigen::Index i = 0; i < pts.rows(); ++i)
      if (pts(i, 0) < box[0] - tol || pts(i, 0) > box[2] + tol || pts(i, 1) < box[1] - tol ||
          pts(i, 1) > box[3] + tol)
        bad(std::string(name) + " " + std::to_string(i) + " at (" + std::to_string(pts(i, 0)) + ", " +
            std::to_string(pts(i, 1)) + ") lies outside the skirt box");
  };
  outside(m.vertices, "vertex");
  outside(m.skirt_points, "skirt point");
  for (Eigen::Index i = 0; i < m.triangles.size(); ++i)
    if (m.triangles.data()[i] < 0 || m.triangles.data()[i] >= nv) bad("triangle index out of range");
  for (Eigen::Index i = 0; i < m.skirt_triangles.size(); ++i)
    if (m.skirt_triangles.data()[i] < 0 || m.skirt_triangles.data()[i] >= nv + ns)
      bad("skirt triangle index out of range");
  for (const Outline& o : rig.silhouette.outlines)
    if (o.points.rows() < 3 || !o.points.allFinite())
      bad("outline with fewer than 3 points or non-finite points");
  for (const Eigen::Vector2d& p : rig.silhouette.hole_seeds)
    if (!p.allFinite()) bad("hole seed not finite");
  for (const Outline& o : rig.silhouette.region.outlines)
    if (o.points.rows() < 3 || !o.points.allFinite())
      bad("region outline with fewer than 3 points or non-finite points");
  for (size_t j = 0; j < rig.handles.size(); ++j) {
    const RigHandle& h = rig.handles[j];
    if (h.vertex < 0 || h.vertex >= nv) bad("handle " + std::to_string(j) + " vertex index out of range");
    if (!h.rest.allFinite() || !h.translation.allFinite() || !std::isfinite(h.rotation))
      bad("handle " + std::to_string(j) + " has non-finite values");
  }
  const int nh = static_cast<int>(rig.handles.size());
  for (size_t b = 0; b < rig.bones.size(); ++b) {
    const RigBone& bone = rig.bones[b];
    const std::string name = "bone " + std::to_string(b);
    if (!bone.from.allFinite() || !bone.to.allFinite()) bad(name + " has non-finite points");
    if (bone.handle < 0 || bone.handle >= nh) bad(name + " handle index out of range");
    if (bone.parent < -1 || bone.parent >= static_cast<int>(b)) bad(name + " parent is not an earlier bone");
  }
  for (size_t c = 0; c < rig.cages.size(); ++c) {
    const RigCage& cage = rig.cages[c];
    const std::string name = "cage " + std::to_string(c);
    if (cage.corners.size() < 3 || cage.handles.size() != cage.corners.size())
      bad(name + " needs 3 or more corners, one handle each");
    for (const Eigen::Vector2d& p : cage.corners)
      if (!p.allFinite()) bad(name + " has non-finite corners");
    for (int h : cage.handles)
      if (h < 0 || h >= nh) bad(name + " handle index out of range");
  }
  for (size_t c = 0; c < rig.cuts.size(); ++c) {
    if (rig.cuts[c].points.size() < 2) bad("cut " + std::to_string(c) + " has fewer than 2 points");
    for (const Eigen::Vector2d& p : rig.cuts[c].points)
      if (!p.allFinite()) bad("cut " + std::to_string(c) + " has non-finite points");
  }
  if (rig.weights.rows() != nv || rig.weights.cols() != static_cast<Eigen::Index>(rig.handles.size()))
    bad("weights are " + std::to_string(rig.weights.rows()) + "x" + std::to_string(rig.weights.cols()) +
        ", expected " + std::to_string(nv) + "x" + std::to_string(rig.handles.size()));
  if (!rig.weights.allFinite()) bad("weights are not finite");
}

}  // namespace anamorph
