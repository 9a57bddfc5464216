#include "gyrocal/sim/imu_model.h"

#include <cmath>
#include <string>

#include "gyrocal/common/check.h"
#include "gyrocal/sim/random.h"

namespace gyrocal::sim {

namespace {

constexpr double kMicroG = 1e-6 * kStandardGravityMps2;  // m/s²
constexpr double kMilliG = 1e-3 * kStandardGravityMps2;
constexpr double kPpm = 1e-6;
constexpr double kSecondsPerHourSqrt = 60.0;  // sqrt(3600 s/h): deg/√h → deg/h·√s

bool Finite(const Vec3d& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}
bool Finite(const Mat3d& m) { return Finite(m[0]) && Finite(m[1]) && Finite(m[2]); }

Vec3d Mul(const Mat3d& m, const Vec3d& v) {
  Vec3d r{};
  for (int i = 0; i < 3; ++i) r[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
  return r;
}

}  // namespace

Status ImuErrorParams::Validate() const {
  if (!(std::isfinite(sample_rate_hz) && sample_rate_hz > 0)) {
    return InvalidArgumentError("sample_rate_hz must be positive");
  }
  if (!Finite(accel_bias_mps2) || !Finite(accel_scale_misalignment) || !Finite(accel_k2_per_mps2) ||
      !Finite(gyro_bias_dph) || !Finite(gyro_scale_misalignment) ||
      !Finite(gyro_g_sensitivity_dph_per_g)) {
    return InvalidArgumentError("IMU error terms must be finite");
  }
  for (const auto& [v, name] :
       {std::pair{accel_noise_density_mps2_per_sqrt_hz, "accel_noise_density_mps2_per_sqrt_hz"},
        {accel_bias_instability_mps2, "accel_bias_instability_mps2"},
        {gyro_arw_deg_per_sqrt_h, "gyro_arw_deg_per_sqrt_h"},
        {gyro_bias_instability_dph, "gyro_bias_instability_dph"}}) {
    if (!(std::isfinite(v) && v >= 0)) {
      return InvalidArgumentError(std::string(name) + " must be finite and >= 0");
    }
  }
  if (!(std::isfinite(bias_instability_tau_c_s) && bias_instability_tau_c_s > 0)) {
    return InvalidArgumentError("bias_instability_tau_c_s must be positive");
  }
  return Status();
}

double AccelWhiteSigmaPerSample(const ImuErrorParams& p) {
  return p.accel_noise_density_mps2_per_sqrt_hz * std::sqrt(p.sample_rate_hz);
}
double GyroWhiteSigmaPerSample(const ImuErrorParams& p) {
  return p.gyro_arw_deg_per_sqrt_h * kSecondsPerHourSqrt * std::sqrt(p.sample_rate_hz);
}

Result<ImuModel> ImuModel::Create(const ImuErrorParams& params, std::uint64_t seed) {
  GYROCAL_RETURN_IF_ERROR(params.Validate());
  return ImuModel(params, seed);
}

ImuModel::ImuModel(const ImuErrorParams& p, std::uint64_t seed) : params_(p) {
  const double dt = 1.0 / p.sample_rate_hz;
  const double sa = AccelWhiteSigmaPerSample(p), sg = GyroWhiteSigmaPerSample(p);
  const double ga = kGaussMarkovSigmaPerBiasInstability * p.accel_bias_instability_mps2;
  const double gg = kGaussMarkovSigmaPerBiasInstability * p.gyro_bias_instability_dph;
  for (int i = 0; i < 3; ++i) white_.emplace_back(sa, DeriveSeed(seed, i));
  for (int i = 0; i < 3; ++i) white_.emplace_back(sg, DeriveSeed(seed, 6 + i));
  for (int i = 0; i < 3; ++i) {
    drift_.emplace_back(ga, p.bias_instability_tau_c_s, dt, DeriveSeed(seed, 3 + i));
  }
  for (int i = 0; i < 3; ++i) {
    drift_.emplace_back(gg, p.bias_instability_tau_c_s, dt, DeriveSeed(seed, 9 + i));
  }
}

Vec3d ImuModel::AccelerometerOutput(const Vec3d& f) const {
  const Vec3d sf = Mul(params_.accel_scale_misalignment, f);
  Vec3d out{};
  for (int i = 0; i < 3; ++i) {
    out[i] = params_.accel_bias_mps2[i] + sf[i] + params_.accel_k2_per_mps2[i] * f[i] * f[i];
  }
  return out;
}

Vec3d ImuModel::GyroOutput(const Vec3d& w, const Vec3d& f) const {
  const Vec3d sw = Mul(params_.gyro_scale_misalignment, w);
  const Vec3d f_g = {f[0] / kStandardGravityMps2, f[1] / kStandardGravityMps2,
                     f[2] / kStandardGravityMps2};
  const Vec3d gf = Mul(params_.gyro_g_sensitivity_dph_per_g, f_g);
  Vec3d out{};
  for (int i = 0; i < 3; ++i) out[i] = params_.gyro_bias_dph[i] + sw[i] + gf[i];
  return out;
}

ImuSample ImuModel::Step(const Vec3d& f, const Vec3d& w) {
  ImuSample s{AccelerometerOutput(f), GyroOutput(w, f)};
  for (int i = 0; i < 3; ++i) {
    s.f_mps2[i] += drift_[i].Next() + white_[i].Next();
    s.omega_dph[i] += drift_[3 + i].Next() + white_[3 + i].Next();
  }
  return s;
}

StopMean ImuModel::Stop(const Vec3d& f, const Vec3d& w, double settle_s, double dwell_s) {
  const auto settle = static_cast<std::int64_t>(std::llround(settle_s * params_.sample_rate_hz));
  const auto dwell = static_cast<std::int64_t>(std::llround(dwell_s * params_.sample_rate_hz));
  GYROCAL_CHECK(dwell >= 1 && settle >= 0, "ImuModel::Stop: dwell must give at least one sample");
  for (std::int64_t k = 0; k < settle; ++k) Step(f, w);
  // The noise-free part is constant over the stop: average the noise only, then add it,
  // so the mean keeps full precision whatever the bias size.
  Vec3d sum_f{}, sum_w{};
  for (std::int64_t k = 0; k < dwell; ++k) {
    for (int i = 0; i < 3; ++i) {
      sum_f[i] += drift_[i].Next() + white_[i].Next();
      sum_w[i] += drift_[3 + i].Next() + white_[3 + i].Next();
    }
  }
  StopMean m{AccelerometerOutput(f), GyroOutput(w, f), dwell};
  for (int i = 0; i < 3; ++i) {
    m.f_mps2[i] += sum_f[i] / static_cast<double>(dwell);
    m.omega_dph[i] += sum_w[i] / static_cast<double>(dwell);
  }
  return m;
}

std::vector<double> StopMeanCovariance(int stops, std::int64_t settle, std::int64_t m,
                                       double white_sigma, double gm_sigma, double tau_c_s,
                                       double dt_s) {
  GYROCAL_CHECK(stops >= 1 && m >= 1 && settle >= 0, "StopMeanCovariance: bad schedule");
  const double phi = std::exp(-dt_s / tau_c_s);
  const double md = static_cast<double>(m);
  const double one_m_phi = -std::expm1(-dt_s / tau_c_s);        // 1 − φ without cancellation
  const double one_m_phim = -std::expm1(-md * dt_s / tau_c_s);  // 1 − φ^m
  const double geo = one_m_phim / one_m_phi;                    // Σ_{l<m} φ^l
  const double diag_gm =
      gm_sigma * gm_sigma / (md * md) *
      (md * (1 + phi) / one_m_phi - 2 * phi * one_m_phim / (one_m_phi * one_m_phi));
  const double diag = white_sigma * white_sigma / md + diag_gm;
  std::vector<double> c(static_cast<std::size_t>(stops) * static_cast<std::size_t>(stops));
  const std::int64_t period = settle + m;
  for (int i = 0; i < stops; ++i) {
    for (int j = 0; j < stops; ++j) {
      double v = diag;
      if (i != j) {
        const std::int64_t lag = std::abs(j - i) * period;  // s_j − s_i
        v = gm_sigma * gm_sigma / (md * md) *
            std::exp(-static_cast<double>(lag - (m - 1)) * dt_s / tau_c_s) * geo * geo;
      }
      c[static_cast<std::size_t>(i * stops + j)] = v;
    }
  }
  return c;
}

std::string_view ImuGradeName(ImuGrade grade) {
  switch (grade) {
    case ImuGrade::kConsumerMems:
      return "consumer-mems";
    case ImuGrade::kTactical:
      return "tactical";
    case ImuGrade::kNavigation:
      return "navigation";
  }
  return "?";
}

// Truth scales (docs/simulator.md "IMU grades"): [MC] those of the reference Monte Carlo
// (docs/validation.md §6.2) where it gives one (accelerometer bias, SF, misalignment; gyro
// ARW and B); the rest the middle of the grade's typical range (geometric where it spans a
// decade). Accelerometer noise terms are chosen in their ranges so that the reference's
// predicted accelerometer bias error follows from σ_pos (docs/methods.md §9.5).
ImuGradeSpec GradeSpec(ImuGrade grade) {
  ImuGradeSpec s;
  switch (grade) {
    case ImuGrade::kConsumerMems:
      s.accel_bias_mps2 = 30 * kMilliG;                        // [MC]
      s.accel_scale_factor = 0.01;                             // [MC] 1 %
      s.accel_misalignment_rad = 10e-3;                        // [MC] 10 mrad
      s.accel_k2_per_mps2 = 1e-3 / kStandardGravityMps2;       // 1000 µg/g² (0.5 %FS class)
      s.gyro_bias_dph = 0.3 * 3600;                            // 0.1–1 deg/s after trim
      s.gyro_scale_factor = 0.01;                              // 0.1–3 %
      s.gyro_misalignment_rad = 10e-3;                         // 5–20 mrad
      s.gyro_g_sensitivity_dph_per_g = 0.03 * 3600;            // 0.01–0.1 deg/s/g
      s.accel_noise_density_mps2_per_sqrt_hz = 250 * kMicroG;  // 150–400 µg/√Hz
      s.accel_bias_instability_mps2 = 50 * kMicroG;            // 20–100 µg
      s.gyro_arw_deg_per_sqrt_h = 0.3;                         // [MC]
      s.gyro_bias_instability_dph = 5;                         // [MC]
      break;
    case ImuGrade::kTactical:
      s.accel_bias_mps2 = 300 * kMicroG;                      // [MC]
      s.accel_scale_factor = 300e-6;                          // [MC]
      s.accel_misalignment_rad = 0.3e-3;                      // [MC]
      s.accel_k2_per_mps2 = 30e-6 / kStandardGravityMps2;     // 10–50 µg/g²
      s.gyro_bias_dph = 1.5;                                  // 0.5–3 deg/h
      s.gyro_scale_factor = 300 * kPpm;                       // 100–500 ppm
      s.gyro_misalignment_rad = 0.3e-3;                       // 0.1–1 mrad
      s.gyro_g_sensitivity_dph_per_g = 0.3;                   // 0.1–1 deg/h/g
      s.accel_noise_density_mps2_per_sqrt_hz = 50 * kMicroG;  // 30–80 µg/√Hz
      s.accel_bias_instability_mps2 = 25 * kMicroG;           // 10–50 µg
      s.gyro_arw_deg_per_sqrt_h = 0.05;                       // [MC]
      s.gyro_bias_instability_dph = 0.5;                      // [MC]
      break;
    case ImuGrade::kNavigation:
      s.accel_bias_mps2 = 25 * kMicroG;                        // [MC]
      s.accel_scale_factor = 100e-6;                           // [MC]
      s.accel_misalignment_rad = 0.1e-3;                       // [MC]
      s.accel_k2_per_mps2 = 20e-6 / kStandardGravityMps2;      // 10–30 µg/g²
      s.gyro_bias_dph = 0.003;                                 // 0.002–0.005 deg/h
      s.gyro_scale_factor = 3 * kPpm;                          // 1–5 ppm
      s.gyro_misalignment_rad = 25e-6;                         // 2–10″ after compensation
      s.gyro_g_sensitivity_dph_per_g = 0.001;                  // ≤ 0.001 deg/h/g
      s.accel_noise_density_mps2_per_sqrt_hz = 7.5 * kMicroG;  // 5–10 µg/√Hz
      s.accel_bias_instability_mps2 = 3 * kMicroG;             // 1–5 µg
      s.gyro_arw_deg_per_sqrt_h = 0.002;                       // [MC]
      s.gyro_bias_instability_dph = 0.003;                     // [MC]
      break;
  }
  return s;
}

ImuErrorParams DrawImu(ImuGrade grade, std::uint64_t seed) {
  const ImuGradeSpec s = GradeSpec(grade);
  Rng rng(DeriveSeed(seed, 100));  // truth draws: a stream apart from the model's
  ImuErrorParams p;
  p.sample_rate_hz = 100;
  for (int i = 0; i < 3; ++i) p.accel_bias_mps2[i] = s.accel_bias_mps2 * rng.Gaussian();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      p.accel_scale_misalignment[i][j] =
          (i == j ? 1.0 : 0.0) +
          (i == j ? s.accel_scale_factor : s.accel_misalignment_rad) * rng.Gaussian();
    }
  }
  for (int i = 0; i < 3; ++i) p.accel_k2_per_mps2[i] = s.accel_k2_per_mps2 * rng.Gaussian();
  for (int i = 0; i < 3; ++i) p.gyro_bias_dph[i] = s.gyro_bias_dph * rng.Gaussian();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      p.gyro_scale_misalignment[i][j] =
          (i == j ? 1.0 : 0.0) +
          (i == j ? s.gyro_scale_factor : s.gyro_misalignment_rad) * rng.Gaussian();
    }
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      p.gyro_g_sensitivity_dph_per_g[i][j] = s.gyro_g_sensitivity_dph_per_g * rng.Gaussian();
    }
  }
  p.accel_noise_density_mps2_per_sqrt_hz = s.accel_noise_density_mps2_per_sqrt_hz;
  p.accel_bias_instability_mps2 = s.accel_bias_instability_mps2;
  p.gyro_arw_deg_per_sqrt_h = s.gyro_arw_deg_per_sqrt_h;
  p.gyro_bias_instability_dph = s.gyro_bias_instability_dph;
  return p;
}

}  // namespace gyrocal::sim
