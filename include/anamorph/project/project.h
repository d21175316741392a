// Project files (`NAME.anamorph.json`): a model reference and the stack of view-dependent layers
// authored on it. Versioned, written atomically, validated on load.
//
// Schema (version 3; a file is written with the lowest version that holds what it uses: 1 byte for byte
// as before, 2 with a pose or anchor, 3 with a turn layer, so that older readers keep reading it):
//   {"format": "anamorph-project", "version": 1 | 2 | 3,
//    "model": {"path": "bun.ply", "checksum": "fnv1a64:0123456789abcdef", "up": "-y"},  path relative to
//             the project file's folder, or a built-in name ("demo", "demo-mesh"); "up": the file's up
//             axis (+y when absent, -y, +z; anamorph/model/up_axis.h)
//    "blend": "composition" | "vdg",
//    "vdg": {"auto_identity_views": true,                           optional, written only when not
//            "identity_views": [{"azimuth_deg": 90, "polar_deg": 0}]},  the default (auto on, none set)
//    "layers": [{"name": "...", "enabled": true,
//                "basis": {"kind": "separable" | "geodesic", "width_azimuth_deg": 15, "width_polar_deg": 15},
//                "depth": {"use_range": false, "near": 0, "far": 0, "falloff": 0.05},
//                "rig": { ...the rig's own JSON (anamorph/rig/rig_io.h)... },
//                "pose": {"clip": "walk", "time": 0.5},   version 2, optional: authored at that time of that
//                                                          clip of the model's character (absent: rest pose)
//                "anchor": "head",                         version 2, optional: the anchor joint (absent:
//                                                          root)
//                "turn": {"view": {"azimuth_rad": a, "polar_rad": p},  (instead of "rig")
//                         "camera": {"target": [x, y, z], "radius": r, "fov_y_rad": f, "width": w,
//                                    "height": h},
//                         "pivot": [x, y, z], "axis": [x, y, z] (optional), "gain_azimuth": 1,
//                         "gain_elevation": 1, "limit_azimuth_rad": [-3.14, 3.14],
//                         "limit_elevation_rad": [-1.57, 1.57], "box": {"centre": [x, y, z],
//                         "frame": [9 numbers, row major, world → box], "half": [hx, hy, hz]},
//                         "falloff": 0.1, "always_on": true}}]}
//                  version 3, optional: a turn layer (docs/design.md §29), with no "rig"; in memory its
//                  rig holds the view and camera only
//   (docs/design.md §23: the field on a moving character)
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/apply/character_field.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/field/lift.h"
#include "anamorph/field/view_basis.h"
#include "anamorph/io/builtin_models.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/model.h"
#include "anamorph/model/up_axis.h"
#include "anamorph/rig/rig.h"

namespace anamorph {

constexpr int kProjectVersion = 3;

struct ProjectLayer {
  std::string name;
  bool enabled = true;
  ViewBasis basis;   // angular widths in degrees
  LayerDepth depth;  // optional depth range (camera z of the rig's view, world units)
  Rig rig;           // the 2D rig; its view and orbit camera are the layer's
  // On a skinned character (docs/design.md §23): the clip and time the layer was authored at (clip ""
  // = the rest pose, time then 0) and the joint its view is measured from ("" = the skeleton's root).
  std::string clip;
  double time = 0.0;
  std::string anchor;
  bool on_character() const { return !clip.empty() || !anchor.empty(); }
  // A turn layer (docs/design.md §29): the part turns toward the camera; the rig is unused but for its
  // view and camera, `depth` is unused.
  std::optional<TurnLayer> turn;
};

// The VDG mode's identity key views (anamorph/field/deformation_field.h): the automatic ring around each
// key view, and views set by the user (azimuth and polar angle in degrees, polar in [−90, 90]).
struct ProjectVdg {
  bool auto_identity_views = true;
  std::vector<Eigen::Vector2d> identity_views_deg;  // (azimuth, polar)
  bool is_default() const { return auto_identity_views && identity_views_deg.empty(); }
};

struct Project {
  std::string model_path;      // as stored: relative to the project's folder, absolute, or built-in
  std::string model_checksum;  // "fnv1a64:<16 hex>" of the model file's bytes; "" for built-in models
  BlendMode blend = BlendMode::kComposition;
  std::vector<ProjectLayer> layers;
  UpAxis up = UpAxis::kPlusY;  // the model file's up axis: turned to Y-up on load, back on bake
  ProjectVdg vdg = {};         // used in VDG mode only (last: positional initialisers stay valid)
};

// The version a project needs: 3 with a turn layer, 2 when a layer has a pose or an anchor (older readers
// would ignore them and misplace the layer), else 1.
int project_version_needed(const Project& project);

// FNV-1a 64 of a file's bytes as "fnv1a64:<16 lowercase hex digits>". Throws IoError.
std::string file_checksum(const std::filesystem::path& path);

// Starts a project for a model: stores its path relative to the project's folder and its checksum.
// Built-in model names are stored as they are. Throws IoError when the model file does not exist.
Project new_project(const std::string& model, const std::filesystem::path& project_path);

// The model's path to open: built-in names unchanged, relative paths resolved against the project's
// folder.
std::string resolve_model_path(const Project& project, const std::filesystem::path& project_path);

// Whether the model file still has the checksum recorded in the project (true for built-in models).
bool model_matches_checksum(const Project& project, const std::filesystem::path& project_path);

std::string project_to_json(const Project& project);
// Throws FormatError naming `what` for malformed JSON, another format, a newer version ("written by a
// newer Anamorph"), missing or wrong-typed fields, invalid layers (basis widths, depth, rig).
Project project_from_json(const std::string& text, const std::string& what = "project");

void save_project(const std::filesystem::path& path, const Project& project);  // atomic
Project load_project(const std::filesystem::path& path);

// The field of the project's enabled and disabled layers (disabled ones kept, switched off), each
// layer's warp a RigWarp of its rig; the project's blend mode and VDG identity views.
DeformationField build_field(const Project& project, const FieldOptions& options = {});
// Gives a field the project's VDG identity views (the automatic switch and the views set), for fields
// built layer by layer elsewhere (the studio).
void apply_vdg_settings(const Project& project, DeformationField& field);
// The project's set identity views as orbit views (radians). Throws InputError for a polar angle
// outside [−90°, 90°] or a non-finite angle.
std::vector<OrbitView> vdg_identity_views(const ProjectVdg& vdg);
// One layer as the field sees it; its warp is `warp` when given (a caller that keeps its own, e.g. to
// re-pose it), a new RigWarp of the layer's rig otherwise.
FieldLayer field_layer(const ProjectLayer& layer, std::shared_ptr<const Warp2D> warp = nullptr);

// The layers' places on the model's character (anamorph/apply/character_field.h): clip and anchor names
// resolved against `character`. InputError naming the layer for a clip or joint the character lacks
// (listing those it has), or a pose or anchor on a model without a skeleton.
std::vector<LayerBinding> layer_bindings(const Project& project, const Character& character);
// The project's field on the model's character: build_field + layer_bindings.
CharacterField build_character_field(const Project& project, const Character& character,
                                     const FieldOptions& options = {});

}  // namespace anamorph
