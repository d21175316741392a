// Constrained quality triangulation of a silhouette with CGAL's 2D mesher. This is the only
// translation unit of the project that includes CGAL (compile time).
#include "anamorph/rig/triangulate.h"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Delaunay_mesh_face_base_2.h>
#include <CGAL/Delaunay_mesh_size_criteria_2.h>
#include <CGAL/Delaunay_mesh_vertex_base_2.h>
#include <CGAL/Delaunay_mesher_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <numeric>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/rig/region.h"

namespace anamorph {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<int, K, CGAL::Delaunay_mesh_vertex_base_2<K>>;
using Fb = CGAL::Delaunay_mesh_face_base_2<K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
// Exact_predicates_tag: crossing constraints (a simplified outline may touch itself) get an
// intersection vertex instead of an exception.
using CDT = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::Exact_predicates_tag>;
using Criteria = CGAL::Delaunay_mesh_size_criteria_2<CDT>;
using Mesher = CGAL::Delaunay_mesher_2<CDT, Criteria>;
using Point = CDT::Point;

double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

double outline_distance(const Silhouette& s, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Outline& o : s.outlines) {
    const Eigen::Index m = o.points.rows();
    for (Eigen::Index i = 0; i < m; ++i)
      best = std::min(
          best, segment_distance(p, o.points.row(i).transpose(), o.points.row((i + 1) % m).transpose()));
  }
  return best;
}

std::string fmt(const Eigen::Vector2d& p) {
  return "(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ")";
}

// Domain of a rig cut to a region: faces whose centroid is inside the silhouette and the region.
// Mesh vertices closer than this are one point: constraint crossings are constructed in floating point
// (the kernel's predicates are exact, its constructions are not), so a constraint split at one crossing
// can pass a hair off a vertex it runs through, and the crossings there come out a few 1e-6 px apart
// (e.g. a selected part's band border running along the silhouette's outline). Input and Steiner
// points of a mesh this coarse are at least ~0.1 px apart.
constexpr double kCoincidentPx = 1e-4;

// Merges every cluster of mesh vertices closer than kCoincidentPx into its first vertex and drops the
// triangles (rig and skirt) that collapse, so that no zero-area triangle reaches the weight solver.
// Returns the old → new index map of every vertex (mesh vertices first, then skirt points).
std::vector<int> merge_coincident_vertices(RigMesh& mesh) {
  const auto nv = static_cast<int>(mesh.vertices.rows()), ns = static_cast<int>(mesh.skirt_points.rows());
  std::vector<int> order(static_cast<size_t>(nv));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return mesh.vertices(a, 0) < mesh.vertices(b, 0); });
  std::vector<int> rep(static_cast<size_t>(nv));
  std::iota(rep.begin(), rep.end(), 0);
  bool any = false;
  for (size_t i = 0; i < order.size(); ++i)
    for (size_t j = i + 1; j < order.size(); ++j) {
      const int a = order[i], b = order[j];
      if (mesh.vertices(b, 0) - mesh.vertices(a, 0) > kCoincidentPx) break;
      if ((mesh.vertices.row(a) - mesh.vertices.row(b)).norm() > kCoincidentPx) continue;
      const int ra = rep[static_cast<size_t>(a)], rb = rep[static_cast<size_t>(b)];
      const int r = std::min(ra, rb);
      for (int& x : rep)
        if (x == ra || x == rb) x = r;
      any = true;
    }
  std::vector<int> map(static_cast<size_t>(nv + ns));
  std::iota(map.begin(), map.end(), 0);
  if (!any) return map;
  // The triangles on the representatives (old indices), less those that collapse.
  auto collapse = [&](Eigen::MatrixX3i& tris) {
    Eigen::MatrixX3i out(tris.rows(), 3);
    Eigen::Index n = 0;
    for (Eigen::Index f = 0; f < tris.rows(); ++f) {
      int t[3];
      for (int k = 0; k < 3; ++k) t[k] = tris(f, k) < nv ? rep[static_cast<size_t>(tris(f, k))] : tris(f, k);
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
      out.row(n++) << t[0], t[1], t[2];
    }
    tris = out.topRows(n);
  };
  collapse(mesh.triangles);
  collapse(mesh.skirt_triangles);
  // Mesh vertices are those of a rig triangle; a representative left with none becomes a skirt point.
  std::vector<bool> used(static_cast<size_t>(nv), false);
  for (Eigen::Index f = 0; f < mesh.triangles.rows(); ++f)
    for (int k = 0; k < 3; ++k) used[static_cast<size_t>(mesh.triangles(f, k))] = true;
  std::vector<int> fresh(static_cast<size_t>(nv + ns), -1);
  std::vector<Eigen::Vector2d> verts, skirt;
  for (int v = 0; v < nv; ++v)
    if (rep[static_cast<size_t>(v)] == v && used[static_cast<size_t>(v)])
      fresh[static_cast<size_t>(v)] = static_cast<int>(verts.size()),
      verts.emplace_back(mesh.vertices.row(v));
  const auto nv_new = static_cast<int>(verts.size());
  for (int v = 0; v < nv; ++v)
    if (rep[static_cast<size_t>(v)] == v && !used[static_cast<size_t>(v)])
      fresh[static_cast<size_t>(v)] = nv_new + static_cast<int>(skirt.size()),
      skirt.emplace_back(mesh.vertices.row(v));
  for (int k = 0; k < ns; ++k)
    fresh[static_cast<size_t>(nv) + static_cast<size_t>(k)] = nv_new + static_cast<int>(skirt.size()),
                                    skirt.emplace_back(mesh.skirt_points.row(k));
  for (int v = 0; v < nv + ns; ++v)
    map[static_cast<size_t>(v)] = fresh[static_cast<size_t>(v < nv ? rep[static_cast<size_t>(v)] : v)];
  mesh.vertices.resize(nv_new, 2);
  for (int k = 0; k < nv_new; ++k) mesh.vertices.row(k) = verts[static_cast<size_t>(k)].transpose();
  mesh.skirt_points.resize(static_cast<Eigen::Index>(skirt.size()), 2);
  for (size_t k = 0; k < skirt.size(); ++k)
    mesh.skirt_points.row(static_cast<Eigen::Index>(k)) = skirt[k].transpose();
  for (Eigen::MatrixX3i* tris : {&mesh.triangles, &mesh.skirt_triangles})
    for (Eigen::Index f = 0; f < tris->rows(); ++f)
      for (int k = 0; k < 3; ++k) (*tris)(f, k) = fresh[static_cast<size_t>((*tris)(f, k))];
  return map;
}

