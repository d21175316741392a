// GUI test of anamorph-studio: runs a scripted session in a real window under Xvfb (xvfb-run), then
// checks what it wrote: the layer pane changed where the dragged handle moved and (almost) nowhere far
// from it, the edit is gone from a view far from the layer's, and the saved project reloads equal; and
// killed with SIGKILL during an edit, the studio leaves an autosave that it offers when reopened.
// Exit codes: 0 pass, 1 fail, 77 skipped (no xvfb-run).
//   studio_session_check STUDIO_EXE WORK_DIR
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "anamorph/anim/camera_path_io.h"
#include "anamorph/anim/skinning.h"
#include "anamorph/core/error.h"
#include "anamorph/field/field_view.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/mirror.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "anamorph/studio/document.h"
#include "anamorph/studio/session_files.h"
#include "pick_scenes.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

int failures = 0;
// ANAMORPH_REQUIRE_ALL=1 (CI): what would be skipped for a missing tool or data fails instead.
bool require_all() {
  const char* v = std::getenv("ANAMORPH_REQUIRE_ALL");
  return v != nullptr && std::string(v) == "1";
}
void check(bool ok, const std::string& what) {
  std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) ++failures;
}

bool differs(const Image& a, const Image& b, int x, int y, int tol = 24) {
  for (int c = 0; c < 3; ++c)
    if (std::abs(int(a.pixel(x, y)[c]) - int(b.pixel(x, y)[c])) > tol) return true;
  return false;
}

// What a scripted studio session left: its exit status and its log.
struct SessionRun {
  int rc = -1;
  std::string log;
};

// Runs the studio `exe` on the script dir/SCRIPT ("session….txt") in a 1600×1000 virtual screen, HOME in
// dir, `model` (if any) opened first and `args` the studio's other arguments; its output goes to the log
// named like the script ("log….txt"; "log_SCRIPT" for another name), which is read back and printed
// under "log of NAME".
SessionRun run_studio(const fs::path& exe, const fs::path& dir, const std::string& script,
                      const std::string& name, const std::string& model, const std::string& args) {
  const std::string stem = "session";
  const std::string log_file =
      script.rfind(stem, 0) == 0 ? "log" + script.substr(stem.size()) : "log_" + script;
  const std::string cmd = "cd '" + dir.string() + "' && HOME='" + dir.string() +
                          "' xvfb-run -a -s '-screen 0 1600x1000x24' '" + exe.string() + "'" +
                          (model.empty() ? "" : " " + model) + " --script " + script + " " + args + " > " +
                          log_file + " 2>&1";
  SessionRun r;
  r.rc = std::system(cmd.c_str());
  std::ifstream in(dir / log_file);
  std::stringstream ss;
  ss << in.rdbuf();
  r.log = ss.str();
  std::printf("---- log of %s ----\n%s--------------------\n", name.c_str(), r.log.c_str());
  return r;
}

// Work is never lost: the studio is killed (SIGKILL) while a handle is being dragged, after its
// autosave (every 0.5 s here) caught the edit; the project file is untouched, the autosave holds the
// edit, and the studio reopening the project offers it for recovery.
void check_killed_session(const fs::path& exe, const fs::path& dir, const Project& saved) {
  const fs::path project = dir / "crash.anamorph.json", autosave = dir / "crash.autosave.json";
  fs::copy_file(dir / "out.anamorph.json", project, fs::copy_options::overwrite_existing);
  const std::string project_bytes = [&] {
    std::ifstream in(project, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }();
  fs::remove(autosave);
  fs::remove(dir / "studio4.pid");
  fs::remove(dir / "session4.rc");
  // An edit, then a drag that goes on until the kill (time-frames drags handle 0 every frame).
  std::ofstream(dir / "session4.txt") << "open crash.anamorph.json\nexpect-layers 1\ndrag-handle 0 -25 15\n"
                                         "time-frames 100000000\n";
  // The studio's own pid (exec keeps it), the session's exit status when xvfb-run returns.
  const std::string cmd =
      "cd '" + dir.string() + "' && (HOME='" + dir.string() +
      "' xvfb-run -a -s '-screen 0 1600x1000x24' sh -c 'echo $$ > studio4.pid; exec \"$0\" \"$@\"' '" +
      exe.string() + "' --script session4.txt --demo-splats 30000 --no-recent --autosave 0.5" +
      " > log4.txt 2>&1; echo $? > session4.rc) &";
  if (std::system(cmd.c_str()) != 0) {
    check(false, "starting the fourth session");
    return;
  }
  // Wait (up to 3 minutes) for an autosave that holds the edit.
  pid_t pid = 0;
  bool edited = false;
  for (int i = 0; i < 1800 && !edited; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (pid == 0) std::ifstream(dir / "studio4.pid") >> pid;
    if (fs::exists(dir / "session4.rc")) break;  // the studio ended by itself: a failure
    try {
      if (fs::exists(autosave)) {
        const Project a = load_project(autosave);
        edited =
            a.layers.size() == 1 && a.layers[0].rig.handles.size() == 4 &&
            (a.layers[0].rig.handles[0].translation - saved.layers[0].rig.handles[0].translation).norm() > 1;
      }
    } catch (const Error&) {
      // an autosave is replaced atomically, so this would be a failure; load_project below says so
    }
  }
  check(pid > 0 && edited,
        "the studio autosaved the edit while the drag goes on (pid " + std::to_string(pid) + ")");
  if (pid <= 0) return;
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // more autosaves of the ongoing drag
  check(kill(pid, SIGKILL) == 0, "SIGKILL sent to the studio in the middle of the drag");
  for (int i = 0; i < 300 && !fs::exists(dir / "session4.rc"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  int rc = -1;
  std::ifstream(dir / "session4.rc") >> rc;
  check(rc != 0 && rc != -1,
        "the killed session did not end normally (xvfb-run status " + std::to_string(rc) + ")");
  std::ifstream in(project, std::ios::binary);
  std::stringstream now;
  now << in.rdbuf();
  check(now.str() == project_bytes, "the project file is untouched by the killed session");
  try {
    const Project a = load_project(autosave);
    check(
        a.layers.size() == 1 &&
            (a.layers[0].rig.handles[0].translation - saved.layers[0].rig.handles[0].translation).norm() > 1,
        "the autosave left by the killed studio loads and holds the moved handle");
  } catch (const Error& e) {
    check(false, std::string("the autosave left by the killed studio loads: ") + e.what());
  }
  size_t stray = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(".crash.autosave.json.tmp-", 0) == 0)
      fs::remove(e.path());  // killed mid-autosave
    else if (name.find("crash") != std::string::npos && name != "crash.anamorph.json" &&
             name != "crash.autosave.json")
      ++stray;
  }
  check(stray == 0, "no other file named after the project is left");
  const auto candidate = studio::recovery_candidate(project);
  check(candidate && *candidate == autosave, "recovery_candidate offers the autosave");
  // Reopened, the studio offers it.
  std::ofstream(dir / "session5.txt") << "open crash.anamorph.json\nexpect-layers 1\nquit\n";
  const SessionRun reopened =
      run_studio(exe, dir, "session5.txt", "the reopened session", "", "--demo-splats 30000 --no-recent");
  check(reopened.rc == 0, "the reopened session exits with 0");
  check(reopened.log.find("an autosave newer than the project exists: " + autosave.string()) !=
            std::string::npos,
        "the reopened studio offers the autosave for recovery");
}

// The field setting: the saved project's edit seen from the layer's view (pane 2) and from 20° beside
// it (pane 3), evaluated on the CPU and then by the GPU shader (the studio's `field` command, as View >
// Field), with a preview so that the interactive path (fewer splats, half size) and its upload count
// are exercised too. On llvmpipe both paths draw the same splats in the same order; the images differ
// only by float rounding (GPU field vs CPU field, quads vs tiles): no channel of any pixel by more
// than 8 levels of 255 (2–3 seen).
template <class RunSession>
void check_field_paths(RunSession& run_session, const fs::path& dir, const Image& before) {
  std::ofstream(dir / "session_field.txt") << R"(# the field on the CPU, then on the GPU
open out.anamorph.json
expect-layers 1
view 20 10
field cpu
wait 1
screenshot pane2 field_cpu2.png
screenshot pane3 field_cpu3.png
field gpu
wait 1
screenshot pane2 field_gpu2.png
screenshot pane3 field_gpu3.png
time-frames 6
expect-uploads 2
field auto
wait 1
quit
)";
  const SessionRun session = run_session("session_field.txt", "the field session", "--preview-splats 10000");
  check(session.rc == 0,
        "the field session (cpu, gpu, time-frames, expect-uploads 2 with a preview) exits with 0");
  if (session.rc != 0) return;
  check(session.log.find("gpu field") != std::string::npos, "time-frames ran on the GPU field");
  for (const char* pane : {"2", "3"}) {
    const Image cpu = read_image(dir / (std::string("field_cpu") + pane + ".png"));
    const Image gpu = read_image(dir / (std::string("field_gpu") + pane + ".png"));
    size_t off = 0, max_diff = 0;
    for (int y = 0; y < cpu.height && gpu.width == cpu.width && gpu.height == cpu.height; ++y)
      for (int x = 0; x < cpu.width; ++x) {
        off += differs(cpu, gpu, x, y, 8);
        for (int c = 0; c < 3; ++c)
          max_diff = std::max<size_t>(max_diff, std::abs(int(cpu.pixel(x, y)[c]) - int(gpu.pixel(x, y)[c])));
      }
    const size_t total = static_cast<size_t>(cpu.width) * cpu.height;
    std::printf("pane %s: GPU field vs CPU field: %zu of %zu px differ by more than 8 levels, largest %zu\n",
                pane, off, total, max_diff);
    check(gpu.width == cpu.width && gpu.height == cpu.height && off == 0 && max_diff <= 8,
          std::string("pane ") + pane +
              ": the GPU field renders as the CPU field (within 8 levels everywhere)");
  }
  size_t shown = 0;
  const Image gpu2 = read_image(dir / "field_gpu2.png");
  for (int y = 0; y < gpu2.height && gpu2.width == before.width; ++y)
    for (int x = 0; x < gpu2.width; ++x) shown += differs(before, gpu2, x, y);
  check(shown > 300,
        "the GPU field shows the edit in the layer pane (" + std::to_string(shown) + " px from the rest)");
}

