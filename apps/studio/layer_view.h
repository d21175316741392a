// Internal to anamorph-studio (views.cpp, overlays.cpp): the view and camera panes 1 and 2 show.
#pragma once

#include <cstddef>

#include "anamorph/studio/document.h"

namespace anamorph::studio {

// The view and camera of pane 1/2: the selected layer's, or (no layer yet) where a new one would go.
struct LayerView {
  OrbitView view;
  OrbitParams camera;
  const Rig* rig = nullptr;
  size_t layer = 0;
};

// No layer selected: panes 1 and 2 show where a new layer would go (the free camera at rig size,
// `framing`).
LayerView layer_view_of(const Document& doc, const OrbitView& free_view, const OrbitParams& framing);

}  // namespace anamorph::studio
