#include "gyrocal/analysis/earth.h"

#include <cmath>

#include <fmt/format.h>

#include "gyrocal/analysis/units.h"

namespace gyrocal::analysis {

namespace {
constexpr double kRadPerDeg = kPi / 180.0;
// Height range of ValidateSite: the neglected third-order term of the height series is
// ~ (h/a)³ ≈ 4e-9 at 1e5 m, far below any accelerometer scale factor resolution.
constexpr double kMinHeightM = -1e4;
constexpr double kMaxHeightM = 1e5;
}  // namespace

std::array<double, 3> EarthRateEnuDph(double latitude_deg) {
  const double phi = latitude_deg * kRadPerDeg;
  return {0.0, kEarthRateDph * std::cos(phi), kEarthRateDph * std::sin(phi)};
}

double NormalGravityMps2(double latitude_deg, double height_m) {
  const double s = std::sin(latitude_deg * kRadPerDeg);
  const double s2 = s * s;
  const double gamma0 = kWgs84EquatorialGravityMps2 * (1.0 + kWgs84SomiglianaK * s2) /
                        std::sqrt(1.0 - kWgs84FirstEccentricitySquared * s2);
  const double a = kWgs84SemiMajorAxisM;
  const double f = kWgs84Flattening;
  const double linear = (2.0 / a) * (1.0 + f + kWgs84GravityRatioM - 2.0 * f * s2) * height_m;
  const double quadratic = (3.0 / (a * a)) * height_m * height_m;
  return gamma0 * (1.0 - linear + quadratic);
}

Status ValidateSite(double latitude_deg, double height_m) {
  if (!std::isfinite(latitude_deg) || latitude_deg < -90.0 || latitude_deg > 90.0) {
    return InvalidArgumentError(
        fmt::format("latitude {} deg is outside [-90, 90] (or was not given)", latitude_deg));
  }
  if (!std::isfinite(height_m) || height_m < kMinHeightM || height_m > kMaxHeightM) {
    return InvalidArgumentError(
        fmt::format("height {} m is outside [{}, {}] m", height_m, kMinHeightM, kMaxHeightM));
  }
  return Status();
}

}  // namespace gyrocal::analysis