// A generated scene of two separate parts, for the region tools and "frame this": two balls of radius
// 0.3 (splats on their spheres, σ 0.035, opacity 0.95), red A at (−0.55, 0, 0), blue B at (0.55, 0, 0).
constexpr double kBallRadius = 0.3;
const Eigen::Vector3d kBallA(-0.55, 0, 0), kBallB(0.55, 0, 0);

Model two_balls() {
  Model m;
  const int per = 5000;
  m.splats.resize(2 * per, 0);
  for (int b = 0; b < 2; ++b)
    for (int i = 0; i < per; ++i) {
      const Eigen::Index k = b * per + i;
      // Fibonacci sphere.
      const double y = 1 - 2 * (i + 0.5) / per, r = std::sqrt(1 - y * y), phi = i * 2.399963229728653;
      const Eigen::Vector3d c = b == 0 ? kBallA : kBallB;
      const Eigen::Vector3d p = c + kBallRadius * Eigen::Vector3d(r * std::cos(phi), y, r * std::sin(phi));
      m.splats.positions.row(k) = p.cast<float>().transpose();
      m.splats.log_scales.row(k).setConstant(std::log(0.035f));
      m.splats.rotations.row(k) << 1, 0, 0, 0;
      m.splats.opacity_logits[k] = std::log(0.95f / 0.05f);
      const float red = b == 0 ? 0.45f : -0.4f, blue = b == 0 ? -0.4f : 0.45f;  // colour − 0.5
      m.splats.sh_dc.row(k) << red / kShC0, -0.3f / kShC0, blue / kShC0;
    }
  return m;
}

bool is_red(const Image& im, int x, int y) { return im.pixel(x, y)[0] > im.pixel(x, y)[2] + 60; }
bool is_blue(const Image& im, int x, int y) { return im.pixel(x, y)[2] > im.pixel(x, y)[0] + 60; }
bool is_orange(const Image& im, int x, int y) {
  const uint8_t* p = im.pixel(x, y);
  return p[0] > 220 && p[1] > 100 && p[1] < 180 && p[2] < 60;
}
size_t count_orange(const Image& im) {
  size_t n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) n += is_orange(im, x, y);
  return n;
}
// Centroid of the pixels for which pred holds (and their count).
template <class Pred>
Eigen::Vector2d centroid(const Image& im, Pred pred, size_t* count) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  size_t n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      if (pred(im, x, y)) sum += Eigen::Vector2d(x + 0.5, y + 0.5), ++n;
  *count = n;
  return n ? Eigen::Vector2d(sum / double(n)) : Eigen::Vector2d(-1e9, -1e9);
}

std::string vec(const Eigen::Vector3d& v) {
  char b[96];
  std::snprintf(b, sizeof b, "%.17g %.17g %.17g", v.x(), v.y(), v.z());
  return b;
}
std::string px(const Eigen::Vector2d& v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.2f %.2f", v.x(), v.y());
  return b;
}

// The region tools of pane 1 and "frame this", on the two balls: pick ball A (pane 1's "pick part"),
// add a handle on it and drag it: in the layer pane A moves and every pixel of B stays the same; the
// saved project holds the region; the region's outline is drawn (orange); undo removes the region.
// Then in the free view (30°, 10°): double-clicking ball B makes the orbit target B's surface point
// under the cursor (within the ball's radius of its centre) and shows B at the pane's centre;
// double-clicking the background changes nothing; "frame region" frames ball A (the layer's region);
// "frame all" goes back to the default framing.
template <class RunSession>
void check_regions_and_framing(RunSession& run_session, const fs::path& dir) {
  const Model model = two_balls();
  save_model(dir / "balls.ply", model);
  const OrbitParams fr = frame_model(load_model(dir / "balls.ply"), studio::framing_options(400));
  const Camera layer_cam = make_orbit_camera({0.0, 0.0}, fr);
  const Eigen::Vector2d a_px = layer_cam.project(kBallA), b_layer_px = layer_cam.project(kBallB);
  const Camera free_cam = make_orbit_camera({deg_to_rad(30.0), deg_to_rad(10.0)}, fr);
  const Eigen::Vector2d b_px = free_cam.project(kBallB);
  // Where the double-click at B's centre should land: the ray's entry into B's sphere; the free view
  // then stands at that point's depth, so B's centre (0.3 further along the oblique ray) shows a little
  // beside the pane's centre (parallax).
  const Eigen::Vector3d eye = free_cam.eye(),
                        ray = (free_cam.to_world(free_cam.unproject(b_px, 1.0)) - eye).normalized();
  const double hb = ray.dot(eye - kBallB), hc = (eye - kBallB).squaredNorm() - kBallRadius * kBallRadius;
  const Eigen::Vector3d b_surface = eye + (-hb - std::sqrt(hb * hb - hc)) * ray;
  OrbitParams panned = fr;
  panned.target = b_surface;
  panned.radius = free_cam.to_camera(b_surface).z();
  const Eigen::Vector2d b_expected =
      make_orbit_camera({deg_to_rad(30.0), deg_to_rad(10.0)}, panned).project(kBallB);
  std::ofstream(dir / "session_regions.txt")
      << "# region tools and frame this, on two balls\nopen balls.ply\nview 0 0\nnew-layer balls\n"
      << "width 30 30\nexpect-region none\nscreenshot pane1 reg_plain_rig.png\nscreenshot window "
         "reg_plain_window.png\n"
      // The connected part: the framing checks below expect ball A's whole silhouette (GrabCut's pick
      // is checked on the statue scene).
      << "select connected\npick " << px(a_px) << "\nexpect-region pick\n"
      << "add-handle " << px(a_px) << "\nexpect-handles 1\n"
      << "screenshot pane2 reg_before.png\n"
      << "drag-handle 0 30 -20\n"
      << "screenshot pane2 reg_after.png\nscreenshot pane1 reg_rig.png\nscreenshot window reg_window.png\n"
      << "save regions.anamorph.json\n"
      // undo: the drag, the handle, the region
      << "undo\nundo\nundo\nexpect-region none\nexpect-handles 0\nsave regions_undone.anamorph.json\n"
      << "redo\nexpect-region pick\nclear-region\nexpect-region none\nundo\nexpect-region pick\n"
      << "lasso 10,10 190,10 190,390 10,390\nexpect-region polygon\nquit\n";
  const SessionRun session = run_session("session_regions.txt", "the regions and framing session");
  check(session.rc == 0,
        "the regions session (pick, drag, undo, clear-region, lasso, expect-region) exits with 0");
  if (session.rc != 0) return;
  // The free view on the saved project: frame all, double-click ball B, then the background, frame
  // region, frame all. B_k (width 30°) follows the camera's direction about the layer's target: after
  // the double-click the camera stands elsewhere than the bare orbit view (30°, 10°) about that target.
  const Project saved = load_project(dir / "regions.anamorph.json");
  const DeformationField field = build_field(saved);
  const OrbitView v30{deg_to_rad(30.0), deg_to_rad(10.0)};
  const double w_bare = field.weights(v30).at(0), w_eye = field.weights(FieldView(v30, panned)).at(0);
  std::printf(
      "B_0 at the free camera: %.4f about the layer's target after the double-click, %.4f for the bare "
      "view\n",
      w_eye, w_bare);
  check(std::abs(w_eye - w_bare) > 0.1, "the double-click moves the camera about the layer's target");
  char weights[64], bare[64];
  std::snprintf(weights, sizeof weights, "%.17g", w_eye);
  std::snprintf(bare, sizeof bare, "%.17g", w_bare);
  std::ofstream(dir / "session_framing.txt")
      << "# frame this, frame region, frame all\nopen regions.anamorph.json\nexpect-region pick\n"
      << "view 30 10\nframe-all\nexpect-target " << vec(fr.target) << " 1e-12\n"
      << "expect-weight 0 " << bare << " 1e-9\n"
      << "screenshot pane3 frame_before.png\n"
      << "double-click pane3 " << px(b_px) << "\n"
      << "expect-target " << vec(b_surface) << " 0.06\n"
      << "expect-target " << vec(kBallB) << " " << kBallRadius + 0.06 << "\n"
      << "expect-weight 0 " << weights << " 0.03\n"
      << "screenshot pane3 frame_b.png\nfield gpu\nwait 1\nscreenshot pane3 frame_b_gpu.png\nfield auto\n"
      << "double-click pane3 4 4\n"
      << "expect-target " << vec(b_surface) << " 0.06\n"
      << "screenshot pane3 frame_bg.png\n"
      << "frame-region\nexpect-target " << vec(kBallA) << " 0.05\n"
      << "screenshot pane4 frame_region.png\n"
      << "frame-all\nexpect-target " << vec(fr.target) << " 1e-12\nexpect-weight 0 " << w_bare
      << " 1e-6\nquit\n";
  const SessionRun framing = run_session("session_framing.txt", "the framing session");
  check(framing.rc == 0,
        "the framing session (double-click, frame-region, frame-all, expect-target, expect-weight) exits "
        "with 0");
  if (framing.rc != 0) return;
  // The layer pane: A moved, B's pixels are bit-identical.
  const Image before = read_image(dir / "reg_before.png"), after = read_image(dir / "reg_after.png");
  size_t b_pixels = 0, b_changed = 0, a_changed = 0;
  for (int y = 0; y < before.height; ++y)
    for (int x = 0; x < before.width; ++x) {
      const bool on_b = is_blue(before, x, y) || is_blue(after, x, y);
      const bool ch = differs(before, after, x, y, 0);
      if (on_b) ++b_pixels, b_changed += ch;
      if (x < before.width / 2) a_changed += ch;
    }
  std::printf("layer pane: ball B covers %zu px, %zu of them changed; %zu px changed on A's side\n", b_pixels,
              b_changed, a_changed);
  check(b_pixels > 3000 && b_changed == 0, "every pixel of the other part (ball B) is unchanged");
  check(a_changed > 300, "the picked part (ball A) moved with its handle");
  size_t a_count = 0, a_count_after = 0;
  const Eigen::Vector2d ca = centroid(before, is_red, &a_count),
                        ca2 = centroid(after, is_red, &a_count_after);
  check((ca2 - ca).x() > 3 && (ca2 - ca).y() < -2,
        "ball A's pixels moved the way the handle was dragged (centroid moved by " + px(ca2 - ca) + " px)");
  // The region is drawn: orange in pane 1's overlay and in the window, none before it was set.
  const Image plain = read_image(dir / "reg_plain_rig.png"), rig = read_image(dir / "reg_rig.png"),
              win = read_image(dir / "reg_window.png");
  std::printf("orange px: pane 1 without a region %zu, with it %zu, window %zu\n", count_orange(plain),
              count_orange(rig), count_orange(win));
  check(count_orange(plain) == 0 && count_orange(rig) > 100, "pane 1 draws the region's outline in orange");
  const size_t plain_win = count_orange(read_image(dir / "reg_plain_window.png"));
  check(count_orange(win) > plain_win + 100, "the window shows the region's outline in orange (" +
                                                 std::to_string(plain_win) + " orange px before)");
  // The saved project holds the region (around A only); the undone one has none.
  bool around_a = saved.layers.size() == 1 && saved.layers[0].rig.silhouette.region.kind == "pick" &&
                  !saved.layers[0].rig.silhouette.region.outlines.empty();
  for (const ProjectLayer& l : saved.layers)
    for (const Outline& o : l.rig.silhouette.region.outlines)
      around_a = around_a && o.points.col(0).maxCoeff() < 0.5 * (a_px.x() + b_layer_px.x());
  check(around_a, "the saved project holds the picked region, around ball A only");
  const Project undone = load_project(dir / "regions_undone.anamorph.json");
  check(undone.layers.size() == 1 && undone.layers[0].rig.silhouette.region.empty(),
        "undo removes the region");
  // Frame this: after the double-click ball B is at the pane's centre (it was not before); a
  // double-click on the background changes nothing; frame region centres ball A.
  const Image f0 = read_image(dir / "frame_before.png"), fb = read_image(dir / "frame_b.png"),
              fbg = read_image(dir / "frame_bg.png"), fa = read_image(dir / "frame_region.png");
  const Eigen::Vector2d centre(fb.width / 2.0, fb.height / 2.0);
  size_t n0 = 0, n1 = 0, n2 = 0;
  const Eigen::Vector2d b0 = centroid(f0, is_blue, &n0), b1 = centroid(fb, is_blue, &n1),
                        a2 = centroid(fa, is_red, &n2);
  std::printf(
      "free pane: ball B's centroid %s before the double-click, %s after; A's after frame-region %s\n",
      px(b0).c_str(), px(b1).c_str(), px(a2).c_str());
  check(n0 > 1000 && (b0 - centre).norm() > 40, "before the double-click ball B is off the pane's centre");
  check(n1 > 1000 && (b1 - b_expected).norm() < 4 && is_blue(fb, fb.width / 2, fb.height / 2),
        "after the double-click ball B is at the pane's centre (its centroid within 4 px of " +
            px(b_expected) + ", the centre pixel blue)");
  check(std::abs(static_cast<double>(n1) - static_cast<double>(n0)) < 0.1 * n0,
        "the double-click pans (ball B keeps its size on screen)");
  size_t bg_diff = 0;
  for (int y = 0; y < fb.height && fbg.width == fb.width; ++y)
    for (int x = 0; x < fb.width; ++x) bg_diff += differs(fb, fbg, x, y, 0);
  check(fbg.width == fb.width && bg_diff == 0, "a double-click on the background changes nothing");
  // The GPU field gets the same eye (B_k about the layer's target): the same image within rounding.
  const Image fgpu = read_image(dir / "frame_b_gpu.png");
  size_t gpu_diff = 0;
  for (int y = 0; y < fb.height && fgpu.width == fb.width; ++y)
    for (int x = 0; x < fb.width; ++x) gpu_diff += differs(fb, fgpu, x, y, 8);
  check(fgpu.width == fb.width && gpu_diff == 0,
        "after the double-click the GPU field renders as the CPU field (" + std::to_string(gpu_diff) +
            " px differ by more than 8 levels)");
  check(framing.log.find("frame this: nothing of the model at") != std::string::npos,
        "a double-click on the background says so in the status line");
  // Frame region frames the part as it was rigged: pane 4 (the undeformed model) shows it centred.
  check(n2 > 1000 && (a2 - centre).norm() < 3, "frame region shows the region's part (ball A) at the centre");
}

