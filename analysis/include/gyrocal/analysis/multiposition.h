// 8- and 16-position calibration of an IMU (accelerometer and gyro triads) with Earth rate
// and gravity as the references: docs/methods.md §9.
//
// Input: one row per position of the scheme (multiposition_scheme.h), the mean outputs of
// the three accelerometers (m/s²) and three gyros (deg/h) over the dwell. The references
// of position k are f_k = R_kᵀ·[0, 0, g] and ω_k = R_kᵀ·ω_ie^ENU(φ), with g the measured
// local gravity when given, else WGS-84 normal gravity at the latitude and height.
//
// Models (multiposition_model.h): f̃ = b_a + (I + M_a) f + K2 ∘ f² (all nine entries of
// I + M_a free: the fixture frame is the reference) and ω̃ = b_g + (I + M_g) ω + G f.
// Both are linear in their parameters, so each sensor axis i is one weighted linear
// least-squares problem:
//   accelerometer i  rows [1, f_x, f_y, f_z, f_i²]            → b_a,i, (I+M_a)_i·, K2_i
//   gyro i           rows [1, ω_x, ω_y, ω_z, f_x/g_n, f_y/g_n, f_z/g_n] → b_g,i, (I+M_g)_i·, G_i·
// solved with Ceres (Levenberg–Marquardt from the nominal start b = 0, I + M = I,
// K2 = G = 0; one Gauss–Newton step reaches the minimum of a linear problem) and checked
// against the direct SVD solution.
//
// Weights: 1/σ² per position and axis, σ = the standard deviation of the position mean:
// per position (PositionMeans::*_sigma_*) if given, else per sensor axis
// (MultipositionOptions::*_sigma_*) if given, else unknown (equal weights). The estimator
// is θ = A·y, A = (XᵀWX)⁻¹XᵀW. Its covariance:
// - with a noise model of the axis' channel (MultipositionOptions::accel_noise/gyro_noise,
//   stop_noise.h): the sandwich A·Σ·Aᵀ with Σ the model's covariance of the stop means,
//   correlated in time (the stops' times are PositionMeans::start_s/duration_s). The
//   weights stay as above, so a noise model changes the uncertainties, never the estimates
//   (docs/methods.md §9.5 says why not GLS);
// - else (XᵀWX)⁻¹ with the given σ, or with σ unknown scaled by the residual variance
//   s² = Σr²/(n − p) (NaN with n = p). These take the position means as independent: a
//   bias instability correlated across stops makes the true errors larger (1.1–1.9× for a
//   Gauss–Markov instability peaking at the dwell time; docs/methods.md §9), and a warning
//   names the axes so treated.
//
// Identifiability: the design matrix of each sensor, columns scaled to unit length, is
// decomposed by SVD; a singular value below rank_threshold × the largest is zero, and its
// right singular vector is a parameter combination the scheme cannot determine. Listed in
// `unidentifiable`, never fixed silently. The accelerometer model is identifiable by both
// schemes. In the 8-position scheme the gyro's M_g and G are not separable (Earth rate and
// gravity turn together within each tumble; 2 combinations per axis): then (and whenever
// gyro_scale_misalignment is kFixed) I + M_g is fixed at gyro_scale_misalignment_fixed
// (default I: M_g = 0; put a rate-table result there), b_g and G are estimated with it,
// and a warning says so. G then absorbs M_g·ω along the unidentifiable directions.
//
// Orientation check before solving: every accelerometer axis must read its reference
// f_k,i within orientation_tolerance_g·g; a wrong sign (an inverted axis or a position
// done in another orientation, as PX4 #15600 learned) is an error naming the position.
//
// Pure; thread-safe.
#pragma once

#include <array>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/analysis/multiposition_model.h"
#include "gyrocal/analysis/multiposition_scheme.h"
#include "gyrocal/analysis/stop_noise.h"
#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

// Mean outputs of one position.
struct PositionMeans {
  int position = 0;  // 1..16, docs/methods.md §9.1
  Vec3 f_mps2{};     // mean accelerometer outputs x, y, z, m/s²
  Vec3 omega_dph{};  // mean gyro outputs x, y, z, deg/h
  // Standard deviations of the means (e.g. the Allan deviation at the dwell time,
  // sqrt(N²/T + (0.664·B)² + K²·T/3)); all zero: not given. Per sensor triad, either
  // every position gives all three or none does.
  Vec3 f_sigma_mps2{};
  Vec3 omega_sigma_dph{};
  // The averaging interval: the time of the first averaged sample (any fixed origin) and
  // the averaging duration (samples × sample period), s; duration 0: not given. Needed by
  // a noise model (stop_noise.h), else unused.
  double start_s = 0;
  double duration_s = 0;
};

enum class GyroScaleMisalignmentMode : int {
  kEstimateIfIdentifiable = 0,  // estimate I + M_g when the scheme identifies it (16-pos.)
  kFixed = 1,                   // always use gyro_scale_misalignment_fixed
};

