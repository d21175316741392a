// The bundled edits of `anamorph demo`.
#include "anamorph/model/demo_edits.h"

namespace anamorph {

const std::vector<DemoEdit>& demo_edits() {
  static const std::vector<DemoEdit> edits = {
      {"big ears (front)",
       0,
       10,
       20,
       {{"left_ear_tip", 40, -30},
        {"right_ear_tip", -40, -30},
        {"belly", 0, 0},
        {"left_foot", 0, 0},
        {"right_foot", 0, 0},
        {"chin", 0, 0}}},
      {"long nose (side)",
       90,
       5,
       20,
       {{"nose_tip", -45, 4}, {"head_top", 0, 0}, {"belly", 0, 0}, {"tail", 0, 0}, {"left_foot", 0, 0}}},
      {"waving arm (3/4 back)",
       -135,
       15,
       25,
       {{"right_hand", -15, -85},
        {"head_top", 0, 0},
        {"belly", 0, 0},
        {"right_foot", 0, 0},
        {"left_foot", 0, 0}}},
  };
  return edits;
}

}  // namespace anamorph