// A courtyard: a red "statue" (a ball of radius 0.3 at the origin) inside a ring of seven blue pillars
// (radius 0.12, y in [−1, 1]) at distance 2 (every 45°, the one straight behind the statue left out)
// and an eighth at (1.1, 0, −1.6).
Model courtyard() {
  Model m = two_balls();
  const int statue = 5000, rings = 51, around = 12;
  std::vector<Eigen::Vector2d> pillars;
  for (int k = 0; k < 8; ++k)
    if (k != 4) pillars.emplace_back(2 * std::sin(k * M_PI / 4), 2 * std::cos(k * M_PI / 4));
  pillars.emplace_back(1.1, -1.6);
  const int n = statue + static_cast<int>(pillars.size()) * rings * around;
  SplatCloud s;
  s.resize(n, 0);
  for (int i = 0; i < statue; ++i) {  // ball A of two_balls, moved to the origin
    s.positions.row(i) = m.splats.positions.row(i) - kBallA.cast<float>().transpose();
    s.log_scales.row(i) = m.splats.log_scales.row(i);
    s.rotations.row(i) = m.splats.rotations.row(i);
    s.opacity_logits[i] = m.splats.opacity_logits[i];
    s.sh_dc.row(i) = m.splats.sh_dc.row(i);
  }
  Eigen::Index k = statue;
  for (const Eigen::Vector2d& c : pillars)
    for (int j = 0; j < rings; ++j)
      for (int a = 0; a < around; ++a, ++k) {
        const double phi = 2 * M_PI * a / around;
        s.positions.row(k) << static_cast<float>(c.x() + 0.12 * std::cos(phi)), -1.f + 2.f * j / (rings - 1),
            static_cast<float>(c.y() + 0.12 * std::sin(phi));
        s.log_scales.row(k).setConstant(std::log(0.04f));
        s.rotations.row(k) << 1, 0, 0, 0;
        s.opacity_logits[k] = std::log(0.95f / 0.05f);
        s.sh_dc.row(k) << -0.4f / kShC0, -0.3f / kShC0, 0.45f / kShC0;
      }
  Model out;
  out.splats = std::move(s);
  return out;
}

// A layer authored from inside a scene: the free view zoomed until the camera stands inside the
// courtyard (1.5 from the centre, inside the ring of pillars: some behind the camera, one nearer than the
// near plane), "new layer here", pick the statue, drag a handle on it: the statue moves, the pillars in view
// do not; the saved layer keeps that camera (its eye inside the model's bounds).
template <class RunSession>
void check_inside_scene(RunSession& run_session, const fs::path& dir) {
  save_model(dir / "courtyard.ply", courtyard());
  const Model model = load_model(dir / "courtyard.ply");
  const OrbitParams fr = frame_model(model, studio::framing_options(400));
  const double inside_radius = 1.5;
  OrbitParams cam_params = fr;
  cam_params.radius = inside_radius;
  const Camera cam = make_orbit_camera({0.0, 0.0}, cam_params);
  const Eigen::Vector2d statue_px = cam.project(Eigen::Vector3d::Zero());
  char zoom[64];
  std::snprintf(zoom, sizeof zoom, "%.17g", inside_radius / fr.radius);
  std::ofstream(dir / "session_inside.txt")
      << "# a layer from inside the courtyard\nopen courtyard.ply\nview 0 0\nzoom " << zoom << "\n"
      << "new-layer inside\npick " << px(statue_px) << "\nadd-handle " << px(statue_px) << "\n"
      << "screenshot pane2 inside_before.png\ndrag-handle 0 20 10\nscreenshot pane2 inside_after.png\n"
      << "screenshot pane3 inside_free.png\nsave inside.anamorph.json\nquit\n";
  const SessionRun session = run_session("session_inside.txt", "the session inside the scene");
  check(session.rc == 0, "the session that authors a layer from inside the courtyard exits with 0");
  if (session.rc != 0) return;
  const Project p = load_project(dir / "inside.anamorph.json");
  const Bounds b = model.bounds();
  bool inside = p.layers.size() == 1;
  if (inside) {
    const Eigen::Vector3d eye = make_orbit_camera(p.layers[0].rig.view, p.layers[0].rig.camera).eye();
    inside = (eye.cast<float>().array() > b.min.array()).all() &&
             (eye.cast<float>().array() < b.max.array()).all();
    std::printf("the layer's camera: radius %.3f, eye (%s) in the courtyard's bounds [%.2f, %.2f]³\n",
                p.layers[0].rig.camera.radius, vec(eye).c_str(), b.min.minCoeff(), b.max.maxCoeff());
    inside = inside && std::abs(p.layers[0].rig.camera.radius - inside_radius) < 1e-9;
  }
  check(inside, "the layer keeps the camera it was authored with, standing inside the scene's bounds");
  check(p.layers.size() == 1 && p.layers[0].rig.silhouette.region.kind == "pick", "the statue was picked");
  const Image before = read_image(dir / "inside_before.png"), after = read_image(dir / "inside_after.png");
  size_t blue = 0, blue_changed = 0, red_changed = 0;
  for (int y = 0; y < before.height; ++y)
    for (int x = 0; x < before.width; ++x) {
      const bool ch = differs(before, after, x, y, 0);
      if (is_blue(before, x, y) || is_blue(after, x, y)) ++blue, blue_changed += ch;
      if (is_red(before, x, y) || is_red(after, x, y)) red_changed += ch;
    }
  std::printf("inside the courtyard: pillars cover %zu px (%zu changed), %zu px of the statue changed\n",
              blue, blue_changed, red_changed);
  check(blue > 1000 && blue_changed == 0, "the pillars in view are unchanged");
  check(red_changed > 300, "the statue moved");
}

