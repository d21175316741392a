// Depth ordering of splats for back-to-front blending: a parallel LSD radix sort on 32-bit keys
// (TBB). No GL here; the renderer calls it every frame on the splats that survive culling.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace anamorph {

// A 32-bit key whose unsigned order is the order of the float (−0 and +0 map next to each other,
// NaNs land beyond ±infinity). Used to radix-sort depths.
uint32_t float_order_key(float f);

// Reorders `ids` so that their depths decrease (farthest first, the order of back-to-front blending);
// depths[k] is the depth of ids[k] on entry. Equal depths keep their input order (stable).
// depths and ids must have the same size (else InputError). `depths` is left unchanged.
void sort_by_depth(std::span<const float> depths, std::span<uint32_t> ids);

// The same, keeping its scratch buffers between calls (one per renderer: no allocation per frame).
class DepthSorter {
 public:
  void sort(std::span<const float> depths, std::span<uint32_t> ids);

 private:
  std::vector<uint64_t> items_, scratch_;
};

// Sorts (key << 32 | value) items by their upper 32 bits, ascending, stable; 8-bit digits, passes
// whose digit is the same for every item are skipped. `scratch` is resized to items.size().
void radix_sort_by_high_key(std::vector<uint64_t>& items, std::vector<uint64_t>& scratch);

}  // namespace anamorph
