// Splats bound to a skeleton (apply/bind_splats.h, model/splat_skin.h, design §28): a splat on a mesh
// vertex takes that vertex's weights; the bind pose leaves the cloud bit for bit; a splat on a rigid part
// moves, turns its covariance (Σ' = MΣMᵀ) and its SH (by M's rotation) exactly as the part; the bound
// cloud keeps weights, skeleton and clips through a PLY round trip; bad inputs are errors that say why.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <string>

#include "anamorph/apply/bind_splats.h"
#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/model/sh_rotation.h"
#include "anamorph/model/splat_skin.h"

namespace fs = std::filesystem;

namespace anamorph {
namespace {

const Model& character() {
  static const Model m = make_demo_character({.mesh_resolution = 24});
  return m;
}

// Splats at the given points: random small anisotropic Gaussians with degree-3 SH.
SplatCloud cloud_at(const std::vector<Eigen::Vector3f>& pts, unsigned seed = 5) {
  SplatCloud c;
  c.resize(pts.size(), 3);
  std::mt19937 rng(seed);
  std::normal_distribution<float> g;
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    c.positions.row(r) = pts[i].transpose();
    c.log_scales.row(r) << std::log(0.01f) + 0.3f * g(rng), std::log(0.02f) + 0.3f * g(rng), std::log(0.005f);
    c.rotations.row(r) << g(rng), g(rng), g(rng), g(rng);
    c.opacity_logits[r] = 2.f;
    c.sh_dc.row(r) << g(rng), g(rng), g(rng);
    for (Eigen::Index k = 0; k < c.sh_rest.cols(); ++k) c.sh_rest(r, k) = 0.2f * g(rng);
  }
  return c;
}

std::map<int, float> weights_of(const SkinWeights& s, Eigen::Index row) {
  std::map<int, float> m;
  for (int k = 0; k < 8; ++k)
    if (s.weights(row, k) != 0.f) m[s.joints(row, k)] += s.weights(row, k);
  return m;
}

TEST(BindSplats, SplatOnAVertexTakesThatVertexsWeights) {
  const TriMesh& mesh = character().meshes.at(0);
  std::vector<Eigen::Vector3f> pts;
  std::vector<Eigen::Index> rows;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); v += 7) {
    pts.emplace_back(mesh.vertices.row(v).transpose());
    rows.push_back(v);
  }
  SplatBindReport rep;
  const SkinWeights s = splat_weights_from_mesh(cloud_at(pts), character(), {}, &rep);
  EXPECT_EQ(rep.max_distance, 0.0);
  size_t blended = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto want = weights_of(mesh.skin, rows[i]);
    EXPECT_EQ(weights_of(s, static_cast<Eigen::Index>(i)), want) << "vertex " << rows[i];
    blended += want.size() > 1;
  }
  EXPECT_GT(blended, 10u) << "the test should include vertices with two influences";
  // Between two vertices: the barycentric blend, renormalised, summing to 1.
  const Eigen::Vector3i f = mesh.faces.row(0).transpose();
  const Eigen::Vector3f mid = (mesh.vertices.row(f[0]) + mesh.vertices.row(f[1])).transpose() / 2.f;
  const SkinWeights m = splat_weights_from_mesh(cloud_at({mid}), character(), {});
  std::map<int, double> want;
  for (int c = 0; c < 2; ++c)
    for (const auto& [j, w] : weights_of(mesh.skin, f[c])) want[j] += 0.5 * w;
  float sum = 0;
  for (const auto& [j, w] : weights_of(m, 0)) {
    EXPECT_NEAR(w, want[j], 1e-5) << "joint " << j;
    sum += w;
  }
  EXPECT_NEAR(sum, 1.f, 1e-6f);
  // Top-1: all on the heaviest joint.
  const SkinWeights one = splat_weights_from_mesh(cloud_at({mid}), character(), {.max_influences = 1});
  EXPECT_EQ(one.weights(0, 0), 1.f);
  EXPECT_EQ(one.weights.row(0).tail<7>().cwiseAbs().sum(), 0.f);
}

std::vector<Eigen::Vector3f> surface_points(size_t step) {
  const TriMesh& mesh = character().meshes.at(0);
  std::vector<Eigen::Vector3f> pts;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); v += static_cast<Eigen::Index>(step))
    pts.emplace_back(mesh.vertices.row(v).transpose());
  return pts;
}

