// Rotation math of multi-axis tables, shared by the server (planning multi-position steps)
// and the simulated lab (kinematics): 3×3 rotations, axis-angle, and the inverse
// kinematics of the three-axis position table.
//
// Frames (as in sim/kinematics.h): ENU = the site's local level (East, North, Up); the table
// base frame is ENU turned by the table heading A about Up (clockwise seen from above); axis
// k turns about a unit vector given in its parent's frame (k = 0 innermost, carrying the DUT).
//
// Pure; thread-safe.
#pragma once

#include <array>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::hardware {

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<Vec3, 3>;  // row-major: m[row][col]

Mat3 Identity3();
Mat3 Multiply(const Mat3& a, const Mat3& b);
Vec3 Multiply(const Mat3& a, const Vec3& v);
Mat3 Transpose(const Mat3& a);
// Right-handed rotation by angle_deg about the unit vector `axis`.
Mat3 AxisAngle(const Vec3& axis, double angle_deg);

// True for the chain the solver below handles: inner z, middle x, outer z.
bool IsZxzPositionTable(const std::vector<Vec3>& axes);

// Table angles (deg, k = 0 innermost) that put the DUT body (mount = identity) at
// R_enu_from_body on the (inner z, middle x, outer z) table with base heading `heading_deg`:
// the z-x-z Euler decomposition of R_up(A)·R_enu_from_body. In the gimbal-lock poses (middle
// axis at 0 or 180°) the inner angle is 0. FAILED_PRECONDITION for any other chain;
// INVALID_ARGUMENT when R is not a rotation (to 1e-9).
Result<std::vector<double>> ZxzTableAngles(const std::vector<Vec3>& axes, double heading_deg,
                                           const Mat3& R_enu_from_body);

}  // namespace gyrocal::hardware
