// The GPU character pass (GpuCharacterDeformer, field.glsl's ANAMORPH_FIELD_CHARACTER) against the CPU
// reference CharacterMeshDeformer: the demo character with two layer groups — one authored at t = 0.8 s
// of its clip and anchored to the head (conjugated by every vertex's skinning transform at that pose),
// with a turn layer turning the head toward the camera in the same group, and one at the rest pose
// anchored to the root — at three times; a copy of the mesh with random skins of up to
// 8 influences, some vertices weightless; an unskinned mesh beside it. Positions within float rounding
// of the CPU's float path, normals too. The refusals: a warp without a GPU form, too many groups.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "anamorph/core/error.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/grid_affine_warp.h"
#include "anamorph/field/turn_layer.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/model/framing.h"
#include "anamorph/render/gpu_field.h"
#include "anamorph/view/gpu_character.h"
#include "gl_fixture.h"

namespace anamorph {
namespace {

OrbitView deg(double az, double polar) { return {deg_to_rad(az), deg_to_rad(polar)}; }

// A layer authored from `view`: a smooth bump that drags the image's upper middle, as a grid warp (which
// the GPU field runs).
FieldLayer bump_layer(const OrbitView& view, const OrbitParams& op, const char* name) {
  FieldLayer l;
  l.name = name;
  l.view = view;
  l.camera = make_orbit_camera(view, op);
  l.target = op.target;
  const Eigen::Vector2d c(op.width * 0.5, op.height * 0.3);
  l.warp = std::make_shared<GridAffineWarp>(GridAffineWarp::from_function(
      -20, -20, 8, op.width / 8 + 6, op.height / 8 + 6, [c](const Eigen::Vector2d& q) {
        const double e = std::exp(-(q - c).squaredNorm() / (2 * 45.0 * 45.0));
        return Eigen::Vector2d(q + e * Eigen::Vector2d(16, -12));
      }));
  l.basis.width_azimuth_deg = 30;
  l.basis.width_polar_deg = 30;
  return l;
}

struct CharacterScene {
  Model model;
  OrbitParams op;
  DeformationField field;
  std::unique_ptr<CharacterField> cf;
};

CharacterScene make_scene() {
  CharacterScene s;
  s.model = make_demo_character({.mesh_resolution = 48});
  const Character& c = s.model.character;
  // A second copy of the mesh beside it with random skins (1..8 influences, every 41st vertex without
  // weights) and an unskinned third.
  TriMesh random = s.model.meshes[0];
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.05f, 1.f);
  std::uniform_int_distribution<int> joint(0, static_cast<int>(c.skeleton.joints.size()) - 1), slot(0, 7),
      count(1, 8);
  random.skin.joints.setZero();
  random.skin.weights.setZero();
  for (Eigen::Index i = 0; i < random.vertices.rows(); ++i) {
    random.vertices(i, 0) += 0.6f;
    if (i % 41 == 3) continue;
    for (int k = count(rng); k > 0; --k) {
      const int sl = slot(rng);
      random.skin.joints(i, sl) = joint(rng);
      random.skin.weights(i, sl) = u(rng);
    }
    random.skin.weights.row(i) /= random.skin.weights.row(i).sum();
  }
  TriMesh still = s.model.meshes[0];
  still.skin = SkinWeights{};
  still.vertices.col(0).array() -= 0.6f;
  s.model.meshes.push_back(random);
  s.model.meshes.push_back(still);
  s.op = frame_model(s.model, {.fov_deg = 40.0, .width = 240, .height = 240});
  s.field.add_layer(bump_layer(deg(20, 10), s.op, "posed, head"));
  // A turn layer in the same group: the head turned toward the camera about itself (posed at 0.8 s).
  const int head = c.skeleton.find("head");
  const LayerBinding posed{.authored = {.clip = 0, .time = 0.8}, .anchor = head};
  const Eigen::Vector3d head_at =
      pose_character(c, posed.authored).joint_world[static_cast<size_t>(head)].col(3).head<3>();
  FieldLayer turn = bump_layer(deg(20, 10), s.op, "head turn");
  turn.warp = std::make_shared<AffineWarp>(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
  TurnLayer t;
  t.pivot = head_at;
  t.box_centre = head_at + Eigen::Vector3d(0, 0.2, 0);
  t.box_half = Eigen::Vector3d(0.3, 0.25, 0.3);
  t.falloff = 0.2;
  t.gain_azimuth = 0.8;
  t.gain_elevation = 0.5;
  turn.turn = t;
  s.field.add_layer(turn);
  s.field.add_layer(bump_layer(deg(-30, 5), s.op, "rest, root"));
  s.cf =
      std::make_unique<CharacterField>(s.field, c, std::vector<LayerBinding>{posed, posed, LayerBinding{}});
  return s;
}

TEST(GpuCharacter, DeformsAndSkinsAsTheCpuDeformer) {
  ANAMORPH_REQUIRE_GL(r);
  (void)r;
  const CharacterScene s = make_scene();
  ASSERT_EQ(s.cf->group_count(), 2u);
  GpuCharacterDeformer gpu(*s.cf, s.model.meshes);
  std::vector<std::unique_ptr<CharacterMeshDeformer>> cpu;
  for (const TriMesh& m : s.model.meshes) cpu.push_back(std::make_unique<CharacterMeshDeformer>(*s.cf, m));
  const float size = 2.f;  // the model's height
  struct Case {
    double time;
    OrbitView view;
  };
  // At the posed layer's own time and view (its conjugation acts in full), at the rest layer's, and half
  // way through the turn from where the layers act most (the anchors have turned with the body).
  for (Case k : {Case{0.8, deg(20, 10)}, Case{0.0, deg(-30, 5)}, Case{2.1, {}}}) {
    SCOPED_TRACE("t = " + std::to_string(k.time));
    const CharacterPose now = pose_character(s.model.character, {.clip = 0, .time = k.time});
    if (k.time == 2.1) {
      double best = -1;
      for (double az = -180; az < 180; az += 10) {
        const FieldView c(deg(az, 8), make_orbit_camera(deg(az, 8), s.op).eye());
        const std::vector<double> w = s.cf->weights(c, now);
        if (std::min(w[0], w[2]) > best) {
          best = std::min(w[0], w[2]);
          k.view = deg(az, 8);
        }
      }
    }
    const FieldView v(k.view, make_orbit_camera(k.view, s.op).eye());
    const std::vector<double> w = s.cf->weights(v, now);
    ASSERT_GT(std::max(w[0], w[2]), 0.3) << "the check needs a layer acting";
    std::vector<TriMesh> a;
    gpu.update(v, now, a);
    ASSERT_EQ(a.size(), s.model.meshes.size());
    for (size_t i = 0; i < s.model.meshes.size(); ++i) {
      SCOPED_TRACE("mesh " + std::to_string(i));
      TriMesh b;
      cpu[i]->update(v, now, b);
      ASSERT_EQ(a[i].vertices.rows(), b.vertices.rows());
      ASSERT_EQ(a[i].normals.rows(), b.normals.rows());
      ASSERT_EQ(a[i].faces, b.faces);
      EXPECT_TRUE(a[i].skin.empty());
      const float dx = (a[i].vertices - b.vertices).cwiseAbs().maxCoeff();
      EXPECT_LT(dx, 2e-5f * size);
      double dn = 0;
      for (Eigen::Index p = 0; p < b.normals.rows(); ++p)
        if (b.normals.row(p).norm() > 0.5f)
          dn = std::max<double>(dn, (a[i].normals.row(p) - b.normals.row(p)).norm());
      EXPECT_LT(dn, 2e-3);
      // The field moved it (beyond the skinning alone) somewhere.
      TriMesh only;
      cpu[i]->update(FieldView(deg(180, 0), make_orbit_camera(deg(180, 0), s.op).eye()), now, only);
      EXPECT_GT((b.vertices - only.vertices).cwiseAbs().maxCoeff(), 1e-3f);
    }
  }
}

TEST(GpuCharacter, RefusesWhatThePassCannotDo) {
  ANAMORPH_REQUIRE_GL(r);
  (void)r;
  const CharacterScene s = make_scene();
  // A warp without a GPU form.
  DeformationField bump;
  FieldLayer l = bump_layer(deg(0, 0), s.op, "bump");
  l.warp = std::make_shared<BumpWarp>(Eigen::Vector2d(100, 100), 40.0, Eigen::Vector2d(5, 5));
  bump.add_layer(l);
  const CharacterField bf(bump, s.model.character, {LayerBinding{}});
  try {
    GpuCharacterDeformer g(bf, s.model.meshes);
    ADD_FAILURE() << "a bump warp must be refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rig warp"), std::string::npos) << e.what();
  }
  // 17 groups: alternating anchors.
  DeformationField many;
  std::vector<LayerBinding> bindings;
  for (int k = 0; k < kGpuCharacterMaxGroups + 1; ++k) {
    many.add_layer(bump_layer(deg(10.0 * k, 0), s.op, "layer"));
    bindings.push_back(LayerBinding{.authored = {}, .anchor = k % 2});
  }
  const CharacterField mf(many, s.model.character, bindings);
  try {
    GpuCharacterDeformer g(mf, s.model.meshes);
    ADD_FAILURE() << "17 groups must be refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("at most 16"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace anamorph
