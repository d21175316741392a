// Previews: mesh overlay and the warped image.
#include <gtest/gtest.h>

#include "anamorph/core/error.h"
#include "anamorph/rig/preview.h"
#include "rig_test_shapes.h"

using namespace anamorph;

namespace {

// An RGBA "render": a coloured disc on white, with a horizontal colour ramp so shifts are visible.
Image render_like(const Image& mask) {
  Image img(mask.width, mask.height, 4, 255);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (*mask.pixel(x, y) > 0) {
        uint8_t* p = img.pixel(x, y);
        p[0] = static_cast<uint8_t>(x % 256);
        p[1] = static_cast<uint8_t>(y % 256);
        p[2] = 40;
      }
  return img;
}

}  // namespace

TEST(Preview, OverlayDrawsMeshAndHandles) {
  const Image mask = test::ellipse_mask();
  Rig rig = build_rig(mask, {}, OrbitParams{}, {{200, 200}});
  const Image base = render_like(mask);
  const Image rest = draw_rig_overlay(base, rig, false);
  ASSERT_EQ(rest.channels, 4);
  ASSERT_EQ(rest.width, 400);
  const uint8_t* h = rest.pixel(199, 199);  // handle dot (red)
  EXPECT_GT(h[0], 180);
  EXPECT_LT(h[1], 90);
  size_t changed = 0;
  for (size_t i = 0; i < base.data.size(); ++i) changed += base.data[i] != rest.data[i];
  EXPECT_GT(changed, 10000u);  // edges drawn
  rig.handles[0].translation = {30, 0};
  const Image moved = draw_rig_overlay(Image(), rig, true);
  EXPECT_GT(moved.pixel(229, 199)[1], 120);  // moved handle (green)
  EXPECT_THROW(draw_rig_overlay(Image(10, 10, 4), rig, false), InputError);
}

TEST(Preview, WarpImageIdentityAndTranslation) {
  const Image mask = test::ellipse_mask();
  Rig rig = build_rig(mask, {}, OrbitParams{}, {{200, 200}});
  const Image src = render_like(mask);
  const Image same = warp_image(src, rig);
  EXPECT_EQ(same.data, src.data);  // sampling at the pixel centres of an identity map
  // One handle: every weight is 1, φ is a translation by (12, -7).
  rig.handles[0].translation = {12, -7};
  const Image out = warp_image(src, rig);
  int checked = 0;
  for (int y = 20; y < 380; ++y)
    for (int x = 20; x < 380; ++x) {
      if (*mask.pixel(x, y) == 0) continue;
      ASSERT_EQ(std::vector<uint8_t>(out.pixel(x + 12, y - 7), out.pixel(x + 12, y - 7) + 4),
                std::vector<uint8_t>(src.pixel(x, y), src.pixel(x, y) + 4))
          << x << "," << y;
      ++checked;
    }
  EXPECT_GT(checked, 20000);
}
