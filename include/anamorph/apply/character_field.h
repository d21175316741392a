// The view-dependent field on a moving character (docs/design.md §23, "The field on a moving
// character"). The field lives in the model's bind space; each layer carries the pose it was authored at
// (a clip and a time, or the rest pose) and an anchor joint.
//
// Per vertex p (bind space) with blended skinning transforms S(t) (3×4, Σ_j w_j·K_j(t), K_j the joint's
// skinning matrix) and, per layer group g, S_g = S(t_g) at the group's authoring pose:
//   D_0 = p,   D_g = S_g⁻¹ · f_g( S_g · D_{g−1} ; v_g ),   x(t) = S(t) · D_n
// f_g is the plain composition field (docs/design.md §3) of the group's layers, evaluated at v_g: the
// viewing camera carried from its anchor joint's frame at t into that joint's frame at t_g,
//   eye_g = G_a(t_g) · G_a(t)⁻¹ · eye      (G_a: the anchor joint → model space),
// so each layer weighs itself by how the anchor sees the camera. Consecutive layers with the same pose
// and anchor form one group (one conjugation, one field pass). Jacobian (normals by its cofactor):
//   J = A(t) · Π_g L_g⁻¹ · Df_g · L_g,   A, L_g the linear parts of S(t), S_g.
// At the authoring pose (t = t_g) and view the posed, deformed vertex is f_g(S_g·D): the edit lands on
// the posed render exactly as on a still model. A mesh without skin weights is not posed (S = I).
//
// A model without a character never comes here: deform_model / DeformedRenderer stay as they are.
// DeformationField knows nothing of skeletons; this class only runs sub-fields with their own views.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/model/mesh.h"
#include "anamorph/model/model.h"
#include "anamorph/model/skeleton.h"

namespace anamorph {

// A point of a character's time axis: a clip (index into Character::clips; −1 = the rest pose, the
// joints' own translation / rotation / scale) and a time in seconds (ignored in the rest pose).
struct CharacterTime {
  int clip = -1;
  double time = 0.0;
  bool is_rest() const { return clip < 0; }
  bool operator==(const CharacterTime& o) const { return clip == o.clip && (clip < 0 || time == o.time); }
};

// Where a layer sits on the character: the pose it was authored at, and the joint whose frame its view is
// measured in (−1 = the skeleton's root, its first joint without a parent).
struct LayerBinding {
  CharacterTime authored = {};
  int anchor = -1;
  bool operator==(const LayerBinding& o) const { return authored == o.authored && anchor == o.anchor; }
};

// The joints of a character at a time: joint → model space, and the skinning matrices (joint_world ·
// inverse_bind). InputError for a clip index out of range or a non-finite time.
struct CharacterPose {
  CharacterTime time;
  std::vector<Eigen::Matrix4d> joint_world;
  std::vector<Eigen::Matrix4d> skinning;
};
CharacterPose pose_character(const Character& character, const CharacterTime& time);

// The blended 3×4 transform of one vertex (row-major, 12 doubles): Σ_j w_j · skinning[j] (weights as
// stored; rows sum to 1).
Eigen::Matrix<double, 3, 4> blend_vertex_transform(const SkinWeights& skin, Eigen::Index vertex,
                                                   const std::vector<Eigen::Matrix4d>& skinning);

class CharacterField {
 public:
  // field: the project's layers (composition or VDG; in VDG mode all layers must share one binding).
  // bindings: one per layer of `field`. The character is copied. InputError for a binding whose clip
  // or anchor is out of range, a non-finite time, a count that differs from the field's layers.
  CharacterField(const DeformationField& field, const Character& character,
                 std::vector<LayerBinding> bindings);

  const Character& character() const { return character_; }
  const std::vector<LayerBinding>& bindings() const { return bindings_; }
  size_t group_count() const { return groups_.size(); }
  const DeformationField& field() const { return field_; }

  // The joint a binding's anchor names (−1 resolved to the root).
  int anchor_joint(const LayerBinding& b) const;
  // The view layer k is weighed at when the camera is at v and the character at `now` (see the top):
  // v itself where the anchor stands as it stood at the layer's authoring pose.
  FieldView layer_view(size_t layer, const FieldView& v, const CharacterPose& now) const;
  // B_k (or the VDG weight) of every layer at v and now.
  std::vector<double> weights(const FieldView& v, const CharacterPose& now) const;
  // Whether no layer acts at v and now (the character is only posed).
  bool is_identity(const FieldView& v, const CharacterPose& now) const;

  // Double-precision reference for one vertex of `skin` (or an unskinned point when skin is empty):
  // its posed, deformed position and, when jac is not null, the 3×3 Jacobian of p ↦ x(t) (bind → world).
  Eigen::Vector3d evaluate_point(const Eigen::Vector3d& p, const SkinWeights& skin, Eigen::Index vertex,
                                 const FieldView& v, const CharacterPose& now, Eigen::Matrix3d* jac) const;

