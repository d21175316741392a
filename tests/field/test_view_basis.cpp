// View basis functions (the VDG key-view triangulation: test_view_triangulation.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "anamorph/core/error.h"
#include "anamorph/field/view_basis.h"

namespace anamorph {
namespace {

TEST(ViewBasis, WidthInDegreesGivesSigma) {
  const double w = deg_to_rad(15.0);
  EXPECT_NEAR(basis_sigma_from_width_deg(15.0), 1.0 / (2 * w * w), 1e-12);
  ViewBasis b;
  // One width away in azimuth: exp(−½).
  EXPECT_NEAR(basis_weight(b, {0, 0}, {deg_to_rad(15.0), 0}), std::exp(-0.5), 1e-12);
  EXPECT_DOUBLE_EQ(basis_weight(b, {0.3, 0.2}, {0.3, 0.2}), 1.0);
}

TEST(ViewBasis, BadWidthsThrow) {
  for (double w : {0.0, -5.0, std::nan(""), double(INFINITY)}) {
    ViewBasis b;
    b.width_azimuth_deg = w;
    EXPECT_THROW(validate_basis(b), InputError) << w;
    EXPECT_THROW(basis_weight(b, {0, 0}, {0, 0}), InputError);
    b = {};
    b.width_polar_deg = w;
    EXPECT_THROW(validate_basis(b), InputError);
  }
}

TEST(ViewBasis, AzimuthIsPeriodic) {
  ViewBasis b;
  const double across = basis_weight(b, {deg_to_rad(179.0), 0}, {deg_to_rad(-179.0), 0});
  const double plain = basis_weight(b, {0, 0}, {deg_to_rad(2.0), 0});
  EXPECT_NEAR(across, plain, 1e-12);
}

TEST(ViewBasis, GeodesicIgnoresAzimuthAtThePole) {
  ViewBasis b;
  b.kind = BasisKind::kGeodesic;
  const double pole = std::numbers::pi / 2;
  EXPECT_NEAR(basis_weight(b, {0.0, pole}, {2.0, pole}), 1.0, 1e-12);
  b.kind = BasisKind::kSeparable;
  EXPECT_LT(basis_weight(b, {0.0, pole}, {2.0, pole}), 1e-6);  // the separable basis cannot
}

}  // namespace
}  // namespace anamorph