TEST(BindSplats, BindPoseIsBitExact) {
  const Model bound = bind_splats_to_skeleton(cloud_at(surface_points(3)), character());
  ASSERT_TRUE(has_splat_skin(bound.splats));
  const CharacterField field(DeformationField{}, bound.character, {});
  const SplatCloud& in = bound.splats;
  const Model rest =
      deform_character_model(field, FieldView(OrbitView{}, Eigen::Vector3d(0, 0, 5)), {}, bound);
  const SplatCloud& out = rest.splats;
  ASSERT_EQ(out.size(), in.size());
  auto same = [](const auto& a, const auto& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0;
  };
  EXPECT_TRUE(same(out.positions, in.positions));
  EXPECT_TRUE(same(out.log_scales, in.log_scales));
  EXPECT_TRUE(same(out.rotations, in.rotations));
  EXPECT_TRUE(same(out.sh_rest, in.sh_rest));
  EXPECT_TRUE(same(out.sh_dc, in.sh_dc));
  EXPECT_TRUE(same(out.opacity_logits, in.opacity_logits));
  EXPECT_FALSE(has_splat_skin(out)) << "a posed (still) cloud drops the weights";
  // In bind space (deform_character_bind) the weights and the skeleton stay.
  const Model kept =
      deform_character_bind(field, FieldView(OrbitView{}, Eigen::Vector3d(0, 0, 5)), {}, bound);
  EXPECT_TRUE(has_splat_skin(kept.splats));
  EXPECT_FALSE(kept.character.empty());
}

TEST(BindSplats, SplatOnARigidPartMovesTurnsAndRecoloursLikeThePart) {
  const Character& ch = character().character;
  const int head = ch.skeleton.find("head"), arm = ch.skeleton.find("arm_r");
  ASSERT_GE(head, 0);
  ASSERT_GE(arm, 0);
  SplatCloud cloud =
      cloud_at({{0.f, 1.6f, 0.1f}, {0.1f, 1.5f, 0.2f}, {-0.5f, 0.9f, 0.f}, {-0.6f, 0.8f, 0.1f}});
  SkinWeights skin;
  skin.joints.setZero(4, 8);
  skin.weights.setZero(4, 8);
  for (Eigen::Index i = 0; i < 4; ++i) {
    skin.joints(i, 0) = i < 2 ? head : arm;
    skin.weights(i, 0) = 1.f;
  }
  set_splat_skin_weights(cloud, skin);
  ASSERT_EQ(splat_skin_weights(cloud).joints, skin.joints);
  Model bound;
  bound.splats = cloud;
  bound.character = ch;
  const CharacterField field(DeformationField{}, ch, {});
  const CharacterTime now{ch.find_clip("turn_and_wave"), 1.0};
  const Model posed =
      deform_character_model(field, FieldView(OrbitView{}, Eigen::Vector3d(0, 0, 5)), now, bound);
  const CharacterPose pose = pose_character(ch, now);
  for (Eigen::Index i = 0; i < 4; ++i) {
    const Eigen::Matrix4d s = pose.skinning[static_cast<size_t>(skin.joints(i, 0))];
    const Eigen::Matrix3d l = s.topLeftCorner<3, 3>();
    ASSERT_GT((l - Eigen::Matrix3d::Identity()).norm(), 0.1) << "the part should have turned at t = 1";
    const Eigen::Vector3d mu = cloud.positions.row(i).transpose().cast<double>();
    const Eigen::Vector3d want = l * mu + s.topRightCorner<3, 1>();
    EXPECT_LT((posed.splats.positions.row(i).transpose().cast<double>() - want).norm(), 1e-6);
    // Σ' = M Σ Mᵀ.
    const Eigen::Matrix3d sigma = cloud.covariance(static_cast<size_t>(i)).cast<double>();
    const Eigen::Matrix3d want_sigma = l * sigma * l.transpose();
    const Eigen::Matrix3d got_sigma = posed.splats.covariance(static_cast<size_t>(i)).cast<double>();
    EXPECT_LT((got_sigma - want_sigma).norm(), 1e-5 * want_sigma.norm());
    // SH by the polar rotation of M (sh_rotation.h), and so the colour seen along R·d is the old one along d.
    const Eigen::Matrix3f q = polar_rotation(l).cast<float>();
    std::vector<float> want_sh(static_cast<size_t>(cloud.sh_rest.cols()));
    rotate_sh_coefficients(q, 3, cloud.sh_rest.data() + i * cloud.sh_rest.cols(), want_sh.data());
    for (Eigen::Index k = 0; k < cloud.sh_rest.cols(); ++k)
      EXPECT_NEAR(posed.splats.sh_rest(i, k), want_sh[static_cast<size_t>(k)], 1e-5f);
    for (const Eigen::Vector3f& d : {Eigen::Vector3f(0, 0, -1), Eigen::Vector3f(0.6f, 0, -0.8f)}) {
      const Eigen::Vector3f c0 = cloud.color(static_cast<size_t>(i), d);
      const Eigen::Vector3f c1 = posed.splats.color(static_cast<size_t>(i), (q * d).normalized());
      EXPECT_LT((c0 - c1).cwiseAbs().maxCoeff(), 1e-4f);
    }
  }
}

