#include "gyrocal/analysis/multiposition_model.h"

#include <cmath>

#include "gyrocal/analysis/earth.h"

namespace gyrocal::analysis {

namespace {

// A scale/misalignment matrix has det ≈ 1; one this small is a broken input.
constexpr double kMinDeterminant = 1e-12;
// The fixed-point iteration contracts by ~2|K2·f| per step; 100 steps reach machine
// precision for any contraction below 0.7, and a larger one is not an accelerometer.
constexpr int kMaxIterations = 100;
// Converged when a step changes f by less than this relative to |f| (a few ulp).
constexpr double kRelativeStep = 4e-16;

Vec3 Mul(const Mat3& m, const Vec3& v) {
  Vec3 r{};
  for (int i = 0; i < 3; ++i) r[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
  return r;
}

double Norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

}  // namespace

Result<Mat3> Invert3(const Mat3& m) {
  Mat3 c{};  // cofactors, transposed (the adjugate)
  c[0][0] = m[1][1] * m[2][2] - m[1][2] * m[2][1];
  c[0][1] = m[0][2] * m[2][1] - m[0][1] * m[2][2];
  c[0][2] = m[0][1] * m[1][2] - m[0][2] * m[1][1];
  c[1][0] = m[1][2] * m[2][0] - m[1][0] * m[2][2];
  c[1][1] = m[0][0] * m[2][2] - m[0][2] * m[2][0];
  c[1][2] = m[0][2] * m[1][0] - m[0][0] * m[1][2];
  c[2][0] = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  c[2][1] = m[0][1] * m[2][0] - m[0][0] * m[2][1];
  c[2][2] = m[0][0] * m[1][1] - m[0][1] * m[1][0];
  const double det = m[0][0] * c[0][0] + m[0][1] * c[1][0] + m[0][2] * c[2][0];
  if (!std::isfinite(det) || std::abs(det) < kMinDeterminant) {
    return InvalidArgumentError("scale/misalignment matrix is singular");
  }
  for (Vec3& row : c) {
    for (double& x : row) x /= det;
  }
  return c;
}

Vec3 AccelerometerOutput(const AccelerometerErrorModel& m, const Vec3& f_mps2) {
  const Vec3 sf = Mul(m.scale_misalignment, f_mps2);
  Vec3 out{};
  for (int i = 0; i < 3; ++i) {
    out[i] = m.bias_mps2[i] + sf[i] + m.k2_per_mps2[i] * f_mps2[i] * f_mps2[i];
  }
  return out;
}

Vec3 GyroOutput(const GyroErrorModel& m, const Vec3& omega_dph, const Vec3& f_mps2) {
  const Vec3 so = Mul(m.scale_misalignment, omega_dph);
  Vec3 f_g{};
  for (int i = 0; i < 3; ++i) f_g[i] = f_mps2[i] / kStandardGravityMps2;
  const Vec3 gf = Mul(m.g_sensitivity_dph_per_g, f_g);
  Vec3 out{};
  for (int i = 0; i < 3; ++i) out[i] = m.bias_dph[i] + so[i] + gf[i];
  return out;
}

Result<Vec3> CompensateAccelerometer(const AccelerometerErrorModel& m, const Vec3& f_meas_mps2) {
  GYROCAL_ASSIGN_OR_RETURN(const Mat3 inv, Invert3(m.scale_misalignment));
  Vec3 d{};
  for (int i = 0; i < 3; ++i) d[i] = f_meas_mps2[i] - m.bias_mps2[i];
  Vec3 f = Mul(inv, d);
  for (int k = 0; k < kMaxIterations; ++k) {
    Vec3 rhs{};
    for (int i = 0; i < 3; ++i) rhs[i] = d[i] - m.k2_per_mps2[i] * f[i] * f[i];
    const Vec3 next = Mul(inv, rhs);
    const double step = Norm({next[0] - f[0], next[1] - f[1], next[2] - f[2]});
    f = next;
    if (step <= kRelativeStep * Norm(f) || step == 0) return f;
  }
  return InvalidArgumentError(
      "accelerometer compensation did not converge: K2·f is too large for the quadratic "
      "term to be a small correction");
}

Result<Vec3> CompensateGyro(const GyroErrorModel& m, const Vec3& omega_meas_dph,
                            const Vec3& f_mps2) {
  GYROCAL_ASSIGN_OR_RETURN(const Mat3 inv, Invert3(m.scale_misalignment));
  Vec3 f_g{};
  for (int i = 0; i < 3; ++i) f_g[i] = f_mps2[i] / kStandardGravityMps2;
  const Vec3 gf = Mul(m.g_sensitivity_dph_per_g, f_g);
  Vec3 d{};
  for (int i = 0; i < 3; ++i) d[i] = omega_meas_dph[i] - m.bias_dph[i] - gf[i];
  return Mul(inv, d);
}

}  // namespace gyrocal::analysis
