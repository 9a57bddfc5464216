// The IMU triad error models of the multi-position calibration, in both directions
// (docs/methods.md §9.3):
//
//   sensor model (truth → output)
//     accelerometer  f̃ = b_a + (I + M_a)·f + K2 ∘ f²      (∘: element-wise; f² = f ∘ f)
//     gyro           ω̃ = b_g + (I + M_g)·ω + G·f
//   compensation (output → truth)
//     accelerometer  f = (I + M_a)⁻¹·(f̃ − b_a − K2 ∘ f²), implicit in f: solved by the
//                    fixed-point iteration f₀ = (I + M_a)⁻¹(f̃ − b_a),
//                    f_{k+1} = (I + M_a)⁻¹(f̃ − b_a − K2 ∘ f_k²). Each step shrinks the
//                    error by about 2·|K2|·|f|·‖(I + M_a)⁻¹‖ (≈ 2e-3 for K2 = 1e-4 per
//                    m/s² at 1 g), so the first-order (linearised) compensation
//                    f ≈ f₀ − (I + M_a)⁻¹(K2 ∘ f₀²) is already within ~|K2 f|² of the
//                    solution; the iteration runs to machine precision.
//     gyro           ω = (I + M_g)⁻¹·(ω̃ − b_g − G·f), with f the compensated specific
//                    force (G·f uses truth, so compensate the accelerometer first).
//
// Frames: every vector is in the body (fixture) frame x, y, z; the accelerometer triad's
// (I + M_a) has all nine entries free, so the fixture frame is the reference frame and
// the mounting error is part of M_a. Units: f in m/s², ω in deg/h, G in deg/h per g with
// g = kStandardGravityMps2 (so G·f is G·(f/g_n)).
//
// Pure; thread-safe.
#pragma once

#include "gyrocal/analysis/multiposition_scheme.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

inline constexpr Mat3 kIdentity3 = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};

struct AccelerometerErrorModel {
  Vec3 bias_mps2{};                      // b_a, m/s²
  Mat3 scale_misalignment = kIdentity3;  // I + M_a, dimensionless
  Vec3 k2_per_mps2{};                    // K2, 1/(m/s²) (f̃ gains K2·f² in m/s²)
};

struct GyroErrorModel {
  Vec3 bias_dph{};                       // b_g, deg/h
  Mat3 scale_misalignment = kIdentity3;  // I + M_g, dimensionless
  Mat3 g_sensitivity_dph_per_g{};        // G, deg/h per g (g = 9.80665 m/s²)
};

// Sensor model: the output for true specific force f (m/s²), m/s².
Vec3 AccelerometerOutput(const AccelerometerErrorModel& m, const Vec3& f_mps2);
// Sensor model: the output for true rate ω (deg/h) under true specific force f, deg/h.
Vec3 GyroOutput(const GyroErrorModel& m, const Vec3& omega_dph, const Vec3& f_mps2);

// Compensation: the true specific force for output f̃, m/s². INVALID_ARGUMENT when
// I + M_a is singular or the fixed-point iteration does not converge (|K2·f| so large
// that the quadratic has no nearby root, far outside any accelerometer's range).
Result<Vec3> CompensateAccelerometer(const AccelerometerErrorModel& m, const Vec3& f_meas_mps2);
// Compensation: the true rate for output ω̃ (deg/h) given the true specific force, deg/h.
// INVALID_ARGUMENT when I + M_g is singular.
Result<Vec3> CompensateGyro(const GyroErrorModel& m, const Vec3& omega_meas_dph,
                            const Vec3& f_mps2);

// m⁻¹; INVALID_ARGUMENT when |det m| is below 1e-12 (a scale/misalignment matrix is
// near I, det ≈ 1).
Result<Mat3> Invert3(const Mat3& m);

}  // namespace gyrocal::analysis
