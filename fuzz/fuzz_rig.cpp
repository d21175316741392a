// Fuzz target: rig files (rig_from_json, the parser under load_rig). An accepted rig must write and
// parse back to the same JSON (the format promises bit-identical values), and a RigWarp built from it
// must map points to finite positions (or refuse the rig with InputError).
#include <cmath>
#include <string>

#include "anamorph/rig/rig_io.h"
#include "anamorph/rig/rig_warp.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_clean("rig", [&] {
    std::string model;
    const Rig rig = rig_from_json(text, "fuzz rig", &model);
    const std::string json = rig_to_json(rig, model);
    if (rig_to_json(rig_from_json(json, "fuzz rig (rewritten)"), model) != json)
      fuzz::fail("rig", "write + parse does not give back the same rig");
    const RigWarp warp(rig);
    const double w = rig.camera.width, h = rig.camera.height;
    for (const Eigen::Vector2d& q : {Eigen::Vector2d(0.5 * w, 0.5 * h), Eigen::Vector2d(0.25 * w, 0.75 * h),
                                     Eigen::Vector2d(-10.0, -10.0)}) {
      Eigen::Matrix2d jac;
      const Eigen::Vector2d p = warp.map(q, &jac);
      if (!p.allFinite() || !jac.allFinite()) fuzz::fail("rig", "the warp of an accepted rig is not finite");
    }
  });
  return 0;
}
