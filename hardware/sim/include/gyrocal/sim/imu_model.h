// ImuModel: a simulated IMU (accelerometer and gyro triads) with the static error model
// of the multi-position calibration (docs/methods.md §9.3, docs/simulator.md "IMU grades"):
//
//   accelerometer  f̃ = b_a + (I + M_a)·f + K2 ∘ f² + b_BI,a(t) + n_a
//   gyro           ω̃ = b_g + (I + M_g)·ω + G·f/g_n + b_BI,g(t) + n_g
//
// Units: f in m/s², ω in deg/h, G in deg/h per g (g_n = 9.80665 m/s²), all body (fixture)
// frame. Per axis: n white, σ = N/sqrt(dt) per sample (N a density: m/s²/√Hz for the
// accelerometer, deg/√h for the gyro, σ_per_sample[deg/h] = 60·N/sqrt(dt)); b_BI a
// first-order Gauss–Markov process (noise.h) with stationary σ = 1.0760·B and correlation
// time tau_c_s, so that its Allan deviation peaks at 0.6643·B, the IEEE 952 floor of a
// bias instability B, at τ = 1.8926·tau_c_s (docs/simulator.md "Noise processes"). The
// default tau_c_s puts that peak at a 120 s dwell. The instability runs continuously from
// turn-on through every stop and transition (one sample stream), as in a real test.
//
// Randomness: streams DeriveSeed(seed, s) (random.h): s = 0..2 accelerometer white x..z,
// 3..5 accelerometer bias instability, 6..8 gyro white, 9..11 gyro bias instability
// (stable numbering). Each stream draws one Gaussian per sample, also when its σ is 0.
//
// Grades: DrawImu() draws a random truth for a grade (docs/simulator.md "IMU grades": each
// error term's scale as its 1σ; noise terms fixed per grade).
//
// Thread-safety: ImuModel is a value with mutable state; one object per thread.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/sim/noise.h"

namespace gyrocal::sim {

using Vec3d = std::array<double, 3>;
using Mat3d = std::array<Vec3d, 3>;  // row-major

inline constexpr double kStandardGravityMps2 = 9.80665;
// Stationary σ of a first-order Gauss–Markov per unit bias instability B: 0.66428/0.61736
// (IEEE 952 floor over the Gauss–Markov Allan peak, noise.h).
inline constexpr double kGaussMarkovSigmaPerBiasInstability = 0.6642824702679601 / 0.61736;
// τ at which a Gauss–Markov Allan deviation peaks, per correlation time (noise.h).
inline constexpr double kGaussMarkovPeakTauPerTauC = 1.8926;

struct ImuErrorParams {
  double sample_rate_hz = 100;  // Hz; > 0

  Vec3d accel_bias_mps2{};                                               // b_a
  Mat3d accel_scale_misalignment = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};  // I + M_a
  Vec3d accel_k2_per_mps2{};                                             // K2, 1/(m/s²)
  double accel_noise_density_mps2_per_sqrt_hz = 0;                       // N_a, m/s²/√Hz; >= 0
  double accel_bias_instability_mps2 = 0;                                // B_a, m/s²; >= 0

  Vec3d gyro_bias_dph{};                                                // b_g
  Mat3d gyro_scale_misalignment = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};  // I + M_g
  Mat3d gyro_g_sensitivity_dph_per_g{};                                 // G
  double gyro_arw_deg_per_sqrt_h = 0;                                   // N_g, deg/√h; >= 0
  double gyro_bias_instability_dph = 0;                                 // B_g, deg/h; >= 0

  // Gauss–Markov correlation time of both instabilities, s; > 0. Default: peak at 120 s.
  double bias_instability_tau_c_s = 120.0 / kGaussMarkovPeakTauPerTauC;

  // INVALID_ARGUMENT naming the first offending field.
  Status Validate() const;
};

struct ImuSample {
  Vec3d f_mps2{};
  Vec3d omega_dph{};
};

// The mean outputs of one stop.
struct StopMean {
  Vec3d f_mps2{};
  Vec3d omega_dph{};
  std::int64_t samples = 0;
};

class ImuModel {
 public:
  static Result<ImuModel> Create(const ImuErrorParams& params, std::uint64_t seed);

  // One sample for the true specific force (m/s²) and rate (deg/h), body axes.
  ImuSample Step(const Vec3d& f_true_mps2, const Vec3d& omega_true_dph);
  // A stop: round(settle_s·rate) samples discarded, then round(dwell_s·rate) averaged.
  // dwell must give >= 1 sample (CHECKed).
  StopMean Stop(const Vec3d& f_true_mps2, const Vec3d& omega_true_dph, double settle_s,
                double dwell_s);

  // Noise-free outputs (the sensor model without noise or instability).
  Vec3d AccelerometerOutput(const Vec3d& f_true_mps2) const;
  Vec3d GyroOutput(const Vec3d& omega_true_dph, const Vec3d& f_true_mps2) const;

  const ImuErrorParams& params() const { return params_; }

 private:
  ImuModel(const ImuErrorParams& params, std::uint64_t seed);
  ImuErrorParams params_;
  std::vector<WhiteNoise> white_;   // accel x..z, gyro x..z
  std::vector<GaussMarkov> drift_;  // accel x..z, gyro x..z
};

// Exact covariance of the stop means of one axis for `stops` consecutive stops of
// settle + dwell samples each (settle first), white noise σ_w per sample plus a stationary
// first-order Gauss–Markov (σ_gm, φ = exp(−dt/τc)), as ImuModel generates them:
//   C_ii = σ_w²/m + σ_gm²/m²·[m(1+φ)/(1−φ) − 2φ(1−φ^m)/(1−φ)²]
//   C_ij = σ_gm²/m²·φ^(s_j − s_i − (m−1))·((1 − φ^m)/(1 − φ))²,  s_i = start sample of stop i,
// m = dwell samples. Row-major stops × stops.
std::vector<double> StopMeanCovariance(int stops, std::int64_t settle_samples,
                                       std::int64_t dwell_samples, double white_sigma,
                                       double gm_sigma, double tau_c_s, double dt_s);

// Per-sample white-noise σ and Gauss–Markov σ of the model's axes (accel m/s², gyro deg/h).
double AccelWhiteSigmaPerSample(const ImuErrorParams& p);
double GyroWhiteSigmaPerSample(const ImuErrorParams& p);

enum class ImuGrade : int { kConsumerMems = 0, kTactical = 1, kNavigation = 2 };
// "consumer-mems", "tactical", "navigation".
std::string_view ImuGradeName(ImuGrade grade);

// 1σ scales of the random truth and the fixed noise terms of a grade.
struct ImuGradeSpec {
  double accel_bias_mps2 = 0;
  double accel_scale_factor = 0;      // relative (diagonal of M_a)
  double accel_misalignment_rad = 0;  // off-diagonal of M_a
  double accel_k2_per_mps2 = 0;
  double gyro_bias_dph = 0;
  double gyro_scale_factor = 0;
  double gyro_misalignment_rad = 0;
  double gyro_g_sensitivity_dph_per_g = 0;  // every entry of G
  double accel_noise_density_mps2_per_sqrt_hz = 0;
  double accel_bias_instability_mps2 = 0;
  double gyro_arw_deg_per_sqrt_h = 0;
  double gyro_bias_instability_dph = 0;
};
ImuGradeSpec GradeSpec(ImuGrade grade);

// A random truth of the grade: every error term N(0, scale²) independently, noise terms
// as the spec, 100 Hz. Deterministic in seed.
ImuErrorParams DrawImu(ImuGrade grade, std::uint64_t seed);

}  // namespace gyrocal::sim
