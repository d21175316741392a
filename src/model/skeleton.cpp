// Look-ups on skeletons, clips and characters.
#include "anamorph/model/skeleton.h"

#include <algorithm>

namespace anamorph {

int Skeleton::find(std::string_view name) const {
  for (size_t j = 0; j < joints.size(); ++j)
    if (joints[j].name == name) return static_cast<int>(j);
  return -1;
}

double Clip::duration() const {
  double d = 0.0;
  for (const auto& c : channels)
    if (!c.times.empty()) d = std::max(d, c.times.back());
  return d;
}

int Character::find_clip(std::string_view name) const {
  for (size_t i = 0; i < clips.size(); ++i)
    if (clips[i].name == name) return static_cast<int>(i);
  return -1;
}

}  // namespace anamorph
