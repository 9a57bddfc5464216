// Table kinematics of the simulated lab: what a DUT mounted on a turntable senses.
//
// Frames. ENU = the site's local level (East, North, Up). A table is a chain of rotary axes:
// axis n−1 (outermost) is fixed to the base, axis 0 (innermost) carries the DUT. Each axis
// turns about a unit vector given in its parent's frame at zero angle (the base frame for
// the outermost axis); the base frame is ENU turned by the table heading A about Up
// (clockwise seen from above, as in docs/methods.md §9.1). The DUT body frame is the innermost
// axis frame turned by the fixed mounting rotation. So
//   R_enu_from_body = R_up(−A) · R(a_{n−1}, θ_{n−1}) · … · R(a_0, θ_0) · R_mount.
//
// Inputs sensed at rest and while turning (no lever arm: the DUT is at the rotation centre):
//   ω_body = R_body_from_enu · ω_ie^enu + Σ_k R_body_from_k · a_k · θ̇_k      (deg/s)
//   f_body = R_body_from_enu · [0, 0, g]                                     (m/s², specific force)
//   α_body = Σ_k R_body_from_k · a_k · θ̈_k                                   (deg/s², the
//            gyroscopic cross terms ω_k × ω_j are neglected; exact for one moving axis)
//
// Pure value types; thread-compatible.
#pragma once

#include <array>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/hardware/orientation.h"

namespace gyrocal::sim {

// The rotation helpers live in gyrocal/hardware/orientation.h (the server plans with them).
using Vec3d = hardware::Vec3;
using Mat3d = hardware::Mat3;  // row-major

using hardware::AxisAngle;  // right-handed rotation by angle_deg about a unit vector
using hardware::Identity3;
using hardware::Multiply;
using hardware::Transpose;

struct Site {
  double latitude_deg = 45;
  double height_m = 0;
  double heading_deg = 0;   // table base heading, deg clockwise from North seen from above
  double gravity_mps2 = 0;  // 0: WGS-84 normal gravity at latitude/height

  Status Validate() const;
};

struct AxisMotion {
  double angle_deg = 0;
  double rate_dps = 0;
  double accel_dps2 = 0;
};

struct SensedInput {
  Vec3d omega_dps{};   // angular rate in the body frame, deg/s (Earth rate included)
  Vec3d f_mps2{};      // specific force in the body frame, m/s²
  Vec3d alpha_dps2{};  // angular acceleration in the body frame, deg/s²
  Mat3d R_enu_from_body{};
};

class TableKinematics {
 public:
  // axes[k] = unit vector of axis k in its parent frame (k = 0 innermost); mount = the
  // fixed rotation body → innermost axis frame. INVALID_ARGUMENT for a non-unit axis.
  static Result<TableKinematics> Create(std::vector<Vec3d> axes, Mat3d mount, Site site);

  int axis_count() const { return static_cast<int>(axes_.size()); }
  const Site& site() const { return site_; }
  double gravity_mps2() const { return g_; }
  const Vec3d& earth_rate_enu_dps() const { return earth_enu_dps_; }

  // `motion` has one entry per axis (k = 0 innermost).
  SensedInput Sense(const std::vector<AxisMotion>& motion) const;

  // Table angles (deg, k = 0 innermost) that put the body at R_enu_from_body, for the
  // position table's chain (inner z, middle x, outer z; mount = identity): the z-x-z Euler
  // decomposition of R_up(A)·R_enu_from_body (hardware::ZxzTableAngles). In the gimbal-lock poses
  // (middle axis at 0 or 180°) the inner angle is 0. FAILED_PRECONDITION for any other chain;
  // INVALID_ARGUMENT when R is not a rotation (to 1e-9).
  Result<std::vector<double>> AnglesFor(const Mat3d& R_enu_from_body) const;

 private:
  TableKinematics() = default;
  std::vector<Vec3d> axes_;
  Mat3d mount_{};
  Mat3d R_enu_from_base_{};
  Site site_;
  double g_ = 0;
  Vec3d earth_enu_dps_{};
};

}  // namespace gyrocal::sim