struct MultipositionOptions {
  MultipositionScheme scheme = MultipositionScheme::kSixteenPosition;
  // Site geodetic latitude, deg, [−90, 90]; required (NaN = not given).
  double latitude_deg = std::numeric_limits<double>::quiet_NaN();
  // Site height above the WGS-84 ellipsoid, m (normal gravity only).
  double height_m = 0;
  // Table heading A, deg clockwise from North seen from above (turns the scheme about Up).
  double heading_deg = 0;
  // Measured local gravity, m/s²; 0: WGS-84 normal gravity at latitude and height.
  double gravity_mps2 = 0;
  // Standard uncertainty of the measured gravity (gravimeter certificate), m/s².
  double gravity_uncertainty_mps2 = 0;
  // Standard uncertainty of normal gravity as local gravity, m/s²: 3e-4 m/s² = 30 mGal,
  // the order of free-air gravity anomalies (docs/validation.md §6.1).
  double normal_gravity_uncertainty_mps2 = 3e-4;
  // Standard uncertainty of each table angle (leveling and positioning, each of the three
  // axes of every position, independent), rad; type B; 0 = not stated.
  double table_angle_uncertainty_rad = 0;
  // Per-sensor-axis standard deviations of a position mean; all zero: not given.
  Vec3 accel_sigma_mps2{};
  Vec3 gyro_sigma_dph{};
  GyroScaleMisalignmentMode gyro_scale_misalignment =
      GyroScaleMisalignmentMode::kEstimateIfIdentifiable;
  // I + M_g used when it is not estimated (e.g. from a rate-table test), dimensionless.
  Mat3 gyro_scale_misalignment_fixed = kIdentity3;
  // Relative singular value (column-scaled design) below which a direction is not
  // identifiable: exact collinearity leaves ~1e-15; 1e-8 would amplify noise by 1e8.
  double rank_threshold = 1e-8;
  // Orientation check tolerance per accelerometer axis, fraction of g; (0, 1).
  double orientation_tolerance_g = 0.5;
  // Noise models of the accelerometer (m/s²) and gyro (deg/h) channels x, y, z
  // (stop_noise.h); one that gives no term leaves its axis to the independent-stop
  // covariance. With any model given, every position needs its duration_s.
  std::array<StopNoiseModel, 3> accel_noise{}, gyro_noise{};
  // Standard uncertainty of the site latitude, deg (type B: the Earth-rate components and
  // normal gravity follow it): 0.01° ≈ 1 km, a latitude read off a map.
  double latitude_uncertainty_deg = 0.01;
  // Standard uncertainty of the table heading, deg: one error δA common to every position
  // (type B; it turns the horizontal Earth rate, e.g. the 8-position x/y gyro biases by
  // ½·Ω·cos φ·δA): 0.1°, a heading set to a surveyed mark without a theodolite.
  double heading_uncertainty_deg = 0.1;

  // INVALID_ARGUMENT naming the first offending field.
  Status Validate() const;
};

// How the σ of a sensor's position means was obtained.
enum class SigmaSource : int { kPerPosition = 0, kPerSensor = 1, kResiduals = 2 };
// "per-position", "per-sensor", "residuals".
const char* SigmaSourceName(SigmaSource s);

// Where an axis' covariance comes from.
enum class CovarianceSource : int { kGivenSigma = 0, kResidualScatter = 1, kNoiseModel = 2 };
// "given sigma", "residual scatter", "noise model".
const char* CovarianceSourceName(CovarianceSource s);

// Fit statistics of one sensor axis.
struct AxisFit {
  std::string sensor;  // "accelerometer" or "gyro"
  int axis = 0;        // 0 = x, 1 = y, 2 = z
  int positions = 0;   // n
  int parameters = 0;  // p (estimated)
  int dof = 0;         // n − p
  SigmaSource sigma_source = SigmaSource::kResiduals;
  CovarianceSource covariance_source = CovarianceSource::kResidualScatter;
  double chi2 = 0;          // Σ (r/σ)² with the given σ; Σ r²/s² = dof when from residuals
  double residual_rms = 0;  // sqrt(Σ r² / n), sensor unit (m/s² or deg/h)
  // With kResiduals: s = sqrt(Σ r²/(n − p)), sensor unit (NaN when dof = 0); else NaN.
  double residual_sigma = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> parameter_names;  // order of `covariance`
  std::vector<double> covariance;            // p × p, row-major, parameter units
};

struct AccelerometerEstimate {
  Vec3 bias_mps2{};
  Vec3 bias_mps2_uncertainty{};
  Mat3 scale_misalignment{};  // I + M_a
  Mat3 scale_misalignment_uncertainty{};
  Vec3 k2_per_mps2{};
  Vec3 k2_per_mps2_uncertainty{};
  AccelerometerErrorModel model() const { return {bias_mps2, scale_misalignment, k2_per_mps2}; }
};