void mark_region_domain(CDT& cdt, const Silhouette& s) {
  for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) {
    if (cdt.is_infinite(f)) {
      f->set_in_domain(false);
      continue;
    }
    const Point a = f->vertex(0)->point(), b = f->vertex(1)->point(), c = f->vertex(2)->point();
    const Eigen::Vector2d m((a.x() + b.x() + c.x()) / 3.0, (a.y() + b.y() + c.y()) / 3.0);
    f->set_in_domain(silhouette_contains(s, m) && region_contains(s.region, m));
  }
}

// Splits the mesh along the cuts: every rig vertex on a cut edge (an edge whose ends and midpoint lie
// on one cut segment) gets one copy per group of its incident triangles (rig and skirt) connected
// across non-cut edges; groups without a rig triangle stay with the first copy. Copies are appended
// to the rig vertices (the skirt indices shift); a handle vertex keeps the original.
void split_along_cuts(RigMesh& mesh, const std::vector<std::vector<Eigen::Vector2d>>& cuts) {
  const int nv = static_cast<int>(mesh.vertices.rows());
  const int nf = static_cast<int>(mesh.triangles.rows()), nt = static_cast<int>(mesh.skirt_triangles.rows());
  auto pos = [&](int i) -> Eigen::Vector2d {
    return i < nv ? Eigen::Vector2d(mesh.vertices.row(i)) : Eigen::Vector2d(mesh.skirt_points.row(i - nv));
  };
  auto tri = [&](int t, int k) { return t < nf ? mesh.triangles(t, k) : mesh.skirt_triangles(t - nf, k); };
  constexpr double kOnCut = 1e-6;  // px
  auto on_cut = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const Eigen::Vector2d mid = 0.5 * (a + b);
    for (const auto& line : cuts)
      for (size_t i = 0; i + 1 < line.size(); ++i)
        if (segment_distance(a, line[i], line[i + 1]) < kOnCut &&
            segment_distance(b, line[i], line[i + 1]) < kOnCut &&
            segment_distance(mid, line[i], line[i + 1]) < kOnCut)
          return true;
    return false;
  };
  // Vertices near a cut, their incident triangles, and the cut edges among their edges.
  std::vector<uint8_t> near(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v)
    for (const auto& line : cuts)
      for (size_t i = 0; i + 1 < line.size() && !near[v]; ++i)
        near[v] = segment_distance(pos(v), line[i], line[i + 1]) < kOnCut;
  std::vector<std::vector<int>> incident(static_cast<size_t>(nv));
  for (int t = 0; t < nf + nt; ++t)
    for (int k = 0; k < 3; ++k) {
      const int v = tri(t, k);
      if (v < nv && near[v]) incident[v].push_back(t);
    }
  std::vector<int> new_of;                    // per copy: the original vertex
  std::vector<std::pair<int, int>> reassign;  // (triangle, original vertex) -> the copy nv + new_of index
  std::vector<int> copy_of_reassign;
  for (int v = 0; v < nv; ++v) {
    const std::vector<int>& inc = incident[v];
    if (inc.size() < 2) continue;
    std::vector<int> parent(inc.size());
    std::iota(parent.begin(), parent.end(), 0);
    std::function<int(int)> root = [&](int i) { return parent[i] == i ? i : parent[i] = root(parent[i]); };
    bool any_cut = false;
    for (size_t a = 0; a < inc.size(); ++a)
      for (size_t b = a + 1; b < inc.size(); ++b)
        for (int ka = 0; ka < 3; ++ka) {
          const int w = tri(inc[a], ka);
          if (w == v) continue;
          bool shared = false;
          for (int kb = 0; kb < 3; ++kb) shared |= tri(inc[b], kb) == w;
          if (!shared) continue;
          if (on_cut(pos(v), pos(w))) {
            any_cut = true;
            continue;
          }
          parent[root(static_cast<int>(a))] = root(static_cast<int>(b));
        }
    if (!any_cut) continue;
    // Groups holding rig triangles, in order; the first keeps v.
    std::vector<int> group_copy(inc.size(), -2);  // per root: -2 unseen, -1 keeps v, else copy index
    int first_rig_root = -1;
    for (size_t a = 0; a < inc.size(); ++a)
      if (inc[a] < nf) {
        const int r = root(static_cast<int>(a));
        if (first_rig_root < 0) first_rig_root = r;
        if (group_copy[r] != -2) continue;
        if (r == first_rig_root) {
          group_copy[r] = -1;
        } else {
          group_copy[r] = static_cast<int>(new_of.size());
          new_of.push_back(v);
        }
      }
    for (size_t a = 0; a < inc.size(); ++a) {
      const int c = group_copy[root(static_cast<int>(a))];
      if (c >= 0) {
        reassign.emplace_back(inc[a], v);
        copy_of_reassign.push_back(nv + c);
      }
    }
  }
  if (new_of.empty()) return;
  const int added = static_cast<int>(new_of.size());
  Eigen::MatrixX2d verts(nv + added, 2);
  verts.topRows(nv) = mesh.vertices;
  for (int c = 0; c < added; ++c) verts.row(nv + c) = mesh.vertices.row(new_of[c]);
  for (Eigen::Index i = 0; i < mesh.skirt_triangles.size(); ++i)
    if (mesh.skirt_triangles.data()[i] >= nv) mesh.skirt_triangles.data()[i] += added;
  for (size_t r = 0; r < reassign.size(); ++r) {
    const auto [t, v] = reassign[r];
    for (int k = 0; k < 3; ++k) {
      int& idx = t < nf ? mesh.triangles(t, k) : mesh.skirt_triangles(t - nf, k);
      if (idx == v) idx = copy_of_reassign[r];
    }
  }
  mesh.vertices = std::move(verts);
}

}  // namespace

