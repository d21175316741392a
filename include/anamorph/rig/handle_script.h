// Handle scripts: a JSON file that places handles on a rig and sets their transforms (what the CLI's
// `anamorph warp RIG.json --handles SCRIPT.json` applies).
//
// Schema: {"handles": [{"at": [x, y], "translate": [dx, dy], "rotate_deg": a}, ...],
//          "mirror_line": [[x0, y0], [x1, y1]]}    (optional)
//   at          required, the handle's rest position, px in the rig's image (0 ≤ x ≤ W, 0 ≤ y ≤ H)
//   translate   optional, default [0, 0], px
//   rotate_deg  optional, default 0, DEGREES (positive turns +x towards +y: clockwise on screen)
// Mirror partners (symmetric edits within one view): a top-level "mirror_line": [[x0, y0], [x1, y1]]
// (two points of the line, px) and, on a handle, "mirror_of": i (an earlier entry, itself not mirrored)
// make that handle the partner's mirror image about the line: "at" (when not given) the partner's
// position reflected, the translation reflected, the rotation negated; it has no translate or
// rotate_deg of its own. The script is expanded when parsed (HandleScript holds plain moves).
// Transforms are absolute (they replace a handle's transform, they do not add to it). Unknown keys
// are errors (they are usually typos).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "anamorph/rig/rig.h"

namespace anamorph {

struct HandleMove {
  Eigen::Vector2d at = Eigen::Vector2d::Zero();         // px
  Eigen::Vector2d translate = Eigen::Vector2d::Zero();  // px
  double rotate_deg = 0.0;                              // degrees
};

struct HandleScript {
  std::vector<HandleMove> handles;
};

// Parses and validates against a width × height image. Throws FormatError (naming `what` and the
// entry) for malformed JSON, a missing "handles" or "at", unknown keys, non-numeric, NaN or infinite
// values, a point outside the image, or two entries within 0.5 px of each other.
HandleScript parse_handle_script(const std::string& text, int width, int height,
                                 const std::string& what = "handle script");
// IoError when the file cannot be read.
HandleScript load_handle_script(const std::filesystem::path& path, int width, int height);

struct ScriptResult {
  std::vector<int> updated;  // indices into rig.handles of the existing handles the script set
  std::vector<int> added;    // indices of the handles it created
};

// Applies a script: an entry within 0.5 px of an existing handle's rest position updates that handle;
// the others become new handles (the mesh is rebuilt with them inserted as vertices and the weights
// re-solved, see add_handles). Throws InputError as add_handles does.
ScriptResult apply_handle_script(Rig& rig, const HandleScript& script, const BbwOptions& bbw = {});

}  // namespace anamorph
