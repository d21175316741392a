// `anamorph bind CLOUD --to RIGGED -o OUT`: binds a splat cloud to a skinned mesh's skeleton (each splat
// takes the skin weights of the nearest surface point of the mesh; apply/bind_splats.h) and writes the
// bound cloud with the skeleton and clips (a .ply; docs/formats.md, "Bound splats").
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>

#include "anamorph/apply/bind_splats.h"
#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "cli_util.h"
#include "commands.h"

namespace anamorph::cli {

void add_bind_command(CLI::App& app) {
  struct Args {
    std::string cloud, rigged, out;
    int max_influences = 8;
    double max_distance = -1.;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "bind",
      "Bind a splat cloud to a skinned mesh's skeleton: each splat takes the skin weights of the nearest "
      "point of the mesh's surface; the output (.ply) holds the splats, their weights, the skeleton and the "
      "clips, and poses with render/bake/shot --clip --time");
  cmd->add_option("CLOUD", a->cloud, "Splat file (in the rigged mesh's bind pose and frame)")->required();
  cmd->add_option("--to", a->rigged, "Skinned glTF (.glb/.gltf), or demo-character")->required();
  cmd->add_option("-o,--output", a->out, "Output splat file (.ply keeps the skeleton)")->required();
  cmd->add_option("--max-influences", a->max_influences, "Joints per splat, 1 to 8 (default 8)");
  cmd->add_option("--max-distance", a->max_distance,
                  "Farthest a splat may lie from the surface, model units (default: 5% of the mesh's "
                  "bounding-box diagonal); more than half the splats beyond it is an error, some a warning");
  cmd->callback([a] {
    const Model cloud = load_model_arg(a->cloud);
    if (!cloud.has_splats())
      throw InputError("cannot bind '" + a->cloud + "': it holds no splats (a mesh is skinned by its glTF)");
    const Model rigged = load_model_arg(a->rigged);
    SplatBindOptions o;
    o.max_influences = a->max_influences;
    o.max_distance = a->max_distance;
    SplatBindReport rep;
    Model bound;
    try {
      bound = bind_splats_to_skeleton(cloud.splats, rigged, o, &rep);
    } catch (const InputError& e) {
      throw InputError("cannot bind '" + a->cloud + "' to '" + a->rigged + "': " + e.what());
    }
    if (rep.beyond > 0)
      std::fprintf(
          stderr,
          "anamorph: warning: %zu of %zu splats lie farther than %g from the surface of '%s' (farthest: "
          "splat %zu at %g); they take the weights of the nearest point all the same\n",
          rep.beyond, rep.splats, rep.limit, a->rigged.c_str(), rep.farthest, rep.max_distance);
    // A format other than .ply drops the skeleton: save_model_arg's warning says so.
    char summary[160];
    std::snprintf(summary, sizeof summary,
                  "%zu splats bound to %zu joints, %zu clips; distance to the surface: median %g, max %g",
                  bound.splats.size(), bound.character.skeleton.joints.size(), bound.character.clips.size(),
                  rep.median_distance, rep.max_distance);
    write_model_arg(a->out, bound, summary);
  });
}

}  // namespace anamorph::cli
