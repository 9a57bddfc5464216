// Test-only: the exact kinematics of a half-sine angular shock, the truth that the shock
// tests and benchmark synthesise their records from. Written from the definition, not
// from the library's fit model, so that the tests check the library against it.
//
// Pure functions of their arguments (any thread). Units: s, deg, deg/s, deg/s².
#pragma once

#include <cmath>
#include <numbers>

namespace gyrocal::analysis::testing {

// One pulse from rest at angle 0: acceleration peak·sin(π(t − start)/width) for
// start < t < start + width and 0 outside; after the pulse the rate stays at its end
// value 2·peak·width/π.
struct HalfSinePulse {
  double start_s, width_s, peak_dps2;
};

// Angle at time t (0 until the pulse starts).
inline double Angle(const HalfSinePulse& p, double t) {
  constexpr double kPi = std::numbers::pi;
  const double tau = t - p.start_s, c = p.peak_dps2 * p.width_s / kPi;
  if (tau <= 0) return 0;
  if (tau >= p.width_s) return c * p.width_s + 2 * c * (tau - p.width_s);
  return c * (tau - p.width_s / kPi * std::sin(kPi * tau / p.width_s));
}

// Rate at time t.
inline double Rate(const HalfSinePulse& p, double t) {
  constexpr double kPi = std::numbers::pi;
  const double tau = t - p.start_s, c = p.peak_dps2 * p.width_s / kPi;
  if (tau <= 0) return 0;
  return tau >= p.width_s ? 2 * c : c * (1 - std::cos(kPi * tau / p.width_s));
}

// Acceleration at time t.
inline double Accel(const HalfSinePulse& p, double t) {
  constexpr double kPi = std::numbers::pi;
  const double tau = t - p.start_s;
  return tau > 0 && tau < p.width_s ? p.peak_dps2 * std::sin(kPi * tau / p.width_s) : 0;
}

}  // namespace gyrocal::analysis::testing