// Pane 1's "pick part" with GrabCut on the statue scene: picking the statue and dragging a handle on it
// moves the statue and leaves every splat of the plinth, the ground and the wall where it was; the
// layer's depth range is the statue's span. Then `select connected`: the old pick takes them too.
// Mirror handle and mirror layer on the demo bunny: the partner sits at the mirror image across the
// model's (auto) line and moves mirrored; the mirrored layer is mirror_layer of the first.
template <class RunSession>
void check_grabcut_and_mirror(RunSession& run_session, const fs::path& dir) {
  const test::StatueScene scene = test::statue_scene();  // tests/support/pick_scenes.h
  const std::vector<test::StatuePart>& part = scene.part;
  Model statue;
  statue.splats = scene.splats;
  save_model(dir / "statue.ply", statue);
  const Model model = load_model(dir / "statue.ply");
  const OrbitView view{0.0, deg_to_rad(-3.0)};
  const Camera cam = make_orbit_camera(view, frame_model(model, studio::framing_options(400)));
  const Eigen::Vector2d centre = cam.project(Eigen::Vector3d(0, 0.5, 0.3)),
                        top = cam.project(Eigen::Vector3d(0, 0.65, 0.26));
  for (const std::string mode : {"grabcut", "connected"}) {
    std::ofstream(dir / ("session_" + mode + ".txt"))
        << "# pick the statue (" << mode << ")\nopen statue.ply\nview 0 -3\nnew-layer statue\nselect " << mode
        << "\npick " << px(centre) << "\nexpect-region pick\nadd-handle " << px(top)
        << "\ndrag-handle 0 10 0\n"
        << "save " << mode << ".anamorph.json\nquit\n";
    const SessionRun session = run_session("session_" + mode + ".txt", "the " + mode + " pick");
    check(session.rc == 0, "the " + mode + " pick session exits with 0");
    if (session.rc != 0) continue;
    const Project p = load_project(dir / (mode + ".anamorph.json"));
    if (p.layers.size() != 1) {
      check(false, mode + ": one layer saved");
      continue;
    }
    const Model moved =
        deform_model(build_field(p), FieldView(p.layers[0].rig.view, p.layers[0].rig.camera), model);
    double d[4] = {0, 0, 0, 0};
    for (size_t i = 0; i < part.size(); ++i) {
      const auto k = static_cast<Eigen::Index>(i);
      d[part[i]] = std::max(
          d[part[i]], (moved.splats.positions.row(k) - model.splats.positions.row(k)).cast<double>().norm());
    }
    std::printf("%s pick: max displacement statue %g plinth %g ground %g wall %g\n", mode.c_str(), d[0], d[1],
                d[2], d[3]);
    check(d[0] > 0.03, mode + ": the picked statue moves");
    if (mode == "grabcut") {
      check(d[1] == 0 && d[2] == 0 && d[3] == 0, "grabcut: the plinth, the ground and the wall do not move");
      check(p.layers[0].depth.use_range && p.layers[0].depth.far > p.layers[0].depth.near,
            "grabcut: the statue's depth span became the layer's depth range");
      check(session.log.find("picked part (GrabCut)") != std::string::npos,
            "grabcut: the status line says so");
    } else {
      check(d[1] + d[3] > 0.01, "connected: the connected silhouette takes the plinth and the wall too");
    }
  }
  // Mirror handle (auto line) and mirror layer (plane x) on the demo bunny's front view.
  std::ofstream(dir / "session_mirror.txt")
      << "# mirror handle, mirror layer\nopen demo\nview 0 10\nnew-layer front\nadd-handle 176 240\n"
      << "add-handle 200 120\nmirror-handle 0\nexpect-handles 3\ndrag-handle 2 12 -6\nmirror-layer 0 x\n"
      << "expect-layers 2\nsave mirror.anamorph.json\nundo\nexpect-layers 1\nselect-layer "
         "0\nundo\nexpect-handles 3\nquit\n";
  const SessionRun session = run_session("session_mirror.txt", "the mirror session");
  check(session.rc == 0, "the mirror handle / mirror layer session exits with 0");
  if (session.rc != 0) return;
  const Project p = load_project(dir / "mirror.anamorph.json");
  if (p.layers.size() != 2 || p.layers[0].rig.handles.size() != 3) {
    check(false, "the mirror session saved 2 layers, the first with 3 handles");
    return;
  }
  const Rig& rig = p.layers[0].rig;
  const RigHandle &a = rig.handles[0], &b = rig.handles[2];
  std::printf("mirror handle: handle 0 at %s moved %s; its partner at %s moved %s\n", px(a.rest).c_str(),
              px(a.translation).c_str(), px(b.rest).c_str(), px(b.translation).c_str());
  // The bunny is left-right symmetric: the automatic line is (nearly) the image's centre column.
  check(std::abs(0.5 * (a.rest.x() + b.rest.x()) - 200) < 3 && std::abs(a.rest.y() - b.rest.y()) < 1.5,
        "the partner sits at the handle's mirror image across the model's symmetry line");
  check(std::abs(b.translation.x() - 12) < 1e-9 && std::abs(b.translation.y() + 6) < 1e-9 &&
            std::abs(a.translation.x() + 12) < 0.3 && std::abs(a.translation.y() + 6) < 0.3,
        "dragging the partner moved the handle mirrored");
  const ProjectLayer want = mirror_layer(
      p.layers[0], parse_mirror_plane("x", studio::load_studio_model("demo", {.demo_splats = 30000})));
  Project one = p, other = p;
  one.layers = {p.layers[1]};
  other.layers = {want};
  check(project_to_json(one) == project_to_json(other), "mirror layer added mirror_layer(layer 0, plane x)");
}

// The region tools and "frame this" on a real capture: donut_fused.ply (45,624 trained Gaussians, a
// ring about 0.21 across in the XY plane) with a generated blue ball (radius 0.06) placed beside it at
// (0.25, 0, 0.04). Pick the donut at one of its opaque splats, drag a handle there: the donut moves, the
// ball's pixels stay the same; double-click the same point in the free view: the orbit target lies on
// the donut and the pane's centre shows the donut. Skipped (with a message) without ../shared/data.
template <class RunSession>
void check_real_capture(RunSession& run_session, const fs::path& dir) {
  const fs::path donut_file = fs::path(ANAMORPH_SHARED_DATA) / "splats" / "donut_fused.ply";
  if (!fs::exists(donut_file)) {
    std::printf("skipped the real-capture session: %s is absent\n", donut_file.string().c_str());
    check(!require_all(), "ANAMORPH_REQUIRE_ALL=1: the real-capture session may not skip here");
    return;
  }
  const Model donut = load_model(donut_file);
  const SplatCloud& d = donut.splats;
  Model scene;
  scene.splats = test::with_blue_ball(d);  // tests/support/pick_scenes.h
  const Eigen::Vector3d ball = test::blue_ball_centre();
  save_model(dir / "donut_scene.ply", scene);
  const OrbitParams fr = frame_model(load_model(dir / "donut_scene.ply"), studio::framing_options(400));
  const Camera cam = make_orbit_camera({0.0, 0.0}, fr);
  // An opaque donut splat on the ring's left side, in front: its pixel is on the donut.
  const Eigen::Index best = test::donut_pick_splat(d);
  if (best < 0) {
    check(false, "the donut has an opaque splat to pick");
    return;
  }
  const Eigen::Vector2d pick_px = cam.project(d.positions.row(best).transpose().cast<double>());
  std::ofstream(dir / "session_donut.txt")
      << "# a real capture: pick the donut, drag it; frame this on it\nopen donut_scene.ply\nview 0 0\n"
      // GrabCut (the default): its part of the donut once meshed with a zero-area triangle for BBW.
      << "new-layer donut\npick " << px(pick_px) << "\nexpect-region pick\nadd-handle " << px(pick_px) << "\n"
      << "screenshot pane2 donut_before.png\ndrag-handle 0 15 -10\nscreenshot pane2 donut_after.png\n"
      << "screenshot pane1 donut_rig.png\nsave donut.anamorph.json\n"
      << "view 20 10\nlayer-view\nscreenshot pane4 donut_unframed.png\ndouble-click pane4 " << px(pick_px)
      << "\nscreenshot pane4 donut_framed.png\n"
      << "double-click pane4 4 4\nquit\n";
  const SessionRun session = run_session("session_donut.txt", "the real-capture session");
  check(session.rc == 0, "the real-capture session (donut_fused.ply beside a ball) exits with 0");
  if (session.rc != 0) return;
  const Image before = read_image(dir / "donut_before.png"), after = read_image(dir / "donut_after.png");
  // The ball's pixels: its disc in the layer's view and 4 px around it (the donut has blue sprinkles).
  const Eigen::Vector2d ball_px = cam.project(ball);
  const double ball_r = test::kBlueBallRadius * cam.fx / cam.to_camera(ball).z() + 4;
  size_t blue = 0, blue_changed = 0, changed = 0;
  for (int y = 0; y < before.height; ++y)
    for (int x = 0; x < before.width; ++x) {
      const bool ch = differs(before, after, x, y, 0);
      changed += ch;
      if ((Eigen::Vector2d(x + 0.5, y + 0.5) - ball_px).norm() < ball_r) ++blue, blue_changed += ch;
    }
  std::printf("real capture: the ball covers %zu px (%zu changed), %zu px changed in all\n", blue,
              blue_changed, changed);
  check(blue > 500 && blue_changed == 0, "real capture: the ball beside the picked donut is unchanged");
  check(changed > 500, "real capture: the picked donut moved");
  const Project p = load_project(dir / "donut.anamorph.json");
  check(p.layers.size() == 1 && p.layers[0].rig.silhouette.region.kind == "pick",
        "real capture: the saved project holds the picked region");
  // "Frame this" on the donut: the target is on the donut, the pane's centre shows it.
  const std::string key = "orbiting about (";
  const size_t at = session.log.find(key);
  Eigen::Vector3d target = Eigen::Vector3d::Constant(1e9);
  if (at != std::string::npos)
    std::sscanf(session.log.c_str() + at + key.size(), "%lf, %lf, %lf", &target.x(), &target.y(),
                &target.z());
  const Bounds b = donut.bounds();
  const bool on_donut = ((target.cast<float>().array() > b.min.array() - 0.01f) &&
                         (target.cast<float>().array() < b.max.array() + 0.01f))
                            .all();
  check(on_donut, "real capture: the double-click's orbit target (" + vec(target) + ") lies on the donut");
  const Image framed = read_image(dir / "donut_framed.png");
  const uint8_t* c = framed.pixel(framed.width / 2, framed.height / 2);
  // The donut's pink (red > 120, not white; the ball and the sprinkles are blue) slid, at the same size.
  auto pink = [](const Image& im, int x, int y) {
    const uint8_t* q = im.pixel(x, y);
    return q[0] > 120 && !(q[0] > 235 && q[1] > 235 && q[2] > 235) && q[0] > q[2];
  };
  size_t n0 = 0, n1 = 0;
  const Eigen::Vector2d c0 = centroid(read_image(dir / "donut_unframed.png"), pink, &n0),
                        c1 = centroid(framed, pink, &n1);
  // The view pans at the picked point's depth: the picked point moves to the centre, the donut's
  // middle (a little further away) a little less.
  OrbitParams panned = fr;
  panned.target = target;
  panned.radius = cam.to_camera(target).z();
  const Eigen::Vector3d middle = b.center().cast<double>();
  const Eigen::Vector2d expected =
      c0 + make_orbit_camera({0.0, 0.0}, panned).project(middle) - cam.project(middle);
  std::printf("real capture: the donut's centroid %s before the double-click, %s after (expected %s)\n",
              px(c0).c_str(), px(c1).c_str(), px(expected).c_str());
  check(n0 > 1000 && (c1 - expected).norm() < 4 && std::abs(double(n1) - double(n0)) < 0.1 * n0,
        "real capture: the double-click pans the picked point to the pane's centre");
  // Covered (the donut is pink with blue sprinkles; the ball lies far to the right of the centre now).
  check(c[0] < 235 || c[1] < 235 || c[2] < 235,
        "real capture: after the double-click the pane's centre shows the donut");
  check(session.log.find("frame this: nothing of the model at (4, 4) in pane 4") != std::string::npos,
        "real capture: a double-click on the background is refused with a message");
}

