// Turntable rendering shared by `anamorph turntable` and `anamorph demo`: an orbit of the camera
// around the deformed model, optionally beside the undeformed one, into a video or a folder.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "anamorph/view/deformed_renderer.h"
#include "character_view.h"
#include "cli_util.h"

namespace anamorph::cli {

struct TurntableOptions {
  int frames = 72;
  double polar_deg = 10.0;
  double start_azimuth_deg = 0.0;
  bool side_by_side = false;  // undeformed model on the left, deformed on the right
  int width = 400, height = 400;
  double fov_deg = 50.0;
  std::optional<Eigen::Vector3d> target =
      std::nullopt;                             // orbit target, world; default: framed (model/framing.h)
  std::optional<double> radius = std::nullopt;  // orbit radius, world units; default: framed
  double fps = 24.0;
  FieldPath field = FieldPath::kAuto;  // where the field runs (DeformedRenderer::set_field_path)
  // A skinned character: the clip plays from this time, frame i at start + i / fps, looping (the rest
  // pose: a still character).
  CharacterTime start_time = {};
};

// Writes the turntable of session's model to `out` (.mp4, .gif or a folder ending in '/').
void write_turntable(Gl& gl, const ProjectSession& session, const std::string& out,
                     const TurntableOptions& options);

// Writes the same orbit as a shot.glb (anamorph/io/shot_gltf.h): the camera flying it and the mesh
// model as deformed for each frame's camera, one morph target per frame, in the project's Y-up working
// frame (glTF's own). No GL: the field is evaluated on the CPU. InputError for a model without meshes
// (splats of a mixed model are left out, with a note on stderr).
void write_turntable_glb(const ProjectSession& session, const std::string& out,
                         const TurntableOptions& options);

// Renders views of the deformed model in a grid (row 1: undeformed, row 2: deformed when
// with_original; else one row).
Image contact_sheet(Gl& gl, const ProjectSession& session, const std::vector<OrbitView>& views, int width,
                    int height, double fov_deg, bool with_original);

// Images side by side (same height and channels), left to right.
Image hconcat(const std::vector<Image>& images);
// Images one above the other (same width and channels).
Image vconcat(const std::vector<Image>& images);

}  // namespace anamorph::cli
