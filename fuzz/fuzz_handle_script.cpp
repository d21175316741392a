// Fuzz target: handle scripts (parse_handle_script, the parser under load_handle_script), against a
// 640 × 480 image. Whatever it accepts is inside the image, finite, and no two entries closer than
// 0.5 px (what the parser promises).
#include <cmath>
#include <string>

#include "anamorph/rig/handle_script.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_clean("handle_script", [&] {
    const HandleScript script = parse_handle_script(text, 640, 480, "fuzz script");
    for (size_t i = 0; i < script.handles.size(); ++i) {
      const HandleMove& m = script.handles[i];
      if (!m.at.allFinite() || !m.translate.allFinite() || !std::isfinite(m.rotate_deg))
        fuzz::fail("handle_script", "a non-finite value was accepted");
      if (m.at.x() < 0 || m.at.x() > 640 || m.at.y() < 0 || m.at.y() > 480)
        fuzz::fail("handle_script", "a point outside the image was accepted");
      for (size_t j = 0; j < i; ++j)
        if ((script.handles[j].at - m.at).norm() < 0.5)
          fuzz::fail("handle_script", "two entries within 0.5 px");
    }
  });
  return 0;
}
