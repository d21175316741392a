// `anamorph benchmark PROJECT`: how fast the project's field runs on its own model at a view — the
// per-frame update a viewer pays (μ', Σ' and the SH frame rotation for splats; vertices and normals
// for meshes), the bake path, and what each layer holds in memory. Prints a report; --json writes it
// as a file too (atomically). A skinned character adds skinning + the field against the field alone.
#include <tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "anamorph/apply/apply_mesh.h"
#include "anamorph/apply/character_field.h"
#include "anamorph/apply/splat_deformer.h"
#include "anamorph/core/error.h"
#include "anamorph/field/field_gpu_data.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/render/gpu_field.h"
#include "anamorph/rig/rig_warp.h"
#include "anamorph/view/gpu_character.h"
#include "character_view.h"
#include "cli_util.h"
#include "commands.h"

namespace anamorph::cli {

namespace {

struct BenchArgs {
  std::string project, view, json;
  int frames = 20;
  int threads = 0;
  bool no_gpu = false;
  TimeArgs time;
};

struct Timing {
  double min_ms = 0, median_ms = 0;
};

// Runs f `frames` times after one untimed warm-up call; min and median wall time.
template <class F>
Timing time_frames(int frames, F&& f) {
  f();
  std::vector<double> ms;
  for (int i = 0; i < frames; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return {ms.front(), ms[ms.size() / 2]};
}

nlohmann::json to_json(const Timing& t) { return {{"min_ms", t.min_ms}, {"median_ms", t.median_ms}}; }

// The GPU field (GpuField, shaders/field.glsl) on the same splats and view: the pass alone by GL timer
// queries, and the pass with the read-back the renderer's CPU sort needs today, by wall clock.
void bench_gpu_field(const ProjectSession& s, const OrbitView& v, int frames, nlohmann::json& report) {
  if (!field_gpu_supported(s.field)) {
    std::printf("  GPU field: not available for this project (a layer's warp is not a rig warp)\n");
    return;
  }
  std::unique_ptr<Gl> gl;
  std::unique_ptr<GpuField> g;
  try {
    gl = std::make_unique<Gl>();
    gl->renderer();
    g = std::make_unique<GpuField>();
  } catch (const Error& e) {
    std::printf("  GPU field: no GL (%s)\n", e.what());
    return;
  }
  const SplatCloud& c = s.model.splats;
  const SplatDeformer d(c);
  const size_t n = d.size();
  std::vector<float> pos(3 * n), cov(6 * n), rot(4 * n);
  for (size_t k = 0; k < n; ++k) {
    for (int j = 0; j < 3; ++j) pos[3 * k + j] = c.positions(d.order()[k], j);
    d.rest_covariance(k, cov.data() + 6 * k);
  }
  const FieldGpuData data = pack_field_gpu(s.field);
  g->set_field(data);
  g->set_splats(pos.data(), cov.data(), n);
  g->set_view(field_gpu_view(s.field, v));
  g->set_timing(true);
  std::vector<double> pass;
  const Timing wall = time_frames(frames, [&] {
    g->deform_splats();
    pass.push_back(g->last_pass_ms());
    g->read_splats(pos.data(), cov.data(), rot.data());
  });
  std::sort(pass.begin(), pass.end());
  const Timing gpu{pass.front(), pass[pass.size() / 2]};
  const char* kind = gl->renderer().software_gl() ? "software GL" : "hardware GL";
  // Software GL (llvmpipe) runs the vertex work outside what its timer queries see: they read 0 there.
  const bool timed = gpu.median_ms > 0.0;
  std::printf(
      "  GPU field (%s; tables %.2f MB), with the SH rotation: pass (GL timer query) %s; pass + read-back "
      "(wall clock): min %.2f ms, median %.2f ms\n",
      kind, static_cast<double>(data.bytes()) / 1e6,
      timed ? ("min " + std::to_string(gpu.min_ms) + " ms, median " + std::to_string(gpu.median_ms) + " ms")
                  .c_str()
            : "not measurable on this GL (the timer query reads 0)",
      wall.min_ms, wall.median_ms);
  report["gpu_field"] = {
      {"gl", kind}, {"tables_bytes", data.bytes()}, {"pass", to_json(gpu)}, {"with_readback", to_json(wall)}};
}

// The GPU character pass (GpuCharacterDeformer: the field and the skinning in one vertex pass) on the
// same skinned meshes, per frame with the read-back of the posed vertices and normals (wall clock).
void bench_gpu_character(const CharacterField& cf, const std::vector<const TriMesh*>& skinned,
                         const FieldView& fv, const CharacterPose& pose, int frames, nlohmann::json& report) {
  if (!field_gpu_supported(cf.field()) || cf.group_count() > static_cast<size_t>(kGpuCharacterMaxGroups)) {
    std::printf("  GPU character pass: not available for this project (a non-rig warp or over %d groups)\n",
                kGpuCharacterMaxGroups);
    return;
  }
  std::vector<TriMesh> meshes;
  for (const TriMesh* m : skinned) meshes.push_back(*m);
  std::unique_ptr<Gl> gl;
  std::unique_ptr<GpuCharacterDeformer> g;
  try {
    gl = std::make_unique<Gl>();
    gl->renderer();
    g = std::make_unique<GpuCharacterDeformer>(cf, meshes);
  } catch (const Error& e) {
    std::printf("  GPU character pass: no GL (%s)\n", e.what());
    return;
  }
  std::vector<TriMesh> out;
  g->update(fv, pose, out);
  const Timing t = time_frames(frames, [&] { g->update(fv, pose, out); });
  const char* kind = gl->renderer().software_gl() ? "software GL" : "hardware GL";
  std::printf(
      "  per frame on the GPU (%s), field + skinning in one pass + read-back: min %.2f ms, median %.2f ms\n",
      kind, t.min_ms, t.median_ms);
  report["gpu_pass_with_readback"] = to_json(t);
  report["gpu_gl"] = kind;
}

// A skinned character's meshes (docs/design.md §23): skinning + the field per frame (each skinned mesh
// through a CharacterMeshDeformer at `now`: vertices and normals) against the field alone on the same
// bind meshes (deform_mesh), the two timed frame by frame in turn so that a load on the machine weighs on
// both alike; and their ratio (medians).
void bench_character(const ProjectSession& s, const OrbitView& v, const BenchArgs& a,
                     nlohmann::json& report) {
  const std::unique_ptr<CharacterField> cf = session_character_field(s);
  if (!cf) return;
  std::vector<const TriMesh*> skinned;
  size_t vertices = 0;
  for (const TriMesh& m : s.model.meshes)
    if (!m.skin.empty()) {
      skinned.push_back(&m);
      vertices += static_cast<size_t>(m.vertices.rows());
    }
  if (skinned.empty()) {
    std::printf("character: no skinned mesh to time\n");
    return;
  }
  // The cost does not depend on the pose (every vertex is blended and skinned, also at rest).
  const CharacterTime now = time_arg(s.model, a.time, a.project);
  const Character& c = cf->character();
  const CharacterPose pose = pose_character(c, now);
  std::vector<TriMesh> still, out_field(skinned.size()), out_both(skinned.size());
  std::vector<std::unique_ptr<CharacterMeshDeformer>> deformers;
  for (const TriMesh* m : skinned) {
    TriMesh& st = still.emplace_back(*m);
    st.skin = SkinWeights{};
    deformers.push_back(std::make_unique<CharacterMeshDeformer>(*cf, *m));
  }
  const FieldView fv(v);
  auto field_alone = [&] {
    for (size_t i = 0; i < still.size(); ++i)
      deform_mesh(s.field, fv, still[i], out_field[i], {.copy_static = false});
  };
  auto both = [&] {
    for (size_t i = 0; i < deformers.size(); ++i)
      deformers[i]->update(fv, pose, out_both[i], {.copy_static = false});
  };
  field_alone();
  both();
  std::vector<double> tf, tb;
  auto ms = [](auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  for (int i = 0; i < a.frames; ++i) {
    tf.push_back(ms(field_alone));
    tb.push_back(ms(both));
  }
  std::sort(tf.begin(), tf.end());
  std::sort(tb.begin(), tb.end());
  const Timing f{tf.front(), tf[tf.size() / 2]}, b{tb.front(), tb[tb.size() / 2]};
  const double ratio = f.median_ms > 0 ? b.median_ms / f.median_ms : 0.0;
  const std::string at = now.is_rest() ? std::string("the rest pose")
                                       : "clip '" + c.clips[static_cast<size_t>(now.clip)].name + "' at " +
                                             std::to_string(now.time) + " s";
  std::printf("character: %zu joints, %zu skinned mesh%s, %zu vertices, posed at %s\n",
              c.skeleton.joints.size(), skinned.size(), skinned.size() == 1 ? "" : "es", vertices,
              at.c_str());
  std::printf(
      "  per frame, the field alone on the bind meshes (deform_mesh): min %.2f ms, median %.2f ms\n"
      "  per frame, skinning + the field (CharacterMeshDeformer::update): min %.2f ms, median %.2f ms\n"
      "  skinning + field / field alone: %.2fx (medians)\n",
      f.min_ms, f.median_ms, b.min_ms, b.median_ms, ratio);
  report["character"] = {{"joints", c.skeleton.joints.size()},
                         {"skinned_vertices", vertices},
                         {"clip", now.is_rest() ? "" : c.clips[static_cast<size_t>(now.clip)].name},
                         {"time", now.is_rest() ? 0.0 : now.time},
                         {"field_alone", to_json(f)},
                         {"skinning_and_field", to_json(b)},
                         {"ratio", ratio}};
  if (!a.no_gpu) bench_gpu_character(*cf, skinned, fv, pose, a.frames, report["character"]);
}

void run_benchmark(const BenchArgs& a) {
  if (a.frames < 1 || a.frames > 100000)
    throw InputError("--frames must lie in [1, 100000], got " + std::to_string(a.frames));
  if (a.threads < 0)
    throw InputError("--threads must be 0 (all cores) or more, got " + std::to_string(a.threads));
  std::unique_ptr<tbb::global_control> limit;
  if (a.threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  static_cast<size_t>(a.threads));
  const ProjectSession s = load_project_session(a.project);
  if (s.model.empty()) throw InputError("the project's model is empty: nothing to time");
  // The view: as given, else the first enabled layer's own view (where that layer acts in full).
  OrbitView v{0.0, 0.0};
  if (!a.view.empty()) {
    v = parse_view(a.view);
  } else {
    for (const ProjectLayer& l : s.project.layers)
      if (l.enabled) {
        v = l.rig.view;
        break;
      }
  }
  const std::vector<size_t> active = s.field.active_layers(v);
  const std::vector<double> weights = s.field.weights(v);
  const size_t threads = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  nlohmann::json report;
  report["project"] = a.project;
  report["view_deg"] = {rad_to_deg(v.azimuth), rad_to_deg(v.polar)};
  report["threads"] = threads;
  report["frames"] = a.frames;
  report["layers"] = s.project.layers.size();
  report["active_layers"] = active.size();
  std::printf(
      "project: %s, %zu layers, %zu active at view %.1f,%.1f\nthreads: %zu; frames per figure: %d (after one "
      "warm-up)\n",
      a.project.c_str(), s.project.layers.size(), active.size(), rad_to_deg(v.azimuth), rad_to_deg(v.polar),
      threads, a.frames);
  if (active.empty())
    std::printf(
        "  (no layer acts at this view: the deformation is the identity and costs nothing; pass --view)\n");

  // What each layer holds (independent of the model's size).
  nlohmann::json mem = nlohmann::json::array();
  for (size_t i = 0; i < s.field.layers().size(); ++i) {
    const FieldLayer& l = s.field.layers()[i];
    const auto* rig = dynamic_cast<const RigWarp*>(l.warp.get());
    const size_t warp_bytes = rig ? rig->memory_bytes() : 0;
    const size_t bytes = DeformationField::bytes_per_layer_record() + warp_bytes;
    const bool acts = std::find(active.begin(), active.end(), i) != active.end();
    std::printf("  layer %zu '%s': %s, weight %.3g, %.2f MB (record %zu B + warp %.2f MB)\n", i + 1,
                l.name.c_str(), acts ? "active" : "inactive", weights[i], bytes / 1e6,
                DeformationField::bytes_per_layer_record(), warp_bytes / 1e6);
    mem.push_back({{"name", l.name}, {"active", acts}, {"weight", weights[i]}, {"bytes", bytes}});
  }
  report["layer_memory"] = mem;

  if (s.model.splats.size() > 0) {
    const SplatCloud& c = s.model.splats;
    const auto t0 = std::chrono::steady_clock::now();
    const SplatDeformer d(c);
    const double prep =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    DeformedSplatGeometry g;
    const Timing frame = time_frames(a.frames, [&] { d.update(s.field, v, g, false); });
    std::printf("splats: %zu (SH degree %d); preparing the deformer %.1f ms\n", c.size(), c.sh_degree, prep);
    std::printf("  per frame, centres and covariances (SplatDeformer::update): min %.2f ms, median %.2f ms\n",
                frame.min_ms, frame.median_ms);
    report["splats"] = c.size();
    report["prepare_ms"] = prep;
    report["frame"] = to_json(frame);
    if (c.sh_degree > 0) {
      const Timing sh = time_frames(a.frames, [&] { d.update(s.field, v, g, true); });
      std::printf("  per frame with the SH frame rotation: min %.2f ms, median %.2f ms\n", sh.min_ms,
                  sh.median_ms);
      report["frame_sh"] = to_json(sh);
    }
  }
  if (s.model.splats.size() > 0 && !a.no_gpu) bench_gpu_field(s, v, a.frames, report);
  bench_character(s, v, a, report);
  // The bake path (what `bake` writes: scales and rotations, rotated SH coefficients, mesh normals).
  Model out;
  const Timing bake = time_frames(std::min(a.frames, 5), [&] { deform_model(s.field, v, s.model, out); });
  size_t vertices = 0;
  for (const TriMesh& m : s.model.meshes) vertices += static_cast<size_t>(m.vertices.rows());
  if (vertices > 0) std::printf("meshes: %zu, %zu vertices\n", s.model.meshes.size(), vertices);
  std::printf("  the whole model as baked (deform_model, %d frames): min %.2f ms, median %.2f ms\n",
              std::min(a.frames, 5), bake.min_ms, bake.median_ms);
  report["mesh_vertices"] = vertices;
  report["bake"] = to_json(bake);
  if (!a.json.empty()) {
    write_file_atomically(a.json, report.dump(2) + "\n");
    std::printf("wrote %s\n", a.json.c_str());
  }
}

}  // namespace

void add_benchmark_command(CLI::App& app) {
  auto a = std::make_shared<BenchArgs>();
  auto* cmd = app.add_subcommand(
      "benchmark",
      "Time a project's deformation on its model at a view (per frame, baked) and report memory per layer");
  cmd->add_option("PROJECT", a->project, "Project file")->required();
  cmd->add_option("--view", a->view, "AZIMUTH,POLAR, degrees (default: the first enabled layer's view)");
  cmd->add_option("--frames", a->frames, "Timed frames per measurement (after one warm-up)")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "Worker threads (0: all cores)")->capture_default_str();
  cmd->add_option("--json", a->json, "Also write the report as JSON to this file");
  cmd->add_flag("--no-gpu", a->no_gpu, "Skip the GPU field's timing (it needs a GL context)");
  add_time_options(*cmd, a->time, "timed");
  cmd->callback([a] { run_benchmark(*a); });
}

}  // namespace anamorph::cli
