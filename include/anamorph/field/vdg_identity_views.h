// Automatic identity key views for the VDG baseline. Rademacher's View-Dependent Geometry (1999) fades an
// edit out through key views that carry no deformation; without any, the blend of the nearest edits
// acts from every view. These are the identity views the VDG mode adds by itself.
//
// The rule: around each key view, kVdgRingViews identity views on an ellipse on the view sphere, reached
// from the key by geodesic angles R_θ = kVdgFadeWidths·w_θ along the azimuth direction and
// R_η = kVdgFadeWidths·w_η along the elevation direction, at 0°, 45°, …, 315° around it (w = the
// layer's basis widths in degrees; the geodesic basis uses w_θ for both; each radius at most 120°).
// With 2.5 widths the VDG weight, falling from 1 at the key to 0 at the ring, and the composition basis
// exp(−s²/2w²) act over the same total angle (∫ = R/2 = 1.25·w against √(π/2)·w ≈ 1.25·w) and fall to
// ½ at nearly the same angle (1.25·w against 1.18·w), so the two modes compare fairly. Farther than about
// 1.1·R from every key view the VDG field is exactly the identity.
// A ring view inside another key view's ellipse is left out, so that neighbouring edits blend into each
// other instead of being cut apart by identity views between them.
#pragma once

#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/field/view_basis.h"

namespace anamorph {

constexpr int kVdgRingViews = 8;
constexpr double kVdgFadeWidths = 2.5;
constexpr double kVdgMaxRingDeg = 120.0;

// keys[i] with bases[i] (same sizes, else InputError; bases validated). Views in (−π, π] × [−π/2, π/2],
// in a deterministic order (key by key, ring position by ring position).
std::vector<OrbitView> vdg_auto_identity_views(const std::vector<OrbitView>& keys,
                                               const std::vector<ViewBasis>& bases);

}  // namespace anamorph