// The file dialogs' in-window browser, driven as a user would: File > Open lists a folder (folders
// first, files by name, hidden and foreign files left out until asked for), goes into a folder and opens
// the saved project from it; Save as starts there, asks before replacing the project (kept on "no") and
// saves a copy under a new name (completed to .anamorph.json); Bake and Export write beside it; the
// reference image is picked from the folder above. The opened project shows the same layer view as the
// session that made it.
template <class RunSession>
void check_file_browser(RunSession& run_session, const fs::path& dir) {
  const fs::path b = dir / "browser";
  fs::remove_all(b);
  fs::create_directories(b / "projects");
  fs::create_directories(b / "zsub");
  fs::copy_file(dir / "out.anamorph.json", b / "projects" / "head.anamorph.json");
  fs::copy_file(dir / "before.png", b / "ref.png");
  std::ofstream(b / "b.ply") << "ply\n";
  std::ofstream(b / "notes.txt") << "not a model\n";
  std::ofstream(b / ".hidden.ply") << "ply\n";
  const std::string head_bytes = [&] {
    std::ifstream in(b / "projects" / "head.anamorph.json", std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }();
  std::ofstream(dir / "session_browse.txt") << R"(# the file dialogs' browser
screenshot window browse_none.png
browse open
browse-cd browser
expect-browse projects/ zsub/ b.ply
browse-hidden on
expect-browse projects/ zsub/ .hidden.ply b.ply
browse-hidden off
browse-filter 4
expect-browse projects/ zsub/ b.ply notes.txt ref.png
browse-filter 0
screenshot window browse_open.png
browse-cd projects
expect-browse head.anamorph.json
browse-pick head.anamorph.json
expect-layers 1
expect-handles 4
screenshot pane2 browse_opened.png
browse save-as
expect-browse head.anamorph.json
browse-pick head
screenshot window browse_question.png
browse-confirm no
browse-pick copy
browse bake
browse-pick baked
browse export 4
browse-pick frames/
browse reference 0.4
browse-cd ..
expect-browse projects/ zsub/ ref.png
browse-pick ref.png
screenshot window browse_reference.png
browse open
browse-cancel
wait 1
quit
)";
  const SessionRun session = run_session("session_browse.txt", "the file browser session");
  check(session.rc == 0,
        "the browser session (list, hidden, filter, open, save as with the question, bake, export, "
        "reference) exits with 0");
  if (session.rc != 0) return;
  check(session.log.find("opened " + (b / "projects" / "head.anamorph.json").string()) != std::string::npos,
        "File > Open's browser opened the project it was pointed at");
  // The layer view of the project opened through the browser is the one the first session drew.
  const Image made = read_image(dir / "after.png"), opened = read_image(dir / "browse_opened.png");
  size_t off = 0;
  for (int y = 0; y < made.height && opened.width == made.width && opened.height == made.height; ++y)
    for (int x = 0; x < made.width; ++x) off += differs(made, opened, x, y, 2);
  check(opened.width == made.width && off < static_cast<size_t>(made.width * made.height) / 1000,
        "the opened project shows the edited layer as it was made (" + std::to_string(off) + " px differ)");
  std::ifstream in(b / "projects" / "head.anamorph.json", std::ios::binary);
  std::stringstream now;
  now << in.rdbuf();
  check(now.str() == head_bytes, "answering no to \"replace it?\" leaves the project untouched");
  try {
    check(project_to_json(load_project(b / "projects" / "copy.anamorph.json")) ==
              project_to_json(load_project(b / "projects" / "head.anamorph.json")),
          "Save as wrote copy.anamorph.json (the name completed) beside it, equal to the project");
    check(load_model(b / "projects" / "baked.ply").splats.size() == 30000,
          "Bake wrote baked.ply (the suffix completed) in the folder browsed to");
  } catch (const Error& e) {
    check(false, std::string("the browser session's files: ") + e.what());
  }
  bool frames = true;
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", i);
    frames = frames && fs::exists(b / "projects" / "frames" / name);
  }
  check(frames, "Export wrote the 4-frame turntable into the new folder frames/");
  check(session.log.find("reference image " + (b / "ref.png").string() + " (400x400") != std::string::npos,
        "the reference image was picked from the folder above");
  // The dialog is drawn: the window differs where it stands (the middle of the window).
  const Image none = read_image(dir / "browse_none.png"), shown = read_image(dir / "browse_open.png"),
              question = read_image(dir / "browse_question.png");
  size_t drawn = 0, asked = 0;
  for (int y = none.height / 4; y < 3 * none.height / 4 && shown.height == none.height; ++y)
    for (int x = none.width / 4; x < 3 * none.width / 4 && shown.width == none.width; ++x)
      drawn += differs(none, shown, x, y, 8), asked += differs(shown, question, x, y, 8);
  const size_t quarter = static_cast<size_t>(none.width) * none.height / 4;
  check(drawn > quarter / 3, "the Open dialog shows in the window (" + std::to_string(drawn) + " px)");
  check(asked > 500, "the overwrite question shows (" + std::to_string(asked) + " px differ)");
}