  struct Group {
    size_t first = 0, count = 0;  // layers [first, first + count) of the field
    LayerBinding binding;
    int anchor = 0;          // resolved joint
    CharacterPose authored;  // the joints at the binding's pose
    DeformationField field;  // those layers only
  };
  const std::vector<Group>& groups() const { return groups_; }

  // The view group g's layers are weighed at (layer_view of its layers).
  FieldView group_view(const Group& g, const FieldView& v, const CharacterPose& now) const;

 private:
  DeformationField field_;
  Character character_;
  std::vector<LayerBinding> bindings_;
  std::vector<Group> groups_;
};

// One mesh prepared for a CharacterField (like SplatDeformer for a cloud): its blended transforms at each
// group's authoring pose, their inverses and S_g·p, computed once. `bind` and `field` must outlive it. A
// vertex whose blended transform at an authoring pose is singular (|det| < 1e-12) is left alone by that
// group.
class CharacterMeshDeformer {
 public:
  CharacterMeshDeformer(const CharacterField& field, const TriMesh& bind);
  // The mesh posed at `now` and deformed as seen from v: vertices and normals (by cof of the full
  // Jacobian); faces, UVs, colours and texture copied as deform_mesh copies them.
  void update(const FieldView& v, const CharacterPose& now, TriMesh& out,
              const MeshApplyOptions& options = {}) const;
  // The corrected bind-space mesh D_n (no skinning at `now`; `now` only places the anchors), its skin
  // weights kept: what skinning at any time then poses (normals by cof of the field's part).
  void update_bind(const FieldView& v, const CharacterPose& now, TriMesh& out,
                   const MeshApplyOptions& options = {}) const;
  const TriMesh& bind() const { return bind_; }

 private:
  void run(const FieldView& v, const CharacterPose& now, TriMesh& out, const MeshApplyOptions& options,
           bool posed) const;

  const CharacterField& field_;
  const TriMesh& bind_;
  bool skinned_ = false;
  // Per-vertex tables in 8-lane records (vertex i's element e at [(i / 8)·8·E + 8·e + i % 8] for E
  // elements; the vertex count rounded up to 8, the padding zero), read by the 8-lane kernel.
  std::vector<uint32_t> influence_start_;  // per 8 vertices: their first influence slot; one more at the end
  std::vector<float> influence_w_;         // per slot: 8 lanes of non-zero weights (zero = padding)
  std::vector<int> influence_j_;           // per slot: 8 lanes of their joints
  std::vector<float> bind_normals_;        // 3 per vertex
  std::vector<std::vector<float>> forward_;  // per group: 9 per vertex, the linear part of S_g
  std::vector<std::vector<float>> inverse_;  // per group: 13 per vertex, S_g⁻¹ (3×4) and 1 = left alone
  std::vector<std::vector<float>>
      posed_bind_;              // per group: n × 3 rows, S_g·p (what the first active group sees)
  std::vector<char> identity_;  // per group: S_g = I for every vertex (within 1e-9): no conjugation
  // Work buffers between groups (several active groups only): not thread-safe, one update at a time.
  mutable std::vector<float> d_, jac_, posed_;
};

// Splats bound to the skeleton (apply/bind_splats.h; `skin` one row per splat) on the character at `now`,
// seen from v: per splat the same map as a mesh vertex, x = S(t)·D_n, with its full Jacobian J (bind →
// world; posed = false: D_n and the field's part only, the skin kept): μ' = x, Σ' = J Σ Jᵀ, SH rotated by
// J's polar rotation, normals by cof(J). A splat whose map is the identity (within 1e-9: the bind pose,
// no active layer) keeps every stored value bit for bit. InputError for a skin of another row count or a
// joint index out of range.
void deform_character_splats(const CharacterField& field, const FieldView& v, const CharacterPose& now,
                             const SplatCloud& in, const SkinWeights& skin, SplatCloud& out,
                             bool posed = true);

// A whole model on its character at `now`, deformed as seen from v: every mesh through a
// CharacterMeshDeformer; splats bound to the skeleton (model/splat_skin.h) by deform_character_splats, other
// splats by the plain field at v. The model's result is a still model (no skin, no character).
void deform_character_model(const CharacterField& field, const FieldView& v, const CharacterTime& now,
                            const Model& model, Model& out);
Model deform_character_model(const CharacterField& field, const FieldView& v, const CharacterTime& now,
                             const Model& model);

// The model's meshes corrected in bind space as seen from v with the character at `now`
// (CharacterMeshDeformer::update_bind), skin weights and character kept; bound splats likewise
// (deform_character_splats, posed = false), other splats by the plain field.
Model deform_character_bind(const CharacterField& field, const FieldView& v, const CharacterTime& now,
                            const Model& model);

// A clip by name ("" = the rest pose, −1) for messages: InputError listing the clips when there is none
// of that name, and when the character has no clips / no skeleton.
int find_clip_or_throw(const Character& character, const std::string& name, const std::string& what);
// A joint by name ("" = the root, −1): InputError listing the joints when there is none of that name.
int find_joint_or_throw(const Character& character, const std::string& name, const std::string& what);

}  // namespace anamorph
