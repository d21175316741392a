// A shot baked into one animated glTF 2.0 binary (shot.glb): the mesh at rest, the camera flying the
// shot, and the view-dependent deformation as a per-frame vertex cache in morph targets, so that any
// glTF player (three.js, Blender's importer, a web page) plays the shot as it was made. Layout and how
// to play it: docs/gltf.md.
//
// Frame i is shown at t_i = i / fps (the shot's own frame numbers: see ShotGlbOptions::first_frame).
// The file holds:
// - node 0 "model": one glTF mesh, one primitive per TriMesh (its attributes as write_meshes writes a
//   .glb: POSITION, NORMAL made unit length, TEXCOORD_0 with v flipped, COLOR_0 in linear RGB, the
//   base-colour material and texture), but every vertex kept in order (none joined), and one morph
//   target per frame: target i holds frame i's displacement from rest (POSITION, and NORMAL where the
//   mesh has normals, between the unit-length rest and frame normals).
//   A target whose vertices mostly stay put is a SPARSE accessor naming only the vertices that moved
//   (all of them where that is smaller); a frame where nothing moves stores no data at all. The
//   targets are named "frame N" (mesh.extras.targetNames, read by three.js and Blender).
// - node 1 "camera": a perspective camera (yfov, aspectRatio, znear, zfar) looking down its local −Z
//   with +Y up, its translation and rotation keyed at every t_i (LINEAR; rotations kept in one
//   hemisphere so that slerp takes the short way).
// - animation 0 "shot": those two channels and the model's "weights" channel, keyed at the same t_i
//   (LINEAR): at t_i target i has weight 1 and every other 0, so between two frame times the shape
//   blends linearly from one frame to the next. (Its output accessor is sparse too: n × n weights,
//   n of them 1.) When the camera's vertical field of view changes over the shot, a fourth channel
//   animates /cameras/0/perspective/yfov through KHR_animation_pointer (an optional extension:
//   players without it keep frame 0's).
// - The static pose (no animation running) is frame 0: the camera node at frame 0's pose and the
//   mesh's default weights selecting target 0.
//
// Coordinates: the meshes and cameras are in Anamorph's working frame (Y up, front +Z, as after
// to_y_up; anamorph/model/up_axis.h), which is glTF's own: they are written as they are. A Camera is
// OpenCV-style (world → camera R, t; x right, y down, z forward); its glTF node has rotation
// Rᵀ·diag(1, −1, −1) and translation eye() = −Rᵀt. Square pixels are assumed (yfov from fy and the
// image height, aspectRatio = (W·fy)/(H·fx)); an off-centre principal point is not representable in
// glTF and is ignored.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/model/mesh.h"

namespace anamorph {

using ShotVertices = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;  // as TriMesh::vertices

// One frame of a shot: the camera and, per rest mesh (same order), the deformed vertex positions and
// normals. normals[k] may be empty (or the whole vector may be): that mesh's normals do not change in
// this frame. A mesh without normals at rest ignores them.
struct ShotGlbFrame {
  Camera camera;
  std::vector<ShotVertices> positions;  // per mesh: #V × 3
  std::vector<ShotVertices> normals;    // per mesh: #V × 3, or empty
};

struct ShotGlbOptions {
  double fps = 24.0;  // frame i at t_i = (first_frame + i) / fps
  // The shot's own number of the first frame added (a range A:B of a longer shot: first_frame = A), so
  // that times and target names ("frame N") are the shot's.
  size_t first_frame = 0;
  // A vertex counts as moved when its position changes at all, or its normal by more than this
  // (per component); smaller normal changes of unmoved vertices are not stored (the field's normal
  // update renormalises, which leaves round-off where nothing moves).
  float normal_tolerance = 1e-6f;
};

// The most frames a shot.glb holds (the weights channel has frames² values, indexed in 32 bits).
constexpr size_t kMaxShotGlbFrames = 65535;

// Builds a shot.glb frame by frame, keeping only what the file will hold (the moved vertices of each
// frame), and writes it atomically on finish(). Throws InputError for a bad rest mesh (no triangles,
// non-finite or inconsistent attributes), a non-positive or non-finite fps, and, in add_frame, a
// frame whose mesh count or vertex counts differ from the rest, non-finite positions or normals, a
// camera whose R is not a rotation (to 1e-6), whose t is not finite, whose focal lengths or image
// size are not positive; naming the frame. finish() throws InputError without frames and IoError when
// the file cannot be written (nothing is left behind).
class ShotGlbWriter {
 public:
  ShotGlbWriter(std::filesystem::path path, std::vector<TriMesh> rest, const ShotGlbOptions& options = {});
  ~ShotGlbWriter();
  ShotGlbWriter(const ShotGlbWriter&) = delete;
  ShotGlbWriter& operator=(const ShotGlbWriter&) = delete;

  // Frame i (in the order added): positions and normals are taken from the deformed meshes
  // (deform_model's output: the same meshes as the rest, vertices and normals moved).
  void add_frame(const Camera& camera, const std::vector<TriMesh>& deformed);
  void add_frame(const ShotGlbFrame& frame);
  size_t frame_count() const;
  void finish();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The whole shot at once: ShotGlbWriter, every frame added, finish().
void write_shot_glb(const std::filesystem::path& path, const std::vector<TriMesh>& rest,
                    const std::vector<ShotGlbFrame>& frames, const ShotGlbOptions& options = {});

}  // namespace anamorph
