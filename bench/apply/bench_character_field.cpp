// Skinning plus the field for a 100K-vertex skinned mesh per frame against the field alone on the same
// mesh (docs/design.md §23; the target is at most 1.5×). The field: one layer with a real rig's φ (the
// bear silhouette of the rig tests, posed), acting from the view drawn. The character: 8 joints, up to 4
// influences per vertex, posed by a clip at a time away from the rest pose (so S(t) ≠ I).
// Run: bench_character_field [--benchmark_filter=...]; threads: TBB's default, or ANAMORPH_BENCH_THREADS=2.
// The last lines print the ratios for the layer authored at rest and at t = 0.3 (then conjugated by S_g):
// medians of 60 frames each, the two paths in turn.
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/character_field.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_warp.h"
#include "rig_test_shapes.h"

namespace anamorph {
namespace {

constexpr Eigen::Index kVertices = 100'000;
constexpr int kJoints = 8;

// A chain of joints up +y, each turning a little about +z and +y over 1 s.
Character chain() {
  Character c;
  for (int j = 0; j < kJoints; ++j) {
    Joint joint;
    joint.name = "j" + std::to_string(j);
    joint.parent = j - 1;
    joint.translation = j == 0 ? Eigen::Vector3d(0, -1, 0) : Eigen::Vector3d(0, 2.0 / kJoints, 0);
    c.skeleton.joints.push_back(joint);
  }
  // Inverse binds: the rest pose's world transforms inverted.
  Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
  for (int j = 0; j < kJoints; ++j) {
    Eigen::Matrix4d local = Eigen::Matrix4d::Identity();
    local.topRightCorner<3, 1>() = c.skeleton.joints[static_cast<size_t>(j)].translation;
    world = world * local;
    c.skeleton.inverse_bind.push_back(world.inverse());
  }
  Clip clip;
  clip.name = "sway";
  for (int j = 0; j < kJoints; ++j) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.08, Eigen::Vector3d(0.3, 1, 1).normalized()));
    clip.channels.push_back(ClipChannel{.joint = j,
                                        .path = ClipPath::kRotation,
                                        .interpolation = ClipInterpolation::kLinear,
                                        .times = {0.0, 1.0},
                                        .values = {0, 0, 0, 1, q.x(), q.y(), q.z(), q.w()}});
  }
  c.clips.push_back(clip);
  return c;
}

// 100K vertices in the unit ball with normals, weighted by distance to the chain's joints (≤ 4 each).
TriMesh skinned_mesh() {
  TriMesh m;
  m.vertices.resize(kVertices, 3);
  m.normals.resize(kVertices, 3);
  m.skin.joints = Eigen::Matrix<int, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(kVertices, 8);
  m.skin.weights = Eigen::Matrix<float, Eigen::Dynamic, 8, Eigen::RowMajor>::Zero(kVertices, 8);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (Eigen::Index i = 0; i < kVertices; ++i) {
    Eigen::Vector3f p;
    do p = Eigen::Vector3f(u(rng), u(rng), u(rng));
    while (p.squaredNorm() > 1.f);
    m.vertices.row(i) = p.transpose();
    m.normals.row(i) = p.normalized().transpose();
    const float s = (p.y() + 1.f) * 0.5f * (kJoints - 1);  // position along the chain
    const int j0 = std::clamp(static_cast<int>(std::floor(s)) - 1, 0, kJoints - 4);
    float sum = 0;
    for (int k = 0; k < 4; ++k) {
      const float w = 1.f / (1.f + std::pow(s - static_cast<float>(j0 + k), 2.f) * 4.f);
      m.skin.joints(i, k) = j0 + k;
      m.skin.weights(i, k) = w;
      sum += w;
    }
    for (int k = 0; k < 4; ++k) m.skin.weights(i, k) /= sum;
  }
  m.faces.resize(0, 3);
  return m;
}

struct Scene {
  Character character = chain();
  TriMesh mesh = skinned_mesh();
  TriMesh still;  // the same vertices without skin weights
  DeformationField field;
  FieldView view{OrbitView{}};
  std::unique_ptr<CharacterField> on_character;
  std::unique_ptr<CharacterMeshDeformer> deformer;
  // The same layer authored at t = 0.3 of the clip: conjugated by each vertex's S_g.
  std::unique_ptr<CharacterField> posed_authoring;
  std::unique_ptr<CharacterMeshDeformer> posed_deformer;
  CharacterPose pose;
  Scene() {
    still = mesh;
    still.skin = SkinWeights{};
    const std::vector<Eigen::Vector2d> handles = {{200, 110}, {150, 62},  {250, 62},  {200, 200}, {200, 280},
                                                  {80, 240},  {320, 240}, {160, 360}, {240, 360}, {200, 160}};
    const OrbitParams cam{.radius = 3.0, .width = 400, .height = 400};
    Rig rig = build_rig(test::bear_mask(), {}, cam, handles);
    for (size_t j = 0; j < rig.handles.size(); ++j) {
      rig.handles[j].translation = {6.0 * static_cast<double>(j % 3) - 6.0,
                                    -4.0 * static_cast<double>(j % 2)};
      rig.handles[j].rotation = 0.05 * static_cast<double>(j);
    }
    FieldLayer l;
    l.name = "bear";
    l.warp = std::make_shared<RigWarp>(rig);
    l.view = rig.view;
    l.camera = make_orbit_camera(rig.view, cam);
    l.target = cam.target;
    field.add_layer(l);
    view = FieldView(OrbitView{0.05, 0.02}, cam);
    on_character =
        std::make_unique<CharacterField>(field, character, std::vector<LayerBinding>{LayerBinding{}});
    deformer = std::make_unique<CharacterMeshDeformer>(*on_character, mesh);
    posed_authoring = std::make_unique<CharacterField>(
        field, character, std::vector<LayerBinding>{LayerBinding{.authored = {.clip = 0, .time = 0.3}}});
    posed_deformer = std::make_unique<CharacterMeshDeformer>(*posed_authoring, mesh);
    pose = pose_character(character, {.clip = 0, .time = 0.6});
  }
};