// The Shot panel on the saved project: key the free camera at 0 s (20°, 10°) and at 2 s (60°, 5°,
// zoomed in); scrubbing to a key's time puts panes 3 and 4 on that key's camera (the script's
// expect-shot-camera reads pane 3's camera back: exactly the key's) and pane 3 shows what it showed when
// the key was made, with the field live (pane 3 differs from the undeformed pane 4 there); halfway it
// shows neither; undo/redo cover the keys; the keyframe file and nerfstudio camera_path.json it saves
// read back with the keys' cameras; the loaded keyframe file flies pane 3 to the same picture; playing
// the nerfstudio path moves along it.
template <class RunSession>
void check_shot_panel(RunSession& run_session, const fs::path& dir) {
  std::ofstream(dir / "session_shot.txt") << R"(# the Shot panel
open out.anamorph.json
view 20 10
shot-key 0
screenshot pane3 shot_k0.png
view 60 5
zoom 0.8
shot-key 2
screenshot pane3 shot_k1.png
expect-keys 2
shot-time 1
screenshot pane3 shot_mid.png
shot-time 0
expect-shot-camera 0 1e-12
screenshot pane3 shot_t0.png
screenshot pane4 shot_t0_original.png
shot-time 2
expect-shot-camera 1 1e-12
screenshot pane3 shot_t2.png
undo
expect-keys 1
redo
expect-keys 2
shot-save shot.json
shot-save-nerfstudio camera_path.json
shot-delete 0
expect-keys 1
undo
expect-keys 2
shot-delete 0
shot-load shot.json
expect-keys 2
shot-time 2
screenshot pane3 shot_loaded_t2.png
shot-load camera_path.json
expect-keys 49
shot-time 0
shot-play
wait 12
shot-pause
screenshot pane3 shot_played.png
view 30 10
wait 1
quit
)";
  const SessionRun session = run_session("session_shot.txt", "the shot session");
  check(session.rc == 0,
        "the shot session (key, scrub, expect-shot-camera at both keys, undo/redo, save, load, play) exits "
        "with 0");
  if (session.rc != 0) return;
  auto count_diff = [](const Image& a, const Image& b, int tol) {
    size_t n = 0;
    if (a.width != b.width || a.height != b.height) return static_cast<size_t>(a.width) * a.height + 1;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) n += differs(a, b, x, y, tol);
    return n;
  };
  const Image k0 = read_image(dir / "shot_k0.png"), k1 = read_image(dir / "shot_k1.png"),
              mid = read_image(dir / "shot_mid.png"), t0 = read_image(dir / "shot_t0.png"),
              t2 = read_image(dir / "shot_t2.png"), t0_orig = read_image(dir / "shot_t0_original.png");
  const size_t d0 = count_diff(t0, k0, 2), d2 = count_diff(t2, k1, 2), m0 = count_diff(mid, k0, 24),
               m1 = count_diff(mid, k1, 24), live = count_diff(t0, t0_orig, 24);
  std::printf(
      "shot: at 0 s %zu px differ from key 0's picture, at 2 s %zu from key 1's; halfway %zu / %zu "
      "px from them; pane 3 vs pane 4 at 0 s: %zu px\n",
      d0, d2, m0, m1, live);
  check(d0 == 0 && d2 == 0, "scrubbing to a key's time shows pane 3 as it was when the key was made");
  check(m0 > 1000 && m1 > 1000, "halfway between the keys pane 3 shows another camera");
  check(live > 300, "the field is live along the shot (pane 3 deformed, pane 4 not)");
  try {
    const Project p = load_project(dir / "out.anamorph.json");
    // The free view after open is the layer's camera (made at the default framing); zoom 0.8 is 0.8 of
    // that framing's radius.
    OrbitParams near = p.layers.at(0).rig.camera;
    near.radius *= 0.8;
    const Camera want0 = make_orbit_camera({deg_to_rad(20.0), deg_to_rad(10.0)}, p.layers[0].rig.camera),
                 want1 = make_orbit_camera({deg_to_rad(60.0), deg_to_rad(5.0)}, near);
    auto off = [](const Camera& a, const Camera& b) {
      return std::max(
          {(a.eye() - b.eye()).norm(), (a.R - b.R).cwiseAbs().maxCoeff(), std::abs(a.fx - b.fx) / b.fx});
    };
    const CameraPath ours = read_camera_path(dir / "shot.json");
    const bool keys_ok = ours.keys.size() == 2 && ours.keys[0].t == 0 && ours.keys[1].t == 2;
    const double e0 = keys_ok ? off(camera_at(ours.keys[0].pose, 400, 400), want0) : 1,
                 e1 = keys_ok ? off(camera_at(ours.keys[1].pose, 400, 400), want1) : 1;
    std::printf("shot.json: keys' cameras within %.3g and %.3g of the free cameras keyed\n", e0, e1);
    check(keys_ok && e0 < 1e-9 && e1 < 1e-9, "the saved keyframe file holds the two keyed cameras");
    const CameraPath ns = read_camera_path(dir / "camera_path.json");
    const bool ns_ok = detect_camera_path_format(dir / "camera_path.json") == CameraPathFormat::kNerfstudio &&
                       ns.keys.size() == 49;
    const double n0 = ns_ok ? off(camera_at(ns.pose_at(0), 400, 400), want0) : 1,
                 n1 = ns_ok ? off(camera_at(ns.pose_at(2), 400, 400), want1) : 1;
    std::printf("camera_path.json: %zu frames, first and last cameras within %.3g and %.3g\n", ns.keys.size(),
                n0, n1);
    check(ns_ok && n0 < 1e-6 && n1 < 1e-6,
          "the saved nerfstudio camera_path.json reads back with the keys' cameras");
  } catch (const Error& e) {
    check(false, std::string("reading the saved shot: ") + e.what());
  }
  const size_t dl = count_diff(read_image(dir / "shot_loaded_t2.png"), k1, 2);
  check(dl < 200,
        "the loaded keyframe file flies pane 3 to key 1's picture (" + std::to_string(dl) + " px differ)");
  const std::string key = "shot paused at ";
  const size_t at = session.log.find(key);
  const double paused = at == std::string::npos ? -1 : std::atof(session.log.c_str() + at + key.size());
  const size_t moved = count_diff(read_image(dir / "shot_played.png"), t0, 24);
  std::printf("playback paused at %.4f s; pane 3 then differs from 0 s in %zu px\n", paused, moved);
  check(paused > 0.3 && paused < 1.0 && moved > 1000, "play moves the panes along the loaded path");
}

// Polygon area of a rig's silhouette (its outlines, holes subtracted by orientation), px².
double silhouette_area(const Rig& rig) {
  double a = 0;
  for (const Outline& o : rig.silhouette.outlines)
    for (long i = 0, n = o.points.rows(); i < n; ++i) {
      const long j = (i + 1) % n;
      a += o.points(i, 0) * o.points(j, 1) - o.points(j, 0) * o.points(i, 1);
    }
  return std::abs(0.5 * a);
}