struct GyroEstimate {
  Vec3 bias_dph{};
  Vec3 bias_dph_uncertainty{};
  Mat3 g_sensitivity_dph_per_g{};
  Mat3 g_sensitivity_dph_per_g_uncertainty{};
  // True: estimated below; false: fixed at `scale_misalignment_fixed` (not estimated).
  bool scale_misalignment_estimated = false;
  Mat3 scale_misalignment{};  // I + M_g when estimated
  Mat3 scale_misalignment_uncertainty{};
  Mat3 scale_misalignment_fixed = kIdentity3;  // when not estimated
  // The matrix the model uses: estimated or fixed.
  const Mat3& scale_misalignment_used() const {
    return scale_misalignment_estimated ? scale_misalignment : scale_misalignment_fixed;
  }
  GyroErrorModel model() const {
    return {bias_dph, scale_misalignment_used(), g_sensitivity_dph_per_g};
  }
};

// The inverse maps (output → truth); formulas in multiposition_model.h.
struct Compensation {
  Mat3 accel_inverse_scale_misalignment{};  // (I + M_a)⁻¹
  // First-order standard uncertainty of (I + M_a)⁻¹ from the fit covariance:
  // d(S⁻¹) = −S⁻¹·dS·S⁻¹.
  Mat3 accel_inverse_scale_misalignment_uncertainty{};
  Mat3 gyro_inverse_scale_misalignment{};              // (I + M_g)⁻¹ (of the matrix used)
  Mat3 gyro_inverse_scale_misalignment_uncertainty{};  // 0 when fixed
};

// A parameter combination the scheme cannot determine: adding t·direction to the listed
// parameters (JSON units: dimensionless, deg/h per g, ...) leaves every reference-driven
// output unchanged.
struct UnidentifiableCombination {
  std::string sensor;                   // "gyro" or "accelerometer"
  int axis = 0;                         // output axis 0..2 (x, y, z)
  std::vector<std::string> parameters;  // e.g. "gyro.scale_misalignment[0][2]"
  std::vector<double> direction;        // same order; max |component| = 1
  double relative_singular_value = 0;   // of the column-scaled design
  std::string handling;                 // what the fit did about it
};

struct PositionResidual {
  int position = 0;
  Vec3 f_reference_mps2{};
  Vec3 omega_reference_dph{};
  Vec3 f_residual_mps2{};  // measured − fitted model
  Vec3 omega_residual_dph{};
  Vec3 f_normalized_residual{};  // residual / σ (σ as used by the fit)
  Vec3 omega_normalized_residual{};
  double start_s = 0, duration_s = 0;  // the position's averaging interval as given
};

struct SolverSummary {
  bool converged = false;
  int iterations = 0;
  std::string termination;  // Ceres' termination type and message
  double initial_cost = 0;  // ½Σ(r/σ)² at the nominal start
  double final_cost = 0;
};

struct MultipositionResult {
  MultipositionOptions effective_options;
  double gravity_mps2 = 0;              // g used
  std::string gravity_source;           // "measured" or "WGS-84 normal gravity"
  double gravity_uncertainty_mps2 = 0;  // standard uncertainty of g as local gravity
  Vec3 earth_rate_enu_dph{};            // ω_ie in ENU used
  AccelerometerEstimate accelerometer;
  GyroEstimate gyro;
  Compensation compensation;
  std::vector<UnidentifiableCombination> unidentifiable;
  std::vector<PositionResidual> residuals;  // in input order
  std::vector<AxisFit> fits;                // accelerometer x, y, z, gyro x, y, z
  SolverSummary solver;
  // A budget for every estimated parameter (docs/methods.md §9.6): first the accelerometer
  // bias and scale factor (diagonal of I + M_a) of x, y, z and the gyro biases x, y, z, then
  // the accelerometer's off-diagonal I + M_a and K2, the gyro's I + M_g (when estimated) and
  // G. Components, in this order: fit covariance, gravity reference, table angle, site
  // latitude, table heading.
  std::vector<UncertaintyBudget> budgets;
  // The parameter of each budget (same order), as AxisFit::parameter_names spells it, e.g.
  // "accelerometer.bias_mps2[0]".
  std::vector<std::string> budget_parameters;
  std::vector<std::string> warnings;

  // The budget of `parameter`, or null.
  const UncertaintyBudget* FindBudget(std::string_view parameter) const;
};

// Errors: INVALID_ARGUMENT for invalid options; the wrong number of positions for the
// scheme; a position number out of range, duplicated or missing; a non-finite value or
// negative σ; σ given for some positions or axes only; an orientation mismatch (naming
// the position, the axis and what it reads); an accelerometer model the scheme cannot
// identify; a noise model that is invalid, or positions without a duration or whose
// intervals overlap when one is given. INTERNAL when Ceres fails or disagrees with the direct
// solution.
Result<MultipositionResult> AnalyzeMultiposition(const std::vector<PositionMeans>& positions,
                                                 const MultipositionOptions& options);

}  // namespace gyrocal::analysis
