// Quality triangulation of a silhouette (CGAL's constrained Delaunay mesher), with handle points
// inserted as vertices, plus a coarse "skirt" triangulation of everything else inside a box around
// the image (outside the silhouette and inside its holes) so that the rig's map can be continued
// continuously outside the mesh (see anamorph/rig/rig_warp.h).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "anamorph/rig/silhouette.h"

namespace anamorph {

struct MeshOptions {
  double min_angle_deg = 32.5;    // smallest angle of the rig triangles, degrees, in (0, 34]
  double max_area_px2 = 20.0;     // largest rig triangle area, px² (> 0)
  double skirt_margin_px = -1.0;  // width of the skirt box beyond the image, px; < 0: max(W, H) / 4
  int max_vertices = 500000;      // refinement stops with an InputError beyond this many vertices
};

// Triangles are index triples with positive signed area in (x, y) pixel coordinates
// ((x1−x0)(y2−y0) − (x2−x0)(y1−y0) > 0; on screen, with y down, they appear clockwise).
struct RigMesh {
  Eigen::MatrixX2d vertices;         // #V × 2 rest positions of the rig mesh, px
  Eigen::MatrixX3i triangles;        // #F × 3 rig triangles (indices into vertices)
  Eigen::MatrixX2d skirt_points;     // #S × 2 skirt-only vertices (box corners and sides), px
  Eigen::MatrixX3i skirt_triangles;  // #T × 3; index i < #V is vertices(i), i ≥ #V is skirt_points(i − #V)
  Eigen::Vector4d skirt_box = Eigen::Vector4d::Zero();  // x0, y0, x1, y1 of the box the skirt fills, px
};

struct Triangulation {
  RigMesh mesh;
  // Per requested handle point: its vertex index in mesh.vertices. A point strictly inside the
  // silhouette (farther than 0.5 px from every outline edge) is inserted as a vertex before refinement,
  // so the vertex lies exactly at it; any other point snaps to the nearest mesh vertex (after refinement).
  std::vector<int> handle_vertices;
  // Mesh vertices on the border of the silhouette's region (region_border_vertices): the map's fixed
  // boundary. Empty without a region.
  std::vector<int> pinned_vertices;
};

// Builds the rig mesh: outlines as constraints, hole_seeds mark holes as unmeshed, the rest is refined
// by refine_Delaunay_mesh_2 with shape bound B = sin²(min_angle) (CGAL's Delaunay_mesh_criteria_2 bounds
// the squared sine of a triangle's smallest angle) and edge bound S = sqrt(4·max_area/√3) (the largest
// triangle with all edges ≤ S is equilateral with area max_area). Throws InputError for options out of
// range, NaN handle points, two handle points closer than 0.5 px, or a refinement exceeding max_vertices.
// With a region (silhouette.region), its border is a constraint too and only the silhouette inside the
// region is meshed; everything else (outside the region, and between it and the silhouette) is skirt.
// Throws InputError when the region contains no part of the silhouette.
//
// With constraints: each polyline's segments (bones, cage edges) become constrained edges (the mesher
// puts vertices along them; where they leave the silhouette they are skirt), and each cut's segments
// too, after which the mesh is split along them: a rig vertex on a cut gets one copy per side (the
// triangles around it grouped across non-cut edges, the skirt's triangles included), so the two sides
// share no vertex and move independently. A cut that crosses the outline at both ends separates the
// part; one that ends inside the silhouette is a slit. The domain is then marked by the faces'
// centroids (inside the silhouette and its region), as for a region.
struct MeshConstraints {
  std::vector<std::vector<Eigen::Vector2d>>
      polylines;  // open polylines, px (a closed one repeats its first point)
  std::vector<std::vector<Eigen::Vector2d>> cuts;  // open polylines, px
  bool empty() const { return polylines.empty() && cuts.empty(); }
};

Triangulation triangulate_silhouette(const Silhouette& silhouette,
                                     const std::vector<Eigen::Vector2d>& handle_points,
                                     const MeshOptions& options = {},
                                     const MeshConstraints& constraints = {});

}  // namespace anamorph