// The Timeline on the rigged demo bunny (demo-character): the panes at 1.5 s of turn_and_wave show the
// posed character (pane 4 differs from 0 s; it matches `anamorph render --clip --time` there), "new layer
// here" records the pose, the anchor is set from the layer panel's command (undo, redo), the handle's
// drag is live in the panes, the view sphere's ring is the layer's own view at the authoring time and
// far from it at 0 s; the saved project equals what `anamorph edit --add-layer --clip --time --anchor`
// writes with the same view, size and handles (pose, anchor, view, camera, basis, handles; the
// silhouette within 1%), and the studio's deformed pane matches `anamorph render -p --clip --time`.
int check_character(const fs::path& exe, const fs::path& dir, const fs::path& cli) {
  // Where the left ear's tip and the belly are at 1.5 s, seen from (30°, 10°) at 400×400 (as the CLI test
  // places its handles).
  const Model bun = make_demo_character();
  const double t0 = 1.5;
  const OrbitView v{deg_to_rad(30.0), deg_to_rad(10.0)};
  const Camera cam = make_orbit_camera(v, frame_model(bun, {.width = 400, .height = 400}));
  const TriMesh posed = pose_mesh(bun.meshes[0], bun.character, &bun.character.clips[0], t0);
  auto px_of = [&](const char* feature, double scale) {
    const Eigen::Vector3f p = demo_feature_point(feature).position * static_cast<float>(scale);
    Eigen::Index best = 0;
    (bun.meshes[0].vertices.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&best);
    return cam.project(posed.vertices.row(best).transpose().cast<double>());
  };
  const Eigen::Vector2d ear = px_of("left_ear_tip", 0.97), belly = px_of("belly", 1.0),
                        foot = px_of("left_foot", 1.0);
  char handles[400];
  std::snprintf(handles, sizeof handles, "add-handle %.3f %.3f\nadd-handle %.3f %.3f\nadd-handle %.3f %.3f\n",
                ear.x(), ear.y(), belly.x(), belly.y(), foot.x(), foot.y());
  std::ofstream(dir / "session_character.txt") << "# the timeline on the rigged bunny\n"
                                                  "open demo-character\n"
                                                  "expect-time 0 0\n"
                                                  "view 30 10\n"
                                                  "wait 1\n"
                                                  "screenshot pane4 char_t0.png\n"
                                                  "time 1.5\n"
                                                  "expect-time 1.5 1e-12\n"
                                                  "wait 1\n"
                                                  "screenshot pane4 char_t15.png\n"
                                                  "new-layer ears\n"
                                                  "expect-layers 1\n"
                                                  "expect-layer-pose turn_and_wave 1.5\n"
                                                  "expect-anchor root\n"
                                                  "anchor head\n"
                                                  "expect-anchor head\n"
                                                  "undo\n"
                                                  "expect-anchor root\n"
                                                  "redo\n"
                                                  "expect-anchor head\n"
                                               << handles
                                               << "expect-handles 3\n"
                                                  "drag-handle 0 20 0\n"
                                                  "wait 1\n"
                                                  "screenshot pane3 char_edit_t15.png\n"
                                                  "screenshot window char_window.png\n"
                                                  "expect-anchor-view 30 10 0.01\n"
                                                  "save char.anamorph.json\n"
                                                  "time 0\n"
                                                  "expect-anchor-view 0 0 360\n"
                                                  "wait 1\n"
                                                  "screenshot pane3 char_edit_t0.png\n"
                                                  "fps 10\n"
                                                  "play\n"
                                                  "wait 4\n"
                                                  "pause\n"
                                                  "loop off\n"
                                                  "time 3.95\n"
                                                  "play\n"
                                                  "wait 3\n"
                                                  "expect-time 4 1e-12\n"
                                                  "clip rest\n"
                                                  "wait 1\n"
                                                  "screenshot pane4 char_rest.png\n"
                                                  "quit\n";
  const SessionRun session =
      run_studio(exe, dir, "session_character.txt", "the character session", "demo-character", "--no-recent");
  check(session.rc == 0,
        "the character session (time, new layer, anchor, undo/redo, handles, play, loop) exits with 0");
  if (session.rc != 0) return 1;
  auto count_diff = [](const Image& a, const Image& b, int tol) {
    size_t n = 0;
    if (a.width != b.width || a.height != b.height) return static_cast<size_t>(a.width) * a.height + 1;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) n += differs(a, b, x, y, tol);
    return n;
  };
  auto covered = [](const Image& im, int x, int y) {
    return im.pixel(x, y)[0] < 245 || im.pixel(x, y)[1] < 245;
  };
  auto iou = [&](const Image& a, const Image& b) {
    size_t both = 0, either = 0;
    for (int y = 0; y < a.height && a.height == b.height && a.width == b.width; ++y)
      for (int x = 0; x < a.width; ++x)
        both += covered(a, x, y) && covered(b, x, y), either += covered(a, x, y) || covered(b, x, y);
    return either ? double(both) / double(either) : 0.0;
  };
  try {
    const Image at0 = read_image(dir / "char_t0.png"), at15 = read_image(dir / "char_t15.png"),
                rest = read_image(dir / "char_rest.png");
    // The posed bunny moves: at 1.5 s it has turned 135° and raised its right arm.
    const size_t moved = count_diff(at0, at15, 24);
    std::printf("pane 4 at 1.5 s vs 0 s: %zu px differ; rest pose vs 0 s: %zu px\n", moved,
                count_diff(at0, rest, 24));
    check(moved > 3000, "pane 4 shows the character posed at the timeline's time (1.5 s differs from 0 s)");
    check(count_diff(at0, rest, 24) < 50, "the rest pose is the clip's pose at 0 s (the bind pose)");
    // The CLI: the same layer (view, size, handles, pose, anchor) and renders at 1.5 s.
    {
      std::ofstream h(dir / "ears.json");
      h.precision(17);
      h << "{\"handles\": [{\"at\": [" << ear.x() << ", " << ear.y()
        << "], \"translate\": [20, 0]}, {\"at\": [" << belly.x() << ", " << belly.y() << "]}, {\"at\": ["
        << foot.x() << ", " << foot.y() << "]}]}";
    }
    const std::string c = "cd '" + dir.string() + "' && '" + cli.string() + "' ";
    const int r1 = std::system((c + "new demo-character -o cli.anamorph.json > log_cli.txt 2>&1").c_str());
    const int r2 =
        std::system((c + "edit cli.anamorph.json --add-layer --view 30,10 --size 400x400 --handles "
                         "ears.json --clip turn_and_wave --time 1.5 --anchor head --name ears >> "
                         "log_cli.txt 2>&1")
                        .c_str());
    const int r3 = std::system((c + "render demo-character -p cli.anamorph.json --view 30,10 --size 400x400 "
                                    "--clip turn_and_wave --time 1.5 -o cli_edit_t15.png >> log_cli.txt 2>&1")
                                   .c_str());
    const int r4 = std::system((c + "render demo-character --view 30,10 --size 400x400 --clip turn_and_wave "
                                    "--time 1.5 -o cli_t15.png >> log_cli.txt 2>&1")
                                   .c_str());
    check(r1 == 0 && r2 == 0 && r3 == 0 && r4 == 0,
          "the CLI's new, edit --clip --time --anchor and render run");
    if (r1 || r2 || r3 || r4) {
      std::ifstream l(dir / "log_cli.txt");
      std::stringstream t;
      t << l.rdbuf();
      std::printf("---- CLI log ----\n%s\n", t.str().c_str());
      return 1;
    }
    const Project ours = load_project(dir / "char.anamorph.json"),
                  theirs = load_project(dir / "cli.anamorph.json");
    check(ours.layers.size() == 1 && theirs.layers.size() == 1, "both projects hold one layer");
    if (ours.layers.size() != 1 || theirs.layers.size() != 1) return 1;
    const ProjectLayer &a = ours.layers[0], &b = theirs.layers[0];
    check(ours.model_path == "demo-character" && theirs.model_path == "demo-character",
          "both on demo-character");
    check(a.clip == b.clip && a.clip == "turn_and_wave" && a.time == b.time && a.time == 1.5 &&
              a.anchor == b.anchor && a.anchor == "head",
          "pose (turn_and_wave at 1.5 s) and anchor (head) as the CLI writes them");
    check(a.name == b.name && a.enabled == b.enabled && a.basis.kind == b.basis.kind &&
              a.basis.width_azimuth_deg == b.basis.width_azimuth_deg &&
              a.basis.width_polar_deg == b.basis.width_polar_deg && a.depth.use_range == b.depth.use_range,
          "name, basis and depth as the CLI writes them");
    const OrbitParams &ca = a.rig.camera, &cb = b.rig.camera;
    const double cam_off = std::max(
        {std::abs(a.rig.view.azimuth - b.rig.view.azimuth), std::abs(a.rig.view.polar - b.rig.view.polar),
         (ca.target - cb.target).norm(), std::abs(ca.radius - cb.radius), std::abs(ca.fov_y - cb.fov_y)});
    std::printf("layer view and camera: largest difference %.3g\n", cam_off);
    check(cam_off < 1e-9 && ca.width == cb.width && ca.height == cb.height,
          "the layer's view and camera are the CLI's");
    bool handles_ok = a.rig.handles.size() == 3 && b.rig.handles.size() == 3;
    double handle_off = 0;
    for (size_t k = 0; handles_ok && k < 3; ++k)
      handle_off = std::max({handle_off, (a.rig.handles[k].rest - b.rig.handles[k].rest).norm(),
                             (a.rig.handles[k].translation - b.rig.handles[k].translation).norm()});
    std::printf("handles: largest difference %.3g px\n", handle_off);
    check(handles_ok && handle_off < 1.0, "the handles (rest and the ear's drag) are the CLI's within 1 px");
    const double sa = silhouette_area(a.rig), sb = silhouette_area(b.rig);
    std::printf("silhouette areas: studio %.1f px², CLI %.1f px²\n", sa, sb);
    check(sb > 1000 && std::abs(sa - sb) < 0.01 * sb,
          "the silhouette (rendered on the posed bunny) is the CLI's within 1%");
    // The panes against the CLI's renders at 1.5 s: undeformed (pane 4) and deformed (pane 3 at the layer's
    // view).
    const Image cli_t15 = read_image(dir / "cli_t15.png"), cli_edit = read_image(dir / "cli_edit_t15.png"),
                edit15 = read_image(dir / "char_edit_t15.png"), edit0 = read_image(dir / "char_edit_t0.png");
    const double iou_pose = iou(at15, cli_t15), iou_edit = iou(edit15, cli_edit);
    const size_t live = count_diff(edit15, at15, 24);
    std::printf("silhouette IoU with the CLI at 1.5 s: posed %.4f, deformed %.4f; the edit changes %zu px\n",
                iou_pose, iou_edit, live);
    check(iou_pose > 0.98, "pane 4 at 1.5 s is `anamorph render --clip --time 1.5`'s pose");
    check(iou_edit > 0.98, "pane 3 at 1.5 s is `anamorph render -p --clip --time 1.5`'s deformed character");
    check(live > 100, "the field is live in pane 3 (the ear's drag shows at the authoring time and view)");
    check(count_diff(edit0, at0, 24) < count_diff(edit15, at15, 24),
          "at 0 s the head looks away from where the layer was authored: the edit shows less");
    // The view sphere's ring (printed by expect-anchor-view): the layer's own view at 1.5 s, far from it at 0
    // s.
    const std::string key = "the anchor sees the free camera at ";
    const size_t first = session.log.find(key),
                 second = first == std::string::npos ? first : session.log.find(key, first + 1);
    const double az1 = first == std::string::npos ? 1e9 : std::atof(session.log.c_str() + first + key.size());
    const double az2 =
        second == std::string::npos ? 1e9 : std::atof(session.log.c_str() + second + key.size());
    std::printf("the anchor sees the free camera at azimuth %.3f° at 1.5 s, %.3f° at 0 s\n", az1, az2);
    check(std::abs(az1 - 30) < 0.01 && std::abs(az2) <= 180 &&
              std::abs(wrap_angle(deg_to_rad(az2 - 30))) > deg_to_rad(100),
          "the ring is the layer's view at its authoring time and turns with the head");
    // play, wait 4, pause: the clip advanced on the frames from the one after play to pause's (6 at 10 fps).
    const std::string pkey = "timeline paused at ";
    const size_t at = session.log.find(pkey);
    const double paused = at == std::string::npos ? -1 : std::atof(session.log.c_str() + at + pkey.size());
    std::printf("playback paused at %.4f s\n", paused);
    check(std::abs(paused - 0.6) < 1e-9,
          "play advances one 1/fps frame per UI frame (0.6 s after 6 frames at 10 fps)");
    // A skinned .glb (the CLI's convert of demo-character) opens with its rig: the same pose at 1.5 s.
    const int rc_glb = std::system((c + "convert demo-character bun.glb >> log_cli.txt 2>&1").c_str());
    std::ofstream(dir / "session_glb.txt")
        << "open bun.glb\nexpect-time 0 0\nclip turn_and_wave\nview 30 10\n"
           "time 1.5\nwait 1\nscreenshot pane4 glb_t15.png\nquit\n";
    const int rc_open =
        run_studio(exe, dir, "session_glb.txt", "the bun.glb session", "bun.glb", "--no-recent").rc;
    check(rc_glb == 0 && rc_open == 0, "the studio opens the skinned bun.glb and plays its clip");
    if (rc_glb == 0 && rc_open == 0) {
      const double iou_glb = iou(read_image(dir / "glb_t15.png"), at15);
      std::printf("bun.glb at 1.5 s vs demo-character at 1.5 s: silhouette IoU %.4f\n", iou_glb);
      check(iou_glb > 0.98, "the .glb's character posed at 1.5 s is demo-character's");
    }
  } catch (const Error& e) {
    check(false, std::string("reading the character session's output: ") + e.what());
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 && argc != 4 && !(argc == 5 && std::string(argv[3]) == "--character")) {
    std::fprintf(
        stderr,
        "usage: studio_session_check STUDIO_EXE WORK_DIR [grabcut-mirror | --character ANAMORPH_EXE]\n");
    return 1;
  }
  const std::string only = argc == 4 ? argv[3] : "";  // after the first session, only these checks
  if (std::system("command -v xvfb-run > /dev/null 2>&1") != 0) {
    std::printf("xvfb-run not found: skipped\n");
    return require_all() ? 1 : 77;  // ANAMORPH_REQUIRE_ALL=1 (CI): a skip is a failure
  }
  const fs::path exe = fs::absolute(argv[1]), dir = fs::absolute(argv[2]);
  fs::remove_all(dir);
  fs::create_directories(dir);
  if (argc == 5) return check_character(exe, dir, fs::absolute(argv[4]));
  // Front view of the demo bunny (400×400 rig): handles on the head, the belly, the feet; drag the head.
  const std::string script = R"(# studio GUI test session
