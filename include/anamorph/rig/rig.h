// A 2D rig: the quality mesh of a model's silhouette seen from one view, its handles with their
// transforms, and the bounded biharmonic weights that blend them (linear blend skinning).
//
// Units: positions and translations in px (image coordinates of the rig's view, x right, y down,
// pixel centres at +0.5), rotations in radians (positive turns +x towards +y, i.e. clockwise on screen),
// the view (azimuth, polar) in radians as in anamorph/core/camera.h.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/rig/bbw.h"
#include "anamorph/rig/region.h"
#include "anamorph/rig/silhouette.h"
#include "anamorph/rig/triangulate.h"

namespace anamorph {

// Handle j: T_j(x) = R(θ_j)(x − c_j) + c_j + t_j.
struct RigHandle {
  Eigen::Vector2d rest = Eigen::Vector2d::Zero();         // c_j, px (= the position of its vertex)
  int vertex = -1;                                        // index into Rig::mesh.vertices
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();  // t_j, px
  double rotation = 0.0;                                  // θ_j, radians
};

// A bone (Jacobson et al. 2011's skeleton handles): the segment from → to is a constrained edge of the
// mesh and every rig vertex on it is a vertex of one handle (weight exactly 1 on all of them). Its
// handle's rest is `from`, so the bone rotates about its first point; with a parent, the bone's world
// transform is the parent's world transform ∘ its own (2D forward kinematics: the child turns about
// its own first point, carried by the parent).
struct RigBone {
  Eigen::Vector2d from = Eigen::Vector2d::Zero();  // px
  Eigen::Vector2d to = Eigen::Vector2d::Zero();    // px
  int handle = -1;                                 // index into Rig::handles
  int parent = -1;                                 // index into Rig::bones (< this bone's), −1: none
};

// A cage: a closed polygon whose corners are point handles and whose edges are constrained edges of
// the mesh; a rig vertex on edge (k, k+1) at parameter t has the fixed weights (1 − t) e_k + t e_k+1
// (BBW's cage boundary conditions: the edge interpolates its corners' transforms linearly).
struct RigCage {
  std::vector<Eigen::Vector2d> corners;  // px, ≥ 3, distinct
  std::vector<int> handles;              // per corner: index into Rig::handles
};

// A cut: a polyline along which the mesh is split (triangulate_silhouette's MeshConstraints::cuts), so
// the weights see it as a boundary and its two sides move independently.
struct RigCut {
  std::vector<Eigen::Vector2d> points;  // px, ≥ 2
};

// What build_rig / add_shapes add beyond point handles (RigBone::handle and RigCage::handles are
// assigned by them; RigBone::parent indexes the rig's bones after the addition).
struct RigShapes {
  std::vector<RigBone> bones;
  std::vector<RigCage> cages;
  std::vector<RigCut> cuts;
  bool empty() const { return bones.empty() && cages.empty() && cuts.empty(); }
};

struct RigOptions {
  SilhouetteOptions silhouette;
  MeshOptions mesh;
  BbwOptions bbw;
  RegionRequest region;  // restrict the rig to a region of the view (empty: the whole silhouette)
};

struct Rig {
  OrbitView view;            // the view the rig was built for (radians)
  OrbitParams camera;        // orbit camera parameters; camera.width × camera.height is the mask size, px
  Silhouette silhouette;     // simplified outlines (kept so handles can be added later)
  MeshOptions mesh_options;  // options the mesh was built with (reused when handles are added)
  RigMesh mesh;
  std::vector<RigHandle> handles;  // point handles, bones' handles and cage corners
  std::vector<RigBone> bones;
  std::vector<RigCage> cages;
  std::vector<RigCut> cuts;
  // #V × #H, rows sum to 1 (0 columns when there are no handles). A rig cut to a region
  // (silhouette.region) has one more, implicit handle, the identity, fixed on the region's border:
  // its weight 1 − Σ_j w_vj is left out, so rows sum to ≤ 1 and are 0 on the border.
  Eigen::MatrixXd weights;
};

// Builds a rig from a coverage mask (1 channel, 0..255, camera.width × camera.height) and the handle
// points (px; inserted as vertices, see triangulate_silhouette; the handles start with identity
// transforms). With options.region, the region is resolved on this mask (resolve_region) and the rig
// is cut to it (triangulate_silhouette); handle points must then lie inside it, off its border.
// Throws InputError (see extract_silhouette, resolve_region, triangulate_silhouette, BbwSolver) and
// when the mask size differs from the camera's image size.
// shapes: bones, cages and cuts; the rig's handles are the points' (in order), then one per bone, then
// one per cage corner (cage by cage). A bone's first point and a cage's corners must lie inside the
// silhouette (more than 0.5 px from its outline); InputError otherwise, or for a bone shorter than
// 0.5 px, a parent that is not an earlier bone, a cage with fewer than 3 corners, a cut with fewer than
// 2 points, or a rig vertex on two handles (a bone crossing a cage edge, a point on a bone).
Rig build_rig(const Image& mask, const OrbitView& view, const OrbitParams& camera,
              const std::vector<Eigen::Vector2d>& handle_points, const RigOptions& options = {},
              const RigShapes& shapes = {});

// Indices of what add_shapes added: handles (of the points), bones and cages.
struct AddedShapes {
  std::vector<int> handles;  // into Rig::handles, one per point
  std::vector<int> bones;    // into Rig::bones
  std::vector<int> cages;    // into Rig::cages
};

// Adds point handles, bones, cages and cuts (the mesh is rebuilt with all of them, the weights
// re-solved, old transforms kept, as add_handles). Throws InputError as add_handles and build_rig.
AddedShapes add_shapes(Rig& rig, const std::vector<Eigen::Vector2d>& points, const RigShapes& shapes,
                       const BbwOptions& bbw = {});

// Adds handles at the given points: re-triangulates with every handle (old and new) inserted, re-solves
// the weights (seeded coarse-to-fine, see solve_weights), keeps the old handles' transforms (a handle
// that was snapped to a vertex is snapped again to the new mesh's nearest vertex, so its rest position
// may shift by a fraction of a triangle). Returns the indices of the new handles in rig.handles.
// Throws InputError for a point within 0.5 px of an existing handle or outside the image.
std::vector<int> add_handles(Rig& rig, const std::vector<Eigen::Vector2d>& points,
                             const BbwOptions& bbw = {});

// Removes handle j (weights not re-solved: call solve_weights): a bone's handle takes its bone along
// (its children then hang from the removed bone's parent), a cage corner takes the whole cage. The
// mesh is kept. Throws InputError for j out of range.
void remove_rig_handle(Rig& rig, size_t j);

// Recomputes the weights for the current mesh and handles (#H ≥ 1; with no handles: #V × 0). Meshes
// above 800 vertices seed the active sets from the weights of 4× coarser meshes of the same silhouette
// (recursively), so far fewer active-set iterations are needed (docs/performance.md); the optimum is
// the same.
void solve_weights(Rig& rig, const BbwOptions& bbw = {});

// T_j(x) for handle h (its own transform; a bone's world transform also has its parents': handle_poses).
Eigen::Vector2d handle_transform(const RigHandle& h, const Eigen::Vector2d& x);

// x ↦ R x + offset.
struct HandlePose {
  Eigen::Matrix2d R = Eigen::Matrix2d::Identity();
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
  Eigen::Vector2d operator()(const Eigen::Vector2d& x) const { return R * x + offset; }
};

// Per handle, its world transform: T_j, composed with its parents' for a bone's handle
// (T_world(child) = T_world(parent) ∘ T_child). What deformed_vertices skins with.
std::vector<HandlePose> handle_poses(const Rig& rig);

// The own rotation (radians) that turns bone `bone` so that, posed, it points from its (posed) first
// point towards `target` (px): what dragging a bone's tip sets. Throws InputError for a bad index or
// a target at the posed first point.
double bone_rotation_towards(const Rig& rig, size_t bone, const Eigen::Vector2d& target);

// The mesh constraints of the rig's bones, cage edges and cuts (for triangulate_silhouette).
MeshConstraints rig_mesh_constraints(const Rig& rig);

// The weights' boundary conditions (BbwSolver): e_j at point handle j's vertex, e_j at every rig vertex
// on bone j's segment (within 1e-6 px), the linear interpolation of the corners' e at every rig
// vertex on a cage edge. Throws InputError for a vertex with two different rows.
BbwConstraints rig_bbw_constraints(const Rig& rig);

// Deformed vertex positions x'_v = Σ_j w_vj T_j(x_v) (T_j the world transform, handle_poses) (+ (1 − Σ_j
// w_vj) x_v for a rig cut to a region), #V × 2 px (the rest positions when there are no handles).
Eigen::MatrixX2d deformed_vertices(const Rig& rig);

// Rig triangles whose deformed Jacobian has det ≤ 0 (folded over or collapsed), indices into
// rig.mesh.triangles.
std::vector<int> folded_triangles(const Rig& rig);

// Checks the rig's internal consistency (sizes, indices, finiteness); throws FormatError naming `what`.
void validate_rig(const Rig& rig, const std::string& what);

}  // namespace anamorph
