// `anamorph edit --add-turn-layer`: a turn layer (docs/design.md §29) from a part picked or lassoed in
// the new layer's view.
#pragma once

#include <string>

#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "cli_util.h"

namespace CLI {  // NOLINT(readability-identifier-naming): CLI11's namespace, declared here
class App;
}

namespace anamorph::cli {

struct TurnArgs {
  bool add = false;
  std::string pivot = "auto", axis, limit_az = "-180,180", limit_el = "-90,90", falloff = "auto";
  double gain_az = 1.0, gain_el = 1.0;
  bool always_on = true;
};

// Registers --add-turn-layer, --pivot, --axis, --gain-az, --gain-el, --limit-az, --limit-el, --falloff and
// --always-on / --weighted on `edit`.
void add_turn_options(CLI::App& cmd, TurnArgs& args);

// Checks the turn options' values (one-line InputError naming the option), before any render.
void check_turn_args(const TurnArgs& args);

// The turn layer of the part selected in the request's view: req.rig.region.part (the selection mask,
// 1 channel) with req.depth_range (the camera depths of the part; none: all) on the model as the
// session's field deforms it there. Prints what it made. Throws InputError for bad values.
ProjectLayer author_turn_layer_cli(const ProjectSession& session, const LayerRequest& req,
                                   const TurnArgs& args);

}  // namespace anamorph::cli
