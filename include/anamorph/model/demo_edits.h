// The bundled edits of `anamorph demo`, on the demo model's feature points (model/demo_model.h): huge
// ears seen from the front, a long nose seen from the side, a waving arm seen from three-quarters
// back. One table for the demo command and for the tests that check the demo's field.
#pragma once

#include <string>
#include <vector>

namespace anamorph {

// A handle on the feature point `feature` (demo_feature_point), translated by (dx, dy) px of a 400×400
// view of the default framing; (0, 0) pins a part that must stay.
struct DemoHandleEdit {
  std::string feature;
  double dx = 0.0, dy = 0.0;
};

// A layer at a key view (degrees) with its basis width (degrees, both directions) and its handles.
struct DemoEdit {
  std::string name;
  double azimuth_deg = 0.0, polar_deg = 0.0, width_deg = 20.0;
  std::vector<DemoHandleEdit> handles;
};

const std::vector<DemoEdit>& demo_edits();

}  // namespace anamorph