TEST(BindSplats, PlyRoundTripKeepsWeightsSkeletonAndClips) {
  const fs::path dir = fs::temp_directory_path() / "anamorph_bind_splats_roundtrip";
  fs::create_directories(dir);
  const Model bound = bind_splats_to_skeleton(cloud_at(surface_points(5)), character());
  save_model(dir / "bound.ply", bound);
  const Model back = load_model(dir / "bound.ply");
  EXPECT_TRUE(back.meshes.empty());
  ASSERT_EQ(back.splats.size(), bound.splats.size());
  const SkinWeights a = splat_skin_weights(bound.splats), b = splat_skin_weights(back.splats);
  EXPECT_EQ(a.joints, b.joints);
  EXPECT_EQ(std::memcmp(a.weights.data(), b.weights.data(), sizeof(float) * a.weights.size()), 0);
  EXPECT_TRUE(back.splats.extra_elements.empty()) << "the character's elements are taken out of the cloud";
  const Character &c0 = bound.character, &c1 = back.character;
  ASSERT_EQ(c1.skeleton.joints.size(), c0.skeleton.joints.size());
  for (size_t j = 0; j < c0.skeleton.joints.size(); ++j) {
    const Joint &x = c0.skeleton.joints[j], &y = c1.skeleton.joints[j];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent);
    EXPECT_EQ(x.translation, y.translation);
    EXPECT_EQ(x.rotation.coeffs(), y.rotation.coeffs());
    EXPECT_EQ(x.scale, y.scale);
    EXPECT_EQ(c0.skeleton.inverse_bind[j], c1.skeleton.inverse_bind[j]);
  }
  ASSERT_EQ(c1.clips.size(), c0.clips.size());
  for (size_t c = 0; c < c0.clips.size(); ++c) {
    EXPECT_EQ(c0.clips[c].name, c1.clips[c].name);
    ASSERT_EQ(c0.clips[c].channels.size(), c1.clips[c].channels.size());
    for (size_t k = 0; k < c0.clips[c].channels.size(); ++k) {
      const ClipChannel &x = c0.clips[c].channels[k], &y = c1.clips[c].channels[k];
      EXPECT_EQ(x.joint, y.joint);
      EXPECT_EQ(x.path, y.path);
      EXPECT_EQ(x.interpolation, y.interpolation);
      EXPECT_EQ(x.times, y.times);
      EXPECT_EQ(x.values, y.values);
    }
  }
  // Written again: the same bytes.
  save_model(dir / "again.ply", back);
  const auto bytes = [](const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  EXPECT_EQ(bytes(dir / "bound.ply"), bytes(dir / "again.ply"));
  fs::remove_all(dir);
}

TEST(BindSplats, BadInputsSayWhy) {
  Model still = character();
  still.meshes[0].skin = SkinWeights{};
  try {
    splat_weights_from_mesh(cloud_at(surface_points(50)), still, {});
    ADD_FAILURE() << "no skin should throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no skinned mesh"), std::string::npos) << e.what();
  }
  std::vector<Eigen::Vector3f> far = surface_points(50);
  for (auto& p : far) p += Eigen::Vector3f(10, 0, 0);
  try {
    splat_weights_from_mesh(cloud_at(far), character(), {});
    ADD_FAILURE() << "a cloud beside the mesh should throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("median distance"), std::string::npos) << e.what();
  }
  EXPECT_THROW(splat_weights_from_mesh(cloud_at(far), character(), {.max_influences = 9}), InputError);
  // A few stray splats are reported, not refused.
  std::vector<Eigen::Vector3f> some = surface_points(20);
  some.push_back({10.f, 0.f, 0.f});
  SplatBindReport rep;
  splat_weights_from_mesh(cloud_at(some), character(), {}, &rep);
  EXPECT_EQ(rep.beyond, 1u);
  EXPECT_EQ(rep.farthest, some.size() - 1);
  EXPECT_GT(rep.max_distance, 9.0);
}

}  // namespace
}  // namespace anamorph
