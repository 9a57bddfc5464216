#include "gyrocal/sim/kinematics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "gyrocal/analysis/earth.h"

namespace gyrocal::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kRadPerDeg = kPi / 180;
}  // namespace

Mat3d Identity3() { return {Vec3d{1, 0, 0}, Vec3d{0, 1, 0}, Vec3d{0, 0, 1}}; }

Mat3d Multiply(const Mat3d& a, const Mat3d& b) {
  Mat3d c{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
    }
  }
  return c;
}

Vec3d Multiply(const Mat3d& a, const Vec3d& v) {
  return {a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
          a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
          a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2]};
}

Mat3d Transpose(const Mat3d& a) {
  Mat3d t{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) t[i][j] = a[j][i];
  }
  return t;
}

Mat3d AxisAngle(const Vec3d& u, double angle_deg) {
  // Rodrigues: R = I + sin θ [u]× + (1 − cos θ) [u]×².
  const double th = angle_deg * kRadPerDeg, s = std::sin(th), c = std::cos(th), v = 1 - c;
  const double x = u[0], y = u[1], z = u[2];
  return {Vec3d{c + x * x * v, x * y * v - z * s, x * z * v + y * s},
          Vec3d{y * x * v + z * s, c + y * y * v, y * z * v - x * s},
          Vec3d{z * x * v - y * s, z * y * v + x * s, c + z * z * v}};
}

Status Site::Validate() const {
  GYROCAL_RETURN_IF_ERROR(analysis::ValidateSite(latitude_deg, height_m));
  if (!std::isfinite(heading_deg)) return InvalidArgumentError("site heading must be finite");
  if (!(gravity_mps2 >= 0) || !std::isfinite(gravity_mps2) ||
      (gravity_mps2 != 0 && (gravity_mps2 < 9.7 || gravity_mps2 > 9.9))) {
    return InvalidArgumentError(fmt::format(
        "site gravity {} m/s^2 is implausible (0 = normal gravity, else 9.7..9.9)", gravity_mps2));
  }
  return Status();
}

Result<TableKinematics> TableKinematics::Create(std::vector<Vec3d> axes, Mat3d mount, Site site) {
  GYROCAL_RETURN_IF_ERROR(site.Validate());
  if (axes.empty() || axes.size() > 3) {
    return InvalidArgumentError(fmt::format("a table has 1 to 3 axes, got {}", axes.size()));
  }
  for (const Vec3d& a : axes) {
    const double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (std::abs(n - 1) > 1e-9) {
      return InvalidArgumentError(
          fmt::format("table axis [{}, {}, {}] is not a unit vector", a[0], a[1], a[2]));
    }
  }
  TableKinematics k;
  k.axes_ = std::move(axes);
  k.mount_ = mount;
  k.site_ = site;
  k.g_ = site.gravity_mps2 > 0 ? site.gravity_mps2
                               : analysis::NormalGravityMps2(site.latitude_deg, site.height_m);
  // Heading A clockwise from above = a rotation by −A about Up.
  k.R_enu_from_base_ = AxisAngle({0, 0, 1}, -site.heading_deg);
  const std::array<double, 3> e = analysis::EarthRateEnuDph(site.latitude_deg);
  k.earth_enu_dps_ = {e[0] / 3600, e[1] / 3600, e[2] / 3600};
  return k;
}

SensedInput TableKinematics::Sense(const std::vector<AxisMotion>& motion) const {
  GYROCAL_CHECK(motion.size() == axes_.size(), "one AxisMotion per table axis");
  const int n = axis_count();
  // R_k_from_body for each axis frame k (frame k turns with axis k), innermost first.
  std::vector<Mat3d> k_from_body(static_cast<std::size_t>(n));
  Mat3d acc = mount_;  // R_{frame 0}_from_body
  for (int k = 0; k < n; ++k) {
    k_from_body[static_cast<std::size_t>(k)] = acc;
    acc = Multiply(AxisAngle(axes_[static_cast<std::size_t>(k)],
                             motion[static_cast<std::size_t>(k)].angle_deg),
                   acc);  // R_{parent of k}_from_body
  }
  SensedInput s;
  s.R_enu_from_body = Multiply(R_enu_from_base_, acc);
  const Mat3d body_from_enu = Transpose(s.R_enu_from_body);
  s.omega_dps = Multiply(body_from_enu, earth_enu_dps_);
  s.f_mps2 = Multiply(body_from_enu, Vec3d{0, 0, g_});
  for (int k = 0; k < n; ++k) {
    const Mat3d body_from_k = Transpose(k_from_body[static_cast<std::size_t>(k)]);
    const Vec3d a = Multiply(body_from_k, axes_[static_cast<std::size_t>(k)]);
    const AxisMotion& m = motion[static_cast<std::size_t>(k)];
    for (int i = 0; i < 3; ++i) {
      s.omega_dps[i] += a[i] * m.rate_dps;
      s.alpha_dps2[i] += a[i] * m.accel_dps2;
    }
  }
  return s;
}

Result<std::vector<double>> TableKinematics::AnglesFor(const Mat3d& R) const {
  const bool zxz = axes_.size() == 3 && axes_[0] == Vec3d{0, 0, 1} && axes_[1] == Vec3d{1, 0, 0} &&
                   axes_[2] == Vec3d{0, 0, 1} && mount_ == Identity3();
  if (!zxz) {
    return FailedPreconditionError("AnglesFor solves only the (inner z, middle x, outer z) table");
  }
  const Mat3d rtr = Multiply(Transpose(R), R);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (std::abs(rtr[i][j] - (i == j ? 1.0 : 0.0)) > 1e-9) {
        return InvalidArgumentError("AnglesFor: the matrix is not a rotation");
      }
    }
  }
  // M = Rz(α)·Rx(β)·Rz(γ) = R_base_from_body; see kinematics_test for the entries used.
  const Mat3d m = Multiply(Transpose(R_enu_from_base_), R);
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

}  // namespace gyrocal::sim
