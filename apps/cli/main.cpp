// `anamorph`: the whole pipeline from the command line. Errors are reported as one line on stderr
// with a non-zero exit (1: bad input or file, 2: usage).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/version.h"
#include "cli_util.h"
#include "commands.h"

// Only building the app (CLI11) runs outside the try below, and it throws only on a programming error,
// where ending the process is right.
// NOLINTNEXTLINE(bugprone-exception-escape)
int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress on stderr and results on stdout stay in order
  CLI::App app{"anamorph — view-dependent deformation of Gaussian splats and meshes"};
  app.set_version_flag("--version", std::string("anamorph ") + anamorph::kVersion);
  app.require_subcommand(1);
  anamorph::cli::add_info_command(app);
  anamorph::cli::add_convert_command(app);
  anamorph::cli::add_render_command(app);
  anamorph::cli::add_project_commands(app);
  anamorph::cli::add_turntable_command(app);
  anamorph::cli::add_demo_command(app);
  anamorph::cli::add_rig_command(app);
  anamorph::cli::add_warp_command(app);
  anamorph::cli::add_benchmark_command(app);
  anamorph::cli::add_export_web_command(app);
  anamorph::cli::add_shot_command(app);
  anamorph::cli::add_bind_command(app);
  for (CLI::App* cmd : app.get_subcommands([](CLI::App* c) { return c->get_name() != "demo"; }))
    anamorph::cli::add_model_read_options(*cmd);  // every command that reads a model file
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const anamorph::Error& e) {
    std::fprintf(stderr, "anamorph: error: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "anamorph: error: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "anamorph: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
