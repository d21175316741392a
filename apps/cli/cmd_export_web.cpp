// `anamorph export-web PROJECT -o DIR [--force] [--format spz|ply|sog] [--size WxH] [--path PATH] [--web-dir
// DIR]`: a self-contained web folder in which the project's view-dependent field stays live
// (project/web_export.h).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "anamorph/project/web_export.h"
#include "anamorph/render/field_shader.h"
#include "cli_util.h"
#include "commands.h"

#ifndef ANAMORPH_WEB_DIR
#define ANAMORPH_WEB_DIR ""
#endif

namespace anamorph::cli {

namespace {
struct ExportWebArgs {
  std::string project, out;
  bool force = false;
  std::string format = "spz";
  std::string size = "800x800";
  std::string web_dir;
  std::string path;  // a camera path for the page's play button and scrubber
};

void run_export_web(const ExportWebArgs& a) {
  WebExportOptions o;
  o.force = a.force;
  o.format = a.format == "spz"   ? WebModelFormat::kSpz
             : a.format == "sog" ? WebModelFormat::kSog
                                 : WebModelFormat::kPly;
  std::tie(o.width, o.height) = parse_size(a.size);
  o.camera_path = a.path;
  WebExportInputs in;
  in.project_path = a.project;
  in.field_glsl = field_glsl();
  // The player's runtime: --web-dir, else $ANAMORPH_WEB_DIR, else the source tree's web/ folder.
  const char* env = std::getenv("ANAMORPH_WEB_DIR");
  in.runtime_dir = !a.web_dir.empty() ? a.web_dir : (env && *env ? env : ANAMORPH_WEB_DIR);
  const WebExportResult r = export_web(a.out, in, o);
  std::printf(
      "wrote %s (%zu splats, %zu layer%s, field %zu bytes, %zu files); serve it with `python3 -m http.server "
      "-d %s`\n",
      a.out.c_str(), r.splats, r.layers, r.layers == 1 ? "" : "s", r.field_bytes, r.files.size(),
      a.out.c_str());
}
}  // namespace

void add_export_web_command(CLI::App& app) {
  auto a = std::make_shared<ExportWebArgs>();
  auto* cmd = app.add_subcommand(
      "export-web", "Write a web page (three.js + Spark) in which the project's field stays live");
  cmd->add_option("PROJECT", a->project, "Project file (.anamorph.json)")->required();
  cmd->add_option("-o,--output", a->out, "Output folder (created; must not exist unless --force)")
      ->required();
  cmd->add_flag("--force", a->force, "Replace an earlier export in the output folder");
  cmd->add_option("--format", a->format,
                  "Model format in the export: spz (compact, quantised), ply (full precision) or sog "
                  "(PlayCanvas SOG, quantised)")
      ->capture_default_str()
      ->check(CLI::IsMember({"ply", "spz", "sog"}));
  cmd->add_option("--size", a->size, "The page's canvas WIDTHxHEIGHT, px (the framing `render` uses)")
      ->capture_default_str();
  cmd->add_option("--web-dir", a->web_dir,
                  "The web/ folder with the player and node_modules (default: $ANAMORPH_WEB_DIR, "
                  "else the source tree's)");
  cmd->add_option(
      "--path", a->path,
      "A camera path (our keyframe file, nerfstudio camera_path.json, SuperSplat settings/document, "
      "glTF camera animation): the page gets play/pause and a scrubber along it (docs/shots.md)");
  cmd->callback([a] { run_export_web(*a); });
}

}  // namespace anamorph::cli
