#include "gyrocal/hardware/orientation.h"

#include <algorithm>
#include <cmath>

namespace gyrocal::hardware {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kRadPerDeg = kPi / 180;
}  // namespace

Mat3 Identity3() { return {Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, 0, 1}}; }

Mat3 Multiply(const Mat3& a, const Mat3& b) {
  Mat3 c{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
    }
  }
  return c;
}

Vec3 Multiply(const Mat3& a, const Vec3& v) {
  return {a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
          a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
          a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2]};
}

Mat3 Transpose(const Mat3& a) {
  Mat3 t{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) t[i][j] = a[j][i];
  }
  return t;
}

Mat3 AxisAngle(const Vec3& u, double angle_deg) {
  // Rodrigues: R = I + sin θ [u]× + (1 − cos θ) [u]×².
  const double th = angle_deg * kRadPerDeg, s = std::sin(th), c = std::cos(th), v = 1 - c;
  const double x = u[0], y = u[1], z = u[2];
  return {Vec3{c + x * x * v, x * y * v - z * s, x * z * v + y * s},
          Vec3{y * x * v + z * s, c + y * y * v, y * z * v - x * s},
          Vec3{z * x * v - y * s, z * y * v + x * s, c + z * z * v}};
}

bool IsZxzPositionTable(const std::vector<Vec3>& axes) {
  return axes.size() == 3 && axes[0] == Vec3{0, 0, 1} && axes[1] == Vec3{1, 0, 0} &&
         axes[2] == Vec3{0, 0, 1};
}

Result<std::vector<double>> ZxzTableAngles(const std::vector<Vec3>& axes, double heading_deg,
                                           const Mat3& R) {
  if (!IsZxzPositionTable(axes)) {
    return FailedPreconditionError("AnglesFor solves only the (inner z, middle x, outer z) table");
  }
  const Mat3 rtr = Multiply(Transpose(R), R);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (std::abs(rtr[i][j] - (i == j ? 1.0 : 0.0)) > 1e-9) {
        return InvalidArgumentError("AnglesFor: the matrix is not a rotation");
      }
    }
  }
  // M = Rz(α)·Rx(β)·Rz(γ) = R_base_from_body, R_enu_from_base = R_up(−A); see
  // hardware/sim/kinematics_test.cc for the entries used.
  const Mat3 m = Multiply(Transpose(AxisAngle({0, 0, 1}, -heading_deg)), R);
  const double to_deg = 180 / kPi;
  const double beta = std::acos(std::clamp(m[2][2], -1.0, 1.0));
  double alpha = 0, gamma = 0;
  if (std::sin(beta) > 1e-9) {
    alpha = std::atan2(m[0][2], -m[1][2]);
    gamma = std::atan2(m[2][0], m[2][1]);
  } else {
    alpha = std::atan2(m[1][0], m[0][0]);  // β = 0: Rz(α); β = π: Rz(α)·Rx(π), γ = 0
  }
  return std::vector<double>{gamma * to_deg, beta * to_deg, alpha * to_deg};
}

}  // namespace gyrocal::hardware
