// Handle scripts: a JSON file that places handles on a rig and sets their transforms (what the CLI's
// `anamorph warp RIG.json --handles SCRIPT.json` applies).
//
// Schema: {"handles": [ENTRY, ...]}, each entry one of (docs/handles.md):
//   point  {"at": [x, y], "translate": [dx, dy], "rotate_deg": a}
//          at: the handle's rest position, px in the rig's image (0 ≤ x ≤ W, 0 ≤ y ≤ H); translate
//          optional, default [0, 0], px; rotate_deg optional, default 0, DEGREES (positive turns +x
//          towards +y: clockwise on screen)
//   bone   {"bone": [[x0, y0], [x1, y1]], "parent": i, "rotate_deg": a, "translate": [dx, dy]}
//          a segment handle rotating about its first point; parent optional: the index in "handles"
//          of an earlier bone entry (its transform then carries this one)
//   cage   {"cage": [[x, y], ...], "moves": [[dx, dy], ...]}: ≥ 3 corners; moves optional (one per
//          corner, default none)
//   cut    {"cut": [[x, y], ...]}: ≥ 2 points, the polyline the rig's mesh is split along
//   A top-level "mirror_line": [[x0, y0], [x1, y1]] (optional; two points of the line, px) and, on a
//   point entry, "mirror_of": i (an earlier point entry, itself not mirrored) make that handle the
//   partner's mirror image about the line: "at" (when not given) the partner's position reflected, the
//   translation reflected, the rotation negated; it has no translate or rotate_deg of its own. The
//   script is expanded when parsed (HandleScript holds plain moves). "mirror_line": "auto" takes the
//   line from the caller (the model's symmetry plane projected into the layer's image, see
//   mirror_line_in_image in anamorph/project/mirror.h; `anamorph edit --add-layer` and Python's
//   add_layer give it).
// Transforms are absolute (they replace a handle's transform, they do not add to it). Unknown keys
// are errors (they are usually typos).
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "anamorph/rig/rig.h"

namespace anamorph {

struct HandleMove {
  Eigen::Vector2d at = Eigen::Vector2d::Zero();         // px
  Eigen::Vector2d translate = Eigen::Vector2d::Zero();  // px
  double rotate_deg = 0.0;                              // degrees
};

struct BoneMove {
  Eigen::Vector2d from = Eigen::Vector2d::Zero();       // px
  Eigen::Vector2d to = Eigen::Vector2d::Zero();         // px
  int parent = -1;                                      // index into HandleScript::bones, −1: none
  Eigen::Vector2d translate = Eigen::Vector2d::Zero();  // px
  double rotate_deg = 0.0;                              // degrees, about `from`
};

struct CageMove {
  std::vector<Eigen::Vector2d> corners;  // px
  std::vector<Eigen::Vector2d> moves;    // px, one per corner
};

struct CutLine {
  std::vector<Eigen::Vector2d> points;  // px
};

struct HandleScript {
  std::vector<HandleMove> handles;  // the point entries, in order
  std::vector<BoneMove> bones;      // the bone entries, in order
  std::vector<CageMove> cages;
  std::vector<CutLine> cuts;
  // The mirror line the script used (two points, px), when it has one.
  bool has_mirror_line = false;
  std::array<Eigen::Vector2d, 2> mirror_line{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  // Handles the script makes (points, bones, cage corners); a cut makes none.
  size_t handle_count() const;
};

// Parses and validates against a width × height image. Throws FormatError (naming `what` and the
// entry) for malformed JSON, a missing "handles" or "at", unknown keys, non-numeric, NaN or infinite
// values, a point outside the image, or two entries within 0.5 px of each other.
// `auto_mirror_line` gives the line of "mirror_line": "auto" (called only then; without it such a
// script is a FormatError; it may throw InputError, e.g. for a plane seen face on).
using MirrorLineSource = std::function<std::array<Eigen::Vector2d, 2>()>;
HandleScript parse_handle_script(const std::string& text, int width, int height,
                                 const std::string& what = "handle script",
                                 const MirrorLineSource& auto_mirror_line = {});
// IoError when the file cannot be read.
HandleScript load_handle_script(const std::filesystem::path& path, int width, int height,
                                const MirrorLineSource& auto_mirror_line = {});

struct ScriptResult {
  std::vector<int> updated;  // indices into rig.handles of the existing handles the script set
  std::vector<int> added;    // indices of the handles it created
};

// Applies a script: an entry within 0.5 px of an existing handle's rest position updates that handle
// (a bone with both ends, a cage with every corner within 0.5 px of an existing one's; a cut equal to
// an existing one is left as it is); the others become new handles, bones, cages and cuts (the mesh
// is rebuilt with them and the weights re-solved, see add_shapes). Throws InputError as add_shapes
// does, and for an existing bone given a new parent.
ScriptResult apply_handle_script(Rig& rig, const HandleScript& script, const BbwOptions& bbw = {});

// The shapes of a script (for build_rig; parents are script bone indices, which are the new rig's)
// and its transforms set on a rig built from them: handles in build_rig's order (points, bones, cage
// corners).
RigShapes script_shapes(const HandleScript& script);
void set_script_transforms(Rig& rig, const HandleScript& script);

}  // namespace anamorph
