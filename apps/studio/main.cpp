// anamorph-studio: open a model or project, author view-dependent layers by dragging handles.
//   anamorph-studio [MODEL|PROJECT] [--script session.txt] [--demo-splats N] [--window WxH] [--field
//   auto|cpu|gpu]
#include <epoxy/gl.h>

#include <CLI/CLI.hpp>
// epoxy first: GLFW must not pull in the system GL header.
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/version.h"
#include "app.h"

namespace {

void on_glfw_error(int code, const char* text) {
  std::fprintf(stderr, "anamorph-studio: GLFW error %d: %s\n", code, text);
}

}  // namespace

// Building the options (CLI11) throws only on a programming error, where ending the process is right;
// the app itself runs inside a try.
// NOLINTNEXTLINE(bugprone-exception-escape)
int main(int argc, char** argv) {
  anamorph::studio::AppOptions o;
  std::string window = "1600x1000";
  CLI::App cli("anamorph-studio: author view-dependent deformations of splats and meshes");
  cli.set_version_flag("--version", std::string("anamorph-studio ") + anamorph::kVersion);
  cli.add_option("MODEL", o.open,
                 "Model file (a skinned .glb/.gltf plays its clips), project (.anamorph.json) or demo / "
                 "demo-mesh / demo-character (default demo)");
  cli.add_option("--script", o.script, "Run a session script (one command per frame), then quit");
  cli.add_option("--demo-splats", o.load.demo_splats, "Gaussians of the built-in demo model")
      ->capture_default_str();
  cli.add_option("--rig-size", o.rig_size, "Image size of new layers, px")
      ->capture_default_str()
      ->check(CLI::Range(64, 2048));
  cli.add_option("--pane-size", o.pane_size, "Render size of the free-view panes, px")
      ->capture_default_str()
      ->check(CLI::Range(64, 2048));
  cli.add_option("--autosave", o.autosave_s, "Autosave interval, seconds")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cli.add_option("--preview-splats", o.preview_splats,
                 "While a handle or the camera moves, draw at most this many splats (0: always all)")
      ->capture_default_str();
  cli.add_option("--preview-downscale", o.preview_downscale,
                 "While a handle or the camera moves (a model above --preview-splats), render the panes at "
                 "1/N of their size (1: full size)")
      ->capture_default_str()
      ->check(CLI::Range(1, 8));
  cli.add_option(
         "--frame-budget", o.frame_budget_ms,
         "Interactive frames slower than this (ms) make the next interaction's preview smaller (0: off)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 10000.0));
  std::string field = "auto";
  cli.add_option("--field", field,
                 "Where the panes evaluate the field: auto (GPU on a hardware GL), cpu or gpu")
      ->capture_default_str();
  const std::map<std::string, anamorph::SplatRasterizer> rasterizers = {
      {"auto", anamorph::SplatRasterizer::kAuto},
      {"quads", anamorph::SplatRasterizer::kQuads},
      {"tiles", anamorph::SplatRasterizer::kTiles}};
  cli.add_option("--rasterizer", o.rasterizer, "Splat rasteriser of the panes: auto, quads or tiles")
      ->transform(CLI::CheckedTransformer(rasterizers, CLI::ignore_case));
  cli.add_option("--window", window, "Window size WxH")->capture_default_str();
  bool no_recent = false;
  cli.add_flag("--no-recent", no_recent, "Do not read or write the recent-files list");
  std::string up = "+y";
  cli.add_option("--up", up,
                 "Up axis of a model opened on its own: +y, -y (scenes from COLMAP poses), +z "
                 "(a project keeps its own)")
      ->capture_default_str();
  CLI11_PARSE(cli, argc, argv);
  try {
    o.load.up = anamorph::parse_up_axis(up);
  } catch (const anamorph::Error& e) {
    std::fprintf(stderr, "anamorph-studio: --up: %s\n", e.what());
    return 1;
  }
  try {
    o.field = anamorph::parse_field_path(field, "--field");
  } catch (const anamorph::Error& e) {
    std::fprintf(stderr, "anamorph-studio: %s\n", e.what());
    return 1;
  }
  o.recent = !no_recent;
  int ww = 1600, wh = 1000;
  if (std::sscanf(window.c_str(), "%dx%d", &ww, &wh) != 2 || ww < 320 || wh < 240) {
    std::fprintf(stderr, "anamorph-studio: --window must be WxH (at least 320x240), got '%s'\n",
                 window.c_str());
    return 1;
  }
  glfwSetErrorCallback(on_glfw_error);
  if (!glfwInit()) {
    std::fprintf(stderr, "anamorph-studio: cannot initialise GLFW (no display? try xvfb-run)\n");
    return 1;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  GLFWwindow* win = glfwCreateWindow(ww, wh, "anamorph-studio", nullptr, nullptr);
  if (!win) {
    std::fprintf(stderr, "anamorph-studio: cannot create an OpenGL 4.5 core window\n");
    glfwTerminate();
    return 1;
  }
  glfwMakeContextCurrent(win);
  glfwSwapInterval(o.script.empty() ? 1 : 0);  // scripts measure frame times: no vsync
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(win, true);
  ImGui_ImplOpenGL3_Init("#version 410");
  int code = 0;
  try {
    anamorph::studio::App app(win, o);
    code = app.run();
  } catch (const anamorph::Error& e) {
    std::fprintf(stderr, "anamorph-studio: %s\n", e.what());
    code = 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "anamorph-studio: unexpected error: %s\n", e.what());
    code = 1;
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(win);
  glfwTerminate();
  return code;
}
