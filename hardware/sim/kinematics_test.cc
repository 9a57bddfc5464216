#include "gyrocal/sim/kinematics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace gyrocal::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kOmegaDps = 7.292115e-5 * 180 / kPi;  // Earth rate, deg/s
// Rotations are products of a few sines and cosines: rounding ~1e-15 relative.
constexpr double kTight = 1e-12;

TableKinematics Make(std::vector<Vec3d> axes, double heading_deg = 0) {
  Site site;
  site.latitude_deg = 45;
  site.heading_deg = heading_deg;
  Result<TableKinematics> k = TableKinematics::Create(std::move(axes), Identity3(), site);
  EXPECT_TRUE(k.ok()) << k.status();
  return *k;
}

TEST(KinematicsTest, AtRestTheBodySeesEarthRateAndGravityInEnu) {
  const TableKinematics k = Make({{0, 0, 1}});
  const SensedInput s = k.Sense({AxisMotion{}});
  const double c = std::cos(kPi / 4);
  EXPECT_NEAR(s.omega_dps[0], 0, kTight);
  EXPECT_NEAR(s.omega_dps[1], kOmegaDps * c, kTight);
  EXPECT_NEAR(s.omega_dps[2], kOmegaDps * c, kTight);
  EXPECT_NEAR(s.f_mps2[2], 9.80619777, 1e-8);  // WGS-84 normal gravity at 45°, h = 0
  EXPECT_NEAR(s.f_mps2[0], 0, kTight);
}

TEST(KinematicsTest, VerticalRateTableAddsItsRateToUp) {
  const TableKinematics k = Make({{0, 0, 1}});
  // 90° counter-clockwise seen from above: body x (East at 0°) now points North.
  const SensedInput s = k.Sense({AxisMotion{90, 10, 5}});
  EXPECT_NEAR(s.omega_dps[0], kOmegaDps * std::cos(kPi / 4), kTight);
  EXPECT_NEAR(s.omega_dps[1], 0, kTight);
  EXPECT_NEAR(s.omega_dps[2], 10 + kOmegaDps * std::sin(kPi / 4), kTight);
  EXPECT_NEAR(s.alpha_dps2[2], 5, kTight);
}

TEST(KinematicsTest, HeadingTurnsTheBaseClockwise) {
  // Heading 90° (clockwise from above): the base x axis, East at heading 0, points South.
  const TableKinematics k = Make({{0, 0, 1}}, 90);
  const SensedInput s = k.Sense({AxisMotion{}});
  EXPECT_NEAR(s.omega_dps[0], -kOmegaDps * std::cos(kPi / 4), kTight);
  EXPECT_NEAR(s.R_enu_from_body[1][0], -1, kTight);  // body x → −North
}

TEST(KinematicsTest, ChainOfAxesTumblesTheDut) {
  // Inner axis along body x (horizontal, East), outer axis vertical. Inner +90° about
  // East turns body z (Up) to South: specific force +g now reads on body y... body y
  // (North) turns to Up, so f_body = [0, g, 0] as in position 2 of docs/methods.md §9.1
  // (x E, y U, z S).
  const TableKinematics k = Make({{1, 0, 0}, {0, 0, 1}});
  const SensedInput s = k.Sense({AxisMotion{90, 0, 0}, AxisMotion{}});
  EXPECT_NEAR(s.f_mps2[1], k.gravity_mps2(), 1e-12);
  EXPECT_NEAR(s.R_enu_from_body[1][2], -1, kTight);  // body z → −North = South
  // The inner axis turning at 3 deg/s adds 3 deg/s about body x whatever the outer does.
  const SensedInput t = k.Sense({AxisMotion{30, 3, 0}, AxisMotion{77, 0, 0}});
  EXPECT_NEAR(t.omega_dps[0] - k.Sense({AxisMotion{30, 0, 0}, AxisMotion{77, 0, 0}}).omega_dps[0],
              3, kTight);
}

TEST(KinematicsTest, AnglesForReachesEveryOrientationOfAThreeAxisTable) {
  for (double heading : {0.0, 37.0}) {
    Site site;
    site.heading_deg = heading;
    Result<TableKinematics> k =
        TableKinematics::Create({{0, 0, 1}, {1, 0, 0}, {0, 0, 1}}, Identity3(), site);
    ASSERT_TRUE(k.ok());
    // All 24 axis-aligned orientations (the 16 multi-position ones among them) plus a
    // generic one: the angles reproduce the rotation.
    std::vector<Mat3d> targets;
    for (int a = 0; a < 4; ++a) {
      for (const Mat3d& face :
           {Identity3(), AxisAngle({1, 0, 0}, 90), AxisAngle({1, 0, 0}, 180),
            AxisAngle({1, 0, 0}, 270), AxisAngle({0, 1, 0}, 90), AxisAngle({0, 1, 0}, 270)}) {
        targets.push_back(Multiply(AxisAngle({0, 0, 1}, 90.0 * a), face));
      }
    }
    targets.push_back(Multiply(AxisAngle({0.6, 0.0, 0.8}, 33), AxisAngle({0, 1, 0}, 71)));
    for (const Mat3d& target : targets) {
      Result<std::vector<double>> angles = k->AnglesFor(target);
      ASSERT_TRUE(angles.ok()) << angles.status();
      std::vector<AxisMotion> m;
      for (double a : *angles) m.push_back({a, 0, 0});
      const Mat3d got = k->Sense(m).R_enu_from_body;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) EXPECT_NEAR(got[i][j], target[i][j], kTight);
      }
    }
  }
  EXPECT_FALSE(Make({{0, 0, 1}}).AnglesFor(Identity3()).ok());
}

TEST(KinematicsTest, RejectsBadInput) {
  Site site;
  EXPECT_FALSE(TableKinematics::Create({{0, 0, 2}}, Identity3(), site).ok());
  EXPECT_FALSE(TableKinematics::Create({}, Identity3(), site).ok());
  site.latitude_deg = 91;
  EXPECT_FALSE(TableKinematics::Create({{0, 0, 1}}, Identity3(), site).ok());
  site.latitude_deg = 0;
  site.gravity_mps2 = 1;
  EXPECT_FALSE(TableKinematics::Create({{0, 0, 1}}, Identity3(), site).ok());
}

}  // namespace
}  // namespace gyrocal::sim
