// Bad values inside valid splat files: what counts as bad, the one rule per kind, and the pass that
// finds and repairs them. Every reader runs it once on the decoded cloud (read_splats), so that no NaN
// or infinity reaches the field, the renderer or a baked file; SplatReadOptions::keep_invalid keeps
// the values as stored instead (for bit-exact round trips), still counting them.
//
// Kinds, each counted per splat (a splat with two kinds counts in both), and their rules:
//   position   a coordinate NaN, ±inf or |x| > kMaxSplatCoordinate                      → splat dropped
//   scale      a log scale NaN, +inf or > kMaxSplatLogScale                              → splat dropped
//   opacity    the opacity logit NaN or ±inf                                             → splat dropped
//   tiny scale a log scale < kMinSplatLogScale (−inf: a zero scale)                      → raised to it
//   rotation   w² + x² + y² + z² not a normal float (0, subnormal, NaN, overflow)       → identity (1,0,0,0)
//   sh         an SH coefficient (DC or higher order) NaN or ±inf                        → that coefficient 0
//   normal     a normal component NaN or ±inf                                            → normal (0,0,0)
// Why: a splat without a place, an extent or a visibility has no defined contribution, so it goes;
// a zero axis is a flat splat, kept flat; a rotation, a colour term or a normal that is not a number
// loses only itself (identity, the neutral 0 — no contribution from that basis function — and the
// files' "no normal"), so the splat's sound geometry stays instead of leaving a hole.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "anamorph/model/splat_cloud.h"

namespace anamorph {

// |coordinate| beyond this is absurd: squared distances (|p|², bounds diagonals) must stay finite in float.
constexpr float kMaxSplatCoordinate = 1e18f;
// log σ beyond this (σ > 4.85·10⁸ world units, larger than any scene in any unit) is absurd, and keeps
// σ² = e^(2 log σ) and JΣJᵀ far from float overflow.
constexpr float kMaxSplatLogScale = 20.f;
// log σ below this (σ < 4.2·10⁻¹⁸) is a zero axis; σ² stays a normal float (no denormals, no −inf).
constexpr float kMinSplatLogScale = -40.f;

enum class SplatDefect { kPosition, kScale, kOpacity, kTinyScale, kRotation, kSh, kNormal };
constexpr size_t kSplatDefectKinds = 7;

struct SplatDefects {
  std::array<size_t, kSplatDefectKinds> count{};  // splats with each kind
  std::array<size_t, kSplatDefectKinds> first{};  // index of the first such splat (valid when count > 0)
  size_t dropped = 0;     // splats with a position, scale or opacity defect (each once)
  bool repaired = false;  // the rules were applied (false: found only, or kept as stored)

  size_t of(SplatDefect d) const { return count[static_cast<size_t>(d)]; }
  bool any() const;
};

// "non-finite or absurd position", ... and "dropped", "raised to e^-40", ... (for messages and `info`).
const char* splat_defect_name(SplatDefect d);
const char* splat_defect_rule(SplatDefect d);

// Finds the bad values of a cloud without changing it. Every per-splat array must have size() rows.
SplatDefects find_splat_defects(const SplatCloud& cloud);
// Finds them and applies the rules above (dropped splats are removed from every array, extras included,
// the others keep their order). Returns what was found, with repaired = true.
SplatDefects repair_splat_defects(SplatCloud& cloud);

// One line per kind found, e.g. "2 splats with a non-finite or absurd position (first: splat 3):
// dropped", plus the total dropped when several drop kinds met; "kept as stored" when !repaired.
std::vector<std::string> describe_splat_defects(const SplatDefects& defects);

}  // namespace anamorph
