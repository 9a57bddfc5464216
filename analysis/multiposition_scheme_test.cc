#include "gyrocal/analysis/multiposition_scheme.h"

#include <gtest/gtest.h>

#include <cmath>

#include "gyrocal/analysis/earth.h"

namespace gyrocal::analysis {
namespace {

// Orthonormality and determinant are computed from exact 0/±1 entries (heading 0) or
// from one cos/sin pair: a few ulp.
constexpr double kRounding = 1e-14;

double Det(const Mat3& m) {
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
         m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

TEST(MultipositionSchemeTest, EveryPositionIsAProperRotation) {
  for (double heading : {0.0, 37.0, 180.0, -90.0}) {
    for (int p = 1; p <= kMaxPosition; ++p) {
      const Mat3 r = RotationEnuFromBody(p, heading);
      EXPECT_NEAR(Det(r), 1.0, kRounding) << "position " << p << " heading " << heading;
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          double dot = 0;
          for (int k = 0; k < 3; ++k) dot += r[k][a] * r[k][b];
          EXPECT_NEAR(dot, a == b ? 1.0 : 0.0, kRounding);
        }
      }
    }
  }
}

TEST(MultipositionSchemeTest, TableMatchesDesign) {
  // docs/methods.md §9.1, spelled as letters.
  const char* kDesign[kMaxPosition] = {"ENU", "EUS", "ESD", "EDN", "NED", "UEN", "SEU", "DES",
                                       "WSU", "WUN", "WND", "WDS", "SWD", "UWS", "NWU", "DWN"};
  for (int p = 1; p <= kMaxPosition; ++p) {
    const auto a = PositionAxes(p);
    std::string s;
    for (Direction d : a) s += DirectionLetter(d);
    EXPECT_EQ(s, kDesign[p - 1]) << p;
  }
  EXPECT_EQ(PositionDescription(2), "x E, y U, z S");
}

TEST(MultipositionSchemeTest, SecondHalfIsFirstHalfTurned180AboutUp) {
  for (int p = 1; p <= 8; ++p) {
    const Mat3 a = RotationEnuFromBody(p, 180.0), b = RotationEnuFromBody(p + 8, 0.0);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(a[i][j], b[i][j], kRounding) << p;
    }
  }
}

TEST(MultipositionSchemeTest, HeadingIsClockwiseFromAbove) {
  // At heading 90° the tumble axis (body x at position 1, East at heading 0) points South.
  const Mat3 r = RotationEnuFromBody(1, 90.0);
  EXPECT_NEAR(r[0][0], 0.0, kRounding);
  EXPECT_NEAR(r[1][0], -1.0, kRounding);
  // And body y (North at heading 0) points East.
  EXPECT_NEAR(r[0][1], 1.0, kRounding);
}

TEST(MultipositionSchemeTest, ReferencesOfThePositions) {
  constexpr double kG = 9.8, kLat = 45.0;
  const double wn = kEarthRateDph * std::cos(kLat * M_PI / 180),
               wu = kEarthRateDph * std::sin(kLat * M_PI / 180);
  // Position 1 (x E, y N, z U): f = (0, 0, g), ω = (0, Ω_N, Ω_U).
  PositionReference r1 = ReferenceAt(1, kLat, 0, kG);
  EXPECT_NEAR(r1.f_body_mps2[2], kG, kRounding);
  EXPECT_NEAR(r1.omega_body_dph[1], wn, 1e-12);
  EXPECT_NEAR(r1.omega_body_dph[2], wu, 1e-12);
  // Position 5 (x N, y E, z D): f = (0, 0, −g), ω = (Ω_N, 0, −Ω_U).
  PositionReference r5 = ReferenceAt(5, kLat, 0, kG);
  EXPECT_NEAR(r5.f_body_mps2[2], -kG, kRounding);
  EXPECT_NEAR(r5.omega_body_dph[0], wn, 1e-12);
  EXPECT_NEAR(r5.omega_body_dph[2], -wu, 1e-12);
  // Position 6 (x U, y E, z N): f = (g, 0, 0).
  EXPECT_NEAR(ReferenceAt(6, kLat, 0, kG).f_body_mps2[0], kG, kRounding);
  // Heading does not change f (a turn about Up) but moves Ω_N between the horizontal axes:
  // at heading 90°, body y of position 1 points East and sees no Earth rate, body x (South)
  // sees −Ω_N.
  PositionReference h = ReferenceAt(1, kLat, 90, kG);
  EXPECT_NEAR(h.f_body_mps2[2], kG, kRounding);
  EXPECT_NEAR(h.omega_body_dph[0], -wn, 1e-12);
  EXPECT_NEAR(h.omega_body_dph[1], 0.0, 1e-12);
  // Every position's Earth rate has magnitude Ω.
  for (int p = 1; p <= kMaxPosition; ++p) {
    const PositionReference r = ReferenceAt(p, kLat, 23, kG);
    const double n = std::hypot(r.omega_body_dph[0], r.omega_body_dph[1], r.omega_body_dph[2]);
    EXPECT_NEAR(n, kEarthRateDph, 1e-12);
  }
}

TEST(MultipositionSchemeTest, SchemeFromCount) {
  EXPECT_EQ(*SchemeFromPositionCount(8), MultipositionScheme::kEightPosition);
  EXPECT_EQ(PositionCount(MultipositionScheme::kSixteenPosition), 16);
  EXPECT_FALSE(SchemeFromPositionCount(12).ok());
}

}  // namespace
}  // namespace gyrocal::analysis
