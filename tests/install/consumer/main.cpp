// A program that uses the installed Anamorph library as an outside project would: it writes a small
// splat model, loads it back by file name, lifts a 2D bump authored at one view into a deformation
// field and checks that the field moves the model where and only where it should.
// Usage: anamorph_consumer WORK_DIR. Prints one line per check; exits non-zero on the first failure.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <memory>

#include "anamorph/apply/apply_splats.h"
#include "anamorph/core/camera.h"
#include "anamorph/field/analytic_warps.h"
#include "anamorph/field/deformation_field.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/version.h"

namespace {

bool check(bool ok, const char* what, double value) {
  std::printf("%s %s (%g)\n", ok ? "ok:  " : "FAIL:", what, value);
  return ok;
}

int run(const std::filesystem::path& dir) {
  using namespace anamorph;
  if (!check(std::strcmp(kVersion, PACKAGE_VERSION) == 0, "version.h agrees with anamorphConfigVersion.cmake",
             0.0))
    return 1;
  const std::filesystem::path file = dir / "bun.ply";
  write_splats_ply(file, make_demo_splats({.splat_count = 2000, .sh_degree = 1}));
  const Model model = load_model(file);
  if (!check(model.splats.size() == 2000, "the PLY reads back with all its splats", model.splats.size()))
    return 1;

  // A bump that drags the model's centre 40 px to the right in the front view's image.
  OrbitParams orbit;
  orbit.target = model.bounds().center().cast<double>();
  orbit.radius = 3.0;
  FieldLayer layer;
  layer.name = "bump";
  layer.view = {0.0, 0.0};
  layer.camera = make_orbit_camera(layer.view, orbit);
  const Eigen::Vector2d centre_px = layer.camera.project(orbit.target);
  const Eigen::Vector2d drag_px(40.0, 0.0);
  layer.warp = std::make_shared<BumpWarp>(centre_px, 60.0, drag_px);
  DeformationField field;
  field.add_layer(layer);

  // At the key view the centre lands where the 2D warp sends it (the lift keeps depth).
  const Eigen::Vector3d moved = field.evaluate_point(orbit.target, layer.view, nullptr);
  const double err_px = (layer.camera.project(moved) - (centre_px + drag_px)).norm();
  bool ok = check(err_px < 0.5, "at the key view the centre moves with the 2D bump, px error", err_px);

  // Seen from behind, the layer's basis has faded out: the splats do not move.
  const OrbitView behind{deg_to_rad(180.0), 0.0};
  const SplatCloud back = deform_splats(field, behind, model.splats);
  const double still = (back.positions - model.splats.positions).cwiseAbs().maxCoeff();
  ok &= check(still < 1e-6, "from behind the model is left as it is, max |dx|", still);

  // At the key view some splats move by a good part of the drag, in world units.
  const SplatCloud front = deform_splats(field, layer.view, model.splats);
  const double most = (front.positions - model.splats.positions).rowwise().norm().maxCoeff();
  const double px_per_world = layer.camera.fy / orbit.radius;
  ok &= check(most > 0.5 * drag_px.norm() / px_per_world, "at the key view splats move, max |dx|", most);
  ok &= check(std::isfinite(front.positions.sum()), "deformed positions are finite", front.positions.sum());
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: anamorph_consumer WORK_DIR\n");
    return 2;
  }
  try {
    return run(argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "anamorph_consumer: %s\n", e.what());
    return 1;
  }
}