open demo
view 0 10
new-layer head
expect-layers 1
add-handle 200 120
add-handle 200 240
add-handle 160 330
add-handle 240 330
expect-handles 4
screenshot pane2 before.png
drag-handle 0 18 -10
screenshot pane2 after.png
screenshot pane1 rig.png
screenshot pane3 free_near.png
screenshot window window.png
reference before.png 0.4
screenshot window window_reference.png
reference off
width 20 20
save out.anamorph.json
view 100 10
wait 1
screenshot pane3 far_deformed.png
screenshot pane4 far_original.png
undo
undo
expect-handles 4
redo
view 10 10
bake baked.ply
turntable turntable/ 4
time-frames 10
expect-uploads 1
quit
)";
  std::ofstream(dir / "session.txt") << script;
  // The sessions on the demo (30,000 splats): run_session(script, name[, more arguments]).
  auto run_session = [&](const std::string& script_file, const std::string& name,
                         const std::string& extra = "") {
    return run_studio(exe, dir, script_file, name, "", "--demo-splats 30000 --no-recent " + extra);
  };
  const SessionRun session = run_session("session.txt", "the scripted session");
  check(session.rc == 0, "the scripted session exits with 0 (rc " + std::to_string(session.rc) + ")");
  if (session.rc != 0) return 1;
  try {
    const Project p = load_project(dir / "out.anamorph.json");
    std::ifstream in(dir / "out.anamorph.json");
    std::stringstream ss;
    ss << in.rdbuf();
    check(project_to_json(p) == ss.str(),
          "the saved project reloads equal (project_to_json of load_project)");
    check(p.layers.size() == 1 && p.layers[0].rig.handles.size() == 4, "1 layer with 4 handles saved");
    if (p.layers.size() != 1 || p.layers[0].rig.handles.size() != 4) return 1;
    const RigHandle& h = p.layers[0].rig.handles[0];
    check((h.translation - Eigen::Vector2d(18, -10)).norm() < 1e-9, "handle 0 saved with its drag (18, -10)");
    check(std::abs(p.layers[0].basis.width_azimuth_deg - 20) < 1e-12, "the width change is saved");
    check(p.model_path == "demo", "the model is the built-in demo");

    const Image before = read_image(dir / "before.png"), after = read_image(dir / "after.png");
    check(before.width == 400 && after.width == 400, "pane 2 screenshots are the 400x400 layer render");
    const Eigen::Vector2d c = h.rest + 0.5 * h.translation;  // between the handle's old and new place
    size_t near_changed = 0, far_changed = 0, far_total = 0, covered = 0;
    for (int y = 0; y < before.height; ++y)
      for (int x = 0; x < before.width; ++x) {
        const double d = (Eigen::Vector2d(x + 0.5, y + 0.5) - c).norm();
        const bool ch = differs(before, after, x, y);
        if (before.pixel(x, y)[0] < 250 || before.pixel(x, y)[1] < 250) ++covered;
        if (d < 40) near_changed += ch;
        if (d > 160) far_total++, far_changed += ch;
      }
    std::printf("covered %zu px, changed near the handle %zu px, changed far from it %zu of %zu px\n",
                covered, near_changed, far_changed, far_total);
    check(covered > 10000, "the bunny is visible in the layer pane");
    check(near_changed > 300, "pixels changed where the handle moved");
    check(far_changed < far_total / 200, "almost nothing changed far from the handle (< 0.5%)");

    const Image fd = read_image(dir / "far_deformed.png"), fo = read_image(dir / "far_original.png");
    size_t diff = 0;
    for (int y = 0; y < fd.height; ++y)
      for (int x = 0; x < fd.width; ++x) diff += differs(fd, fo, x, y, 2);
    check(fd.width == fo.width && diff == 0, "100 degrees away the edit has faded out (pane 3 = pane 4), " +
                                                 std::to_string(diff) + " px differ");
    const Image rig = read_image(dir / "rig.png"), win = read_image(dir / "window.png");
    size_t blue = 0;
    for (int y = 0; y < rig.height; ++y)
      for (int x = 0; x < rig.width; ++x) blue += differs(rig, after, x, y, 40);
    check(blue > 1000, "pane 1 shows the rig overlay over the render");
    check(win.width == 1600 && win.height == 1000, "the window screenshot is 1600x1000");
    const Image wr = read_image(dir / "window_reference.png");
    size_t ref_diff = 0;
    for (int y = 0; y < wr.height && wr.width == win.width && wr.height == win.height; ++y)
      for (int x = 0; x < wr.width; ++x) ref_diff += differs(win, wr, x, y, 8);
    check(ref_diff > 2000,
          "the reference image shows over the layer panes (" + std::to_string(ref_diff) + " px)");
    const Model baked = load_model(dir / "baked.ply");
    check(baked.splats.size() == 30000,
          "bake wrote the deformed demo (" + std::to_string(baked.splats.size()) + " splats)");
    bool frames = true;
    for (int i = 0; i < 4; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%05d.png", i);
      frames = frames && fs::exists(dir / "turntable" / name);
    }
    check(frames && !fs::exists(dir / "turntable" / "frame_00004.png"), "the turntable wrote 4 frames");
    check(session.log.find("time-frames: 10 frames") != std::string::npos, "the timing command reports");
    // expect-uploads 1 passed (else the session's exit code): the four panes and the turntable drew
    // the model from one upload.
    check(session.log.find("expected the model uploaded") == std::string::npos,
          "the panes and the turntable share one upload");
    // A second session: reopen the saved project and edit its layers.
    std::ofstream(dir / "session2.txt") << R"(# reopen and edit layers
open out.anamorph.json
expect-layers 1
expect-handles 4
duplicate-layer 0
move-layer 1 0
rename 0 copy
disable 1
select-layer 0
depth 2 5
maximize pane3
screenshot window maximized.png
restore
delete-layer 1
expect-layers 1
undo
expect-layers 2
save out2.anamorph.json
quit
)";
    check(run_session("session2.txt", "the second session").rc == 0,
          "the second session (reopen, duplicate, move, rename, disable, depth, delete, undo) exits with 0");
    const Project q = load_project(dir / "out2.anamorph.json");
    check(q.layers.size() == 2 && q.layers[0].name == "copy" && q.layers[1].name == "head" &&
              q.layers[0].enabled && !q.layers[1].enabled,
          "layers reordered, renamed and disabled as scripted");
    check(q.layers.size() == 2 && q.layers[0].depth.use_range && q.layers[0].depth.near == 2 &&
              q.layers[0].depth.far == 5 && !q.layers[1].depth.use_range,
          "the depth range is set on the selected layer only");
    check(q.layers.size() == 2 &&
              project_to_json(Project{q.model_path, q.model_checksum, q.blend, {q.layers[1]}}) ==
                  project_to_json(Project{p.model_path, p.model_checksum, p.blend, {[&] {
                                            ProjectLayer l = p.layers[0];
                                            l.enabled = false;
                                            return l;
                                          }()}}),
          "the original layer survived the round trip unchanged (but for being disabled)");
    // A third session: the demo opened with the wrong up axis is turned from the Model menu's command.
    std::ofstream(dir / "session3.txt") << R"(# turn the model (Model > Up axis), undo, redo, save
open demo
view 0 0
wait 1
screenshot pane4 up_plus.png
up -y
wait 1
screenshot pane4 up_minus.png
undo
wait 1
screenshot pane4 up_back.png
redo
save up.anamorph.json
quit
)";
    check(run_session("session3.txt", "the third session").rc == 0,
          "the third session (up -y, undo, redo, save) exits with 0");
    const Image up = read_image(dir / "up_plus.png"), down = read_image(dir / "up_minus.png"),
                back = read_image(dir / "up_back.png");
    // Turned upside down about X, the front silhouette is the vertical mirror of the upright one.
    auto covered_at = [](const Image& im, int x, int y) {
      return im.pixel(x, y)[0] < 250 || im.pixel(x, y)[1] < 250;
    };
    size_t both_mirror = 0, either_mirror = 0, both_plain = 0, either_plain = 0, back_diff = 0;
    for (int y = 0; y < up.height && down.height == up.height && down.width == up.width; ++y)
      for (int x = 0; x < up.width; ++x) {
        const bool a = covered_at(up, x, up.height - 1 - y), b = covered_at(down, x, y),
                   upright = covered_at(up, x, y);
        both_mirror += a && b;
        either_mirror += a || b;
        both_plain += upright && b;
        either_plain += upright || b;
        if (back.width == up.width && back.height == up.height) back_diff += differs(up, back, x, y, 2);
      }
    const double iou_mirror = either_mirror ? double(both_mirror) / either_mirror : 0,
                 iou_plain = either_plain ? double(both_plain) / either_plain : 1;
    std::printf("up -y: silhouette IoU with the mirrored upright one %.3f, with the upright one %.3f\n",
                iou_mirror, iou_plain);
    check(iou_mirror > 0.85 && iou_plain < iou_mirror - 0.1, "up -y turns the model upside down");
    check(back.width == up.width && back_diff == 0,
          "undo turns it back (" + std::to_string(back_diff) + " px differ)");
    check(load_project(dir / "up.anamorph.json").up == UpAxis::kMinusY, "the saved project records up -y");
    if (only == "grabcut-mirror") {
      check_grabcut_and_mirror(run_session, dir);
      return failures == 0 ? 0 : 1;
    }
    check_file_browser(run_session, dir);
    check_shot_panel(run_session, dir);
    check_regions_and_framing(run_session, dir);
    check_inside_scene(run_session, dir);
    check_real_capture(run_session, dir);
    check_field_paths(run_session, dir, before);
    check_grabcut_and_mirror(run_session, dir);
    check_killed_session(exe, dir, p);
  } catch (const Error& e) {
    check(false, std::string("reading the session's output: ") + e.what());
  }
  return failures == 0 ? 0 : 1;
}
