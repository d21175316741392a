// `anamorph convert IN OUT`: between splat formats, or between mesh formats; the output format
// follows OUT's extension. The output is written atomically.
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "anamorph/io/model_io.h"
#include "cli_util.h"
#include "commands.h"

namespace anamorph::cli {

void add_convert_command(CLI::App& app) {
  struct Args {
    std::string in, out;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "convert",
      "Convert a model: splats .ply/.splat/.spz/.ksplat/compressed.ply/.sog/meta.json/.glb/.gltf -> "
      ".ply/.splat/.spz/.sog/meta.json/.glb/.gltf; meshes "
      ".obj/.ply/.off/.gltf/.glb -> .obj/.ply/.off/.gltf/.glb");
  cmd->add_option("IN", a->in, "Input model file, or demo / demo-mesh")->required();
  cmd->add_option("OUT", a->out, "Output file; its extension chooses the format")->required();
  cmd->callback([a] {
    const Model m = load_model_arg(a->in);
    write_model_arg(
        a->out, m,
        std::to_string(m.splats.size()) + " splats, " + std::to_string(m.meshes.size()) + " meshes");
  });
}

}  // namespace anamorph::cli