Scene& scene() {
  static Scene s;
  return s;
}

void BM_FieldAlone(benchmark::State& state) {
  Scene& s = scene();
  TriMesh out;
  for (auto _ : state) {
    deform_mesh(s.field, s.view, s.still, out, {.copy_static = false});
    benchmark::DoNotOptimize(out.vertices.data());
  }
  state.SetItemsProcessed(state.iterations() * kVertices);
}
BENCHMARK(BM_FieldAlone)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SkinningAndField(benchmark::State& state) {
  Scene& s = scene();
  TriMesh out;
  for (auto _ : state) {
    s.deformer->update(s.view, s.pose, out, {.copy_static = false});
    benchmark::DoNotOptimize(out.vertices.data());
  }
  state.SetItemsProcessed(state.iterations() * kVertices);
}
BENCHMARK(BM_SkinningAndField)->Unit(benchmark::kMillisecond)->UseRealTime();

// Seen from behind the layer: only the skinning (and its normals) is left.
void BM_SkinningAlone(benchmark::State& state) {
  Scene& s = scene();
  TriMesh out;
  const FieldView behind(OrbitView{3.1, 0.0}, OrbitParams{.radius = 3.0, .width = 400, .height = 400});
  for (auto _ : state) {
    s.deformer->update(behind, s.pose, out, {.copy_static = false});
    benchmark::DoNotOptimize(out.vertices.data());
  }
  state.SetItemsProcessed(state.iterations() * kVertices);
}
BENCHMARK(BM_SkinningAlone)->Unit(benchmark::kMillisecond)->UseRealTime();

// Wall and process CPU time of f, in ms.
template <class F>
std::pair<double, double> time_ms(F&& f) {
  timespec c0{}, c1{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
  const auto t0 = std::chrono::steady_clock::now();
  f();
  const auto t1 = std::chrono::steady_clock::now();
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
  const double cpu =
      static_cast<double>(c1.tv_sec - c0.tv_sec) * 1e3 + static_cast<double>(c1.tv_nsec - c0.tv_nsec) * 1e-6;
  return {std::chrono::duration<double, std::milli>(t1 - t0).count(), cpu};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The two paths frame by frame in turn (so that a load on the machine weighs on both alike), 60 frames
// each after a warm-up: medians of the wall time and of the process's CPU time (all threads).
void print_ratio(const char* what, const CharacterMeshDeformer& deformer) {
  Scene& s = scene();
  TriMesh a, b;
  auto field = [&] { deform_mesh(s.field, s.view, s.still, a, {.copy_static = false}); };
  auto both = [&] { deformer.update(s.view, s.pose, b, {.copy_static = false}); };
  field();
  both();
  std::vector<double> fw, fc, bw, bc;
  for (int i = 0; i < 60; ++i) {
    const auto [w0, c0] = time_ms(field);
    const auto [w1, c1] = time_ms(both);
    fw.push_back(w0);
    fc.push_back(c0);
    bw.push_back(w1);
    bc.push_back(c1);
  }
  std::printf(
      "100K-vertex character, 1 rig layer %s: field alone %.2f ms, skinning + field %.2f ms, ratio %.2fx "
      "(target <= 1.5x); CPU time %.2f ms and %.2f ms, ratio %.2fx\n",
      what, median(fw), median(bw), median(bw) / median(fw), median(fc), median(bc), median(bc) / median(fc));
}

}  // namespace
}  // namespace anamorph

int main(int argc, char** argv) {
  const char* threads = std::getenv("ANAMORPH_BENCH_THREADS");
  const int nthreads = threads ? std::atoi(threads) : 0;
  std::unique_ptr<tbb::global_control> limit;
  if (nthreads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, nthreads);
  std::printf("threads: %s\n", nthreads > 0 ? threads : "TBB default");
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  anamorph::print_ratio("authored at rest", *anamorph::scene().deformer);
  anamorph::print_ratio("authored at t = 0.3", *anamorph::scene().posed_deformer);
  return 0;
}
