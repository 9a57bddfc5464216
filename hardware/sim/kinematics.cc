#include "gyrocal/sim/kinematics.h"

#include <fmt/format.h>

#include <cmath>

#include "gyrocal/analysis/earth.h"

namespace gyrocal::sim {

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
  if (!(mount_ == Identity3())) {
    return FailedPreconditionError("AnglesFor solves only the (inner z, middle x, outer z) table");
  }
  return hardware::ZxzTableAngles(axes_, site_.heading_deg, R);
}

}  // namespace gyrocal::sim
