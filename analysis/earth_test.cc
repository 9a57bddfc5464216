#include "gyrocal/analysis/earth.h"

#include <gtest/gtest.h>

#include <cmath>

namespace gyrocal::analysis {
namespace {

// The check values of docs/validation.md §6.1 are given to 8 decimals (rounded), so
// the formula must reproduce them within half a unit of the last digit.
constexpr double kCheckValueRounding = 0.5e-8;

TEST(EarthTest, NormalGravityCheckValues) {
  EXPECT_NEAR(NormalGravityMps2(0, 0), 9.78032534, kCheckValueRounding);
  EXPECT_NEAR(NormalGravityMps2(45, 0), 9.80619777, kCheckValueRounding);
  EXPECT_NEAR(NormalGravityMps2(90, 0), 9.83218494, kCheckValueRounding);
  EXPECT_NEAR(NormalGravityMps2(45, 100), 9.80588922, kCheckValueRounding);
  EXPECT_DOUBLE_EQ(NormalGravityMps2(-30, 50), NormalGravityMps2(30, 50));  // symmetric
}

// The linear free-air gradient 3.086e-6 s⁻² agrees with the series to a few µg below 1 km
// (docs/validation.md §6.1): at 1000 m the quadratic term is 3h²/a²·γ ≈ 7e-7 m/s² and the latitude
// dependence of the gradient ≈ 2e-9·h, so 5e-6 m/s² bounds both.
TEST(EarthTest, HeightTermMatchesFreeAirGradient) {
  constexpr double kFreeAirGradient = 3.086e-6;  // m/s² per m
  constexpr double kAgreement = 5e-6;            // m/s², see above
  for (double lat : {0.0, 45.0, 80.0}) {
    EXPECT_NEAR(NormalGravityMps2(lat, 1000) - NormalGravityMps2(lat, 0), -kFreeAirGradient * 1000,
                kAgreement)
        << lat;
  }
}

TEST(EarthTest, EarthRateComponents) {
  // 15.0411 deg/h (docs/methods.md §9.2), to its 4 decimals.
  EXPECT_NEAR(kEarthRateDph, 15.0411, 0.5e-4);
  const std::array<double, 3> w = EarthRateEnuDph(45);
  EXPECT_EQ(w[0], 0);
  EXPECT_NEAR(w[1], 10.636, 0.5e-3);  // Ω_N at 45°
  EXPECT_NEAR(w[2], 10.636, 0.5e-3);  // Ω_U
  const std::array<double, 3> e = EarthRateEnuDph(-30);
  EXPECT_NEAR(e[1], 13.026, 0.5e-3);
  EXPECT_NEAR(e[2], -7.521, 0.5e-3);  // southern hemisphere: Ω_U < 0
}

TEST(EarthTest, ValidateSite) {
  EXPECT_TRUE(ValidateSite(45, 100).ok());
  EXPECT_FALSE(ValidateSite(91, 0).ok());
  EXPECT_FALSE(ValidateSite(std::nan(""), 0).ok());
  EXPECT_FALSE(ValidateSite(0, 1e6).ok());
}

}  // namespace
}  // namespace gyrocal::analysis