Triangulation triangulate_silhouette(const Silhouette& s, const std::vector<Eigen::Vector2d>& handle_points,
                                     const MeshOptions& o, const MeshConstraints& constraints) {
  if (!(o.min_angle_deg > 0.0 && o.min_angle_deg <= 34.0))
    throw InputError("triangulate_silhouette: min_angle_deg " + std::to_string(o.min_angle_deg) +
                     " outside (0, 34] (larger bounds may not terminate)");
  if (!(o.max_area_px2 > 0.0) || !std::isfinite(o.max_area_px2))
    throw InputError("triangulate_silhouette: max_area_px2 must be > 0, got " +
                     std::to_string(o.max_area_px2));
  if (s.width <= 0 || s.height <= 0 || s.outlines.empty())
    throw InputError("triangulate_silhouette: empty silhouette");
  if (!std::isfinite(o.skirt_margin_px))
    throw InputError("triangulate_silhouette: skirt_margin_px is not finite");
  for (const Outline& ol : s.outlines)
    if (ol.points.rows() < 3 || !ol.points.allFinite())
      throw InputError("triangulate_silhouette: an outline has fewer than 3 points or non-finite points");
  for (size_t i = 0; i < handle_points.size(); ++i) {
    if (!handle_points[i].allFinite())
      throw InputError("triangulate_silhouette: handle point " + std::to_string(i) + " is not finite");
    for (size_t j = 0; j < i; ++j)
      if ((handle_points[i] - handle_points[j]).norm() < 0.5)
        throw InputError("triangulate_silhouette: handle points " + std::to_string(j) + " " +
                         fmt(handle_points[j]) + " and " + std::to_string(i) + " " + fmt(handle_points[i]) +
                         " are closer than 0.5 px");
  }

  for (const auto* lines : {&constraints.polylines, &constraints.cuts})
    for (const auto& line : *lines) {
      if (line.size() < 2)
        throw InputError("triangulate_silhouette: a " +
                         std::string(lines == &constraints.cuts ? "cut" : "constraint") +
                         " polyline has fewer than 2 points");
      for (const Eigen::Vector2d& p : line)
        if (!p.allFinite()) throw InputError("triangulate_silhouette: a constraint point is not finite");
    }

  const double margin = o.skirt_margin_px >= 0 ? o.skirt_margin_px : 0.25 * std::max(s.width, s.height);
  const double x0 = -margin, y0 = -margin, x1 = s.width + margin, y1 = s.height + margin;

  CDT cdt;
  // Skirt box: plain points (not constraints); the faces between the box and the silhouette stay
  // outside the domain because they connect to the infinite face.
  constexpr int kSide = 8;
  for (int k = 0; k < kSide; ++k) {
    const double t = static_cast<double>(k) / kSide;
    cdt.insert(Point(x0 + t * (x1 - x0), y0));
    cdt.insert(Point(x1, y0 + t * (y1 - y0)));
    cdt.insert(Point(x1 - t * (x1 - x0), y1));
    cdt.insert(Point(x0, y1 - t * (y1 - y0)));
  }
  for (const Outline& ol : s.outlines) {
    const Eigen::Index m = ol.points.rows();
    std::vector<CDT::Vertex_handle> vh(static_cast<size_t>(m));
    for (Eigen::Index i = 0; i < m; ++i)
      vh[static_cast<size_t>(i)] = cdt.insert(Point(ol.points(i, 0), ol.points(i, 1)));
    for (Eigen::Index i = 0; i < m; ++i) {
      CDT::Vertex_handle a = vh[static_cast<size_t>(i)], b = vh[static_cast<size_t>((i + 1) % m)];
      if (a != b) cdt.insert_constraint(a, b);
    }
  }
  std::vector<Point> seeds;
  for (const Eigen::Vector2d& p : s.hole_seeds) seeds.emplace_back(p.x(), p.y());
  // Bones, cage edges and cuts: constrained edges (crossings get intersection vertices).
  for (const auto* lines : {&constraints.polylines, &constraints.cuts})
    for (const auto& line : *lines)
      for (size_t i = 0; i + 1 < line.size(); ++i) {
        const Point a(line[i].x(), line[i].y()), b(line[i + 1].x(), line[i + 1].y());
        if (a != b) cdt.insert_constraint(a, b);
      }
  // With a region or extra constraints, the domain is marked face by face (constraints through the
  // background would otherwise enclose background faces).
  const bool cut = !s.region.empty() || !constraints.empty();
  if (cut) {
    // The region's border as constraints too (crossings with the outlines get intersection vertices),
    // so every face lies on one side of it: the domain is the faces inside the silhouette and inside
    // the region (each face tested at its centroid), the rest is skirt.
    for (const Outline& ol : s.region.outlines) {
      const Eigen::Index m = ol.points.rows();
      std::vector<CDT::Vertex_handle> vh(static_cast<size_t>(m));
      for (Eigen::Index i = 0; i < m; ++i)
        vh[static_cast<size_t>(i)] = cdt.insert(Point(ol.points(i, 0), ol.points(i, 1)));
      for (Eigen::Index i = 0; i < m; ++i) {
        CDT::Vertex_handle a = vh[static_cast<size_t>(i)], b = vh[static_cast<size_t>((i + 1) % m)];
        if (a != b) cdt.insert_constraint(a, b);
      }
    }
    mark_region_domain(cdt, s);
  } else {
    Mesher::mark_facets(cdt, seeds.begin(), seeds.end(), false);
  }
  // Handles strictly inside the domain become vertices before refinement.
  std::vector<CDT::Vertex_handle> inserted(handle_points.size());
  std::vector<bool> is_inserted(handle_points.size(), false);
  for (size_t i = 0; i < handle_points.size(); ++i) {
    const Eigen::Vector2d& p = handle_points[i];
    const CDT::Face_handle f = cdt.locate(Point(p.x(), p.y()));
    if (f == nullptr || cdt.is_infinite(f) || !f->is_in_domain()) continue;
    if (outline_distance(s, p) <= 0.5) continue;
    if (cut && region_border_distance(s.region, p) <= 0.5) continue;
    is_inserted[i] = true;
  }
  for (size_t i = 0; i < handle_points.size(); ++i)
    if (is_inserted[i]) inserted[i] = cdt.insert(Point(handle_points[i].x(), handle_points[i].y()));

  const double angle = o.min_angle_deg * std::numbers::pi / 180.0;
  const double shape_bound = std::sin(angle) * std::sin(angle);
  const double size_bound = std::sqrt(4.0 * o.max_area_px2 / std::sqrt(3.0));
  Mesher mesher(cdt, Criteria(shape_bound, size_bound));
  if (cut) {
    mark_region_domain(cdt, s);  // the handles' insertion split faces: mark again
    mesher.init(true);
  } else {
    mesher.set_seeds(seeds.begin(), seeds.end(), false);
    mesher.init();
  }
  size_t steps = 0;
  while (!mesher.is_refinement_done()) {
    mesher.try_one_step_refine_mesh();
    if ((++steps & 1023) == 0 && cdt.number_of_vertices() > static_cast<size_t>(o.max_vertices))
      throw InputError(
          "triangulate_silhouette: refinement exceeded max_vertices = " + std::to_string(o.max_vertices) +
          " (max_area_px2 " + std::to_string(o.max_area_px2) + " too small for the silhouette?)");
  }

  // Number the vertices: mesh vertices (incident to a domain face) first, then skirt-only ones.
  for (auto v = cdt.finite_vertices_begin(); v != cdt.finite_vertices_end(); ++v) v->info() = -1;
  int nv = 0, nf = 0, nt = 0;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (!f->is_in_domain()) {
      ++nt;
      continue;
    }
    ++nf;
    for (int k = 0; k < 3; ++k)
      if (f->vertex(k)->info() < 0) f->vertex(k)->info() = nv++;
  }
  if (nf == 0 && cut)
    throw InputError("triangulate_silhouette: empty region: the region contains no part of the silhouette");
  if (nf == 0) throw InputError("triangulate_silhouette: the silhouette has no area to mesh");
  const int total = static_cast<int>(cdt.number_of_vertices());
  Triangulation out;
  RigMesh& mesh = out.mesh;
  mesh.vertices.resize(nv, 2);
  mesh.skirt_points.resize(total - nv, 2);
  int ns = 0;
  for (auto v = cdt.finite_vertices_begin(); v != cdt.finite_vertices_end(); ++v) {
    if (v->info() < 0) {
      v->info() = nv + ns;
      mesh.skirt_points.row(ns++) << v->point().x(), v->point().y();
    } else {
      mesh.vertices.row(v->info()) << v->point().x(), v->point().y();
    }
  }
  mesh.triangles.resize(nf, 3);
  mesh.skirt_triangles.resize(nt, 3);
  int fi = 0, ti = 0;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    auto row = f->is_in_domain() ? mesh.triangles.row(fi++) : mesh.skirt_triangles.row(ti++);
    row << f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info();
  }
  mesh.skirt_box << x0, y0, x1, y1;
  const std::vector<int> merged = merge_coincident_vertices(mesh);

  out.handle_vertices.resize(handle_points.size());
  for (size_t i = 0; i < handle_points.size(); ++i) {
    if (is_inserted[i]) {
      out.handle_vertices[i] = merged[static_cast<size_t>(inserted[i]->info())];
      continue;
    }
    Eigen::Index best = 0;
    (mesh.vertices.rowwise() - handle_points[i].transpose()).rowwise().squaredNorm().minCoeff(&best);
    out.handle_vertices[i] = static_cast<int>(best);
  }
  for (size_t i = 0; i < handle_points.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (out.handle_vertices[i] == out.handle_vertices[j])
        throw InputError("triangulate_silhouette: handle points " + std::to_string(j) + " " +
                         fmt(handle_points[j]) + " and " + std::to_string(i) + " " + fmt(handle_points[i]) +
                         " fall on the same mesh vertex");
  if (!constraints.cuts.empty()) split_along_cuts(mesh, constraints.cuts);
  out.pinned_vertices = region_border_vertices(mesh, s.region);
  return out;
}

}  // namespace anamorph
