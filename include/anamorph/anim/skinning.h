// Linear blend skinning of a Character (model/skeleton.h): joints posed by a clip at time t, their
// skinning matrices, each vertex's blended affine transform, and a bind-space mesh posed with them.
// Samplers follow glTF 2.0: LINEAR (quaternion slerp, shortest arc, for rotations), STEP, and
// CUBICSPLINE (Hermite with tangents scaled by the key interval; rotations normalised). Before the first
// key a channel holds its first value, after the last its last.
//
// Conventions: model space is the space the bind-pose mesh vertices are in; matrices are 4×4
// column-vector transforms (p' = M·p); times in seconds.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "anamorph/model/mesh.h"
#include "anamorph/model/skeleton.h"

namespace anamorph {

// One channel's value at time t: 3 numbers (translation, scale) or 4 (rotation x y z w, unit).
Eigen::Vector4d sample_channel(const ClipChannel& channel, double t);

// Every joint's local → model-space transform at time t of `clip` (#joints, parents first).
// A null clip gives the rest pose; t is clamped to [0, clip->duration()].
std::vector<Eigen::Matrix4d> pose_joints(const Skeleton& skeleton, const Clip* clip, double t);

// S_j = joint_world[j] · inverse_bind[j]: bind-space → posed model space per joint (a missing
// inverse bind matrix counts as the identity, as in glTF).
std::vector<Eigen::Matrix4d> skinning_matrices(const Skeleton& skeleton,
                                               const std::vector<Eigen::Matrix4d>& joint_world);

// Per-vertex blended affine M_i = Σ_j w_ij S_j, written as 12 floats per vertex (the top 3×4 rows,
// row-major): out12 gets #V × 12 entries. Throws InputError if a joint index is out of range.
void blend_transforms(const SkinWeights& skin, const std::vector<Eigen::Matrix4d>& skinning,
                      std::vector<float>& out12);

// The bind-space mesh posed at time t of `clip` (null = rest pose): vertices by M_i, normals by the
// cofactor of M_i's linear part (renormalised). A mesh without skin weights comes back unchanged.
TriMesh pose_mesh(const TriMesh& bind, const Character& character, const Clip* clip, double t);

}  // namespace anamorph
