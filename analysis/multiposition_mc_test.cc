// Seeded Monte Carlo of the 16-position fit on simulated consumer-MEMS, tactical and
// navigation-grade IMUs (hardware/sim ImuModel: white noise + first-order Gauss–Markov bias
// instability running through the whole test, 100 Hz, 10 s settling + 120 s per stop), as
// in the reference Monte Carlo of docs/validation.md §6.2. Per run the truth is a fresh
// draw of the grade.
//
// Two questions, each with its own statistics:
// 1. Are the errors what the estimator's linear map predicts? The fit is θ̂ = A·y, so with
//    the exact covariance Σ of the stop means (sim::StopMeanCovariance: white + GM,
//    correlated across stops) the estimate's covariance is exactly A·Σ·Aᵀ. Normalised
//    errors z = e/σ_exact are N(0, 1), so the mean of z² over a group of ν independent
//    values is χ²_ν/ν. The band is its two-sided α = 1e-4 quantiles (boost::math), with ν
//    the number of independent rows in the group (R runs × 3 axes): parameters of one
//    output axis share noise and are correlated, so counting them all would make the band
//    too narrow; counting rows only is conservative. 12 groups × 3 grades at α = 1e-4:
//    a correct implementation fails with probability < 0.4 %.
//    The fit's own reported σ assumes independent stops (σ_pos, docs/methods.md §9.5); the
//    ratio σ_exact/σ_reported is printed and, for the biases, bounded by the reference
//    Monte Carlo's observation that the correlated instability makes errors 1.1–1.9× the
//    independent-stop prediction (kMaxBiasInflation).
// 2. Are the RMS errors near the reference Monte Carlo's? Its acceptance rule:
//    RMS ≤ 1.5 × its RMS (the upper end of each stated range).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <cstdio>
#include <string>

#include "gyrocal/analysis/earth.h"
#include "gyrocal/analysis/multiposition.h"
#include "gyrocal/sim/random.h"
#include "multiposition_test_util.h"

namespace gyrocal::analysis {
namespace {

constexpr int kRuns = 20;  // per grade
constexpr double kLat = 45.0, kHeight = 100.0;
constexpr double kSettleS = 10, kDwellS = 120;
constexpr double kAlpha = 1e-4;          // two-sided, per group
constexpr double kRmsRule = 1.5;         // docs/validation.md §6.2, acceptance rule
constexpr double kMaxBiasInflation = 2;  // docs/validation.md §6.2: 1.1–1.9×
constexpr double kMicroG = 1e-6 * kStandardGravityMps2;
constexpr double kArcsec = M_PI / (180 * 3600);

struct Target {  // docs/validation.md §6.2, upper end of each range (16 positions, 120 s/stop)
  double acc_bias_ug, acc_sf_ppm, acc_misal_arcsec, acc_k2_ug_per_g2, gyro_bias_dph,
      gyro_g_dph_per_g;
};

// Accumulates e², (e/σ_exact)², (σ_exact/σ_reported) per parameter group.
struct Group {
  std::string name;
  double ss = 0, zz = 0, inflation_sum = 0;
  int n = 0;
  int rows_per_run = 3;  // independent rows per run (see file comment)
  void Add(double e, double s_exact, double s_rep) {
    ss += e * e;
    zz += (e / s_exact) * (e / s_exact);
    inflation_sum += s_exact / s_rep;
    ++n;
  }
  double Rms() const { return std::sqrt(ss / n); }
  double ZRms() const { return std::sqrt(zz / n); }
  double Inflation() const { return inflation_sum / n; }
};

void ExpectChiSquareBand(const Group& g, int runs) {
  const double nu = static_cast<double>(g.rows_per_run * runs);
  boost::math::chi_squared chi(nu);
  const double lo = std::sqrt(boost::math::quantile(chi, kAlpha / 2) / nu);
  const double hi = std::sqrt(boost::math::quantile(chi, 1 - kAlpha / 2) / nu);
  EXPECT_GE(g.ZRms(), lo) << g.name;
  EXPECT_LE(g.ZRms(), hi) << g.name;
}

// A (p × n) of uniform-weight least squares for design X: (XᵀX)⁻¹Xᵀ.
Eigen::MatrixXd Estimator(const Eigen::MatrixXd& x) {
  return x.completeOrthogonalDecomposition().pseudoInverse();
}

void RunGrade(sim::ImuGrade grade, const Target& target) {
  const double g = NormalGravityMps2(kLat, kHeight);
  const int n = 16;
  const sim::ImuGradeSpec spec = sim::GradeSpec(grade);
  // σ_pos of docs/methods.md §9.5 (no RRW in the model): the σ a lab takes from the Allan
  // deviation at the dwell time.
  const double sa = std::hypot(spec.accel_noise_density_mps2_per_sqrt_hz / std::sqrt(kDwellS),
                               0.6643 * spec.accel_bias_instability_mps2);
  const double sg = std::hypot(spec.gyro_arw_deg_per_sqrt_h * 60 / std::sqrt(kDwellS),
                               0.6643 * spec.gyro_bias_instability_dph);
  // Exact covariance of the stop means of one axis, and the estimators' exact covariances.
  sim::ImuErrorParams p0 = sim::DrawImu(grade, 0);
  const double dt = 1 / p0.sample_rate_hz;
  auto cov = [&](double white, double b) {
    const std::vector<double> c = sim::StopMeanCovariance(
        n, std::llround(kSettleS / dt), std::llround(kDwellS / dt), white,
        sim::kGaussMarkovSigmaPerBiasInstability * b, p0.bias_instability_tau_c_s, dt);
    return Eigen::MatrixXd(
        Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(c.data(), n, n));
  };
  const Eigen::MatrixXd cov_a =
      cov(sim::AccelWhiteSigmaPerSample(p0), spec.accel_bias_instability_mps2);
  const Eigen::MatrixXd cov_g =
      cov(sim::GyroWhiteSigmaPerSample(p0), spec.gyro_bias_instability_dph);
  std::vector<PositionReference> refs;
  for (int k = 1; k <= n; ++k) refs.push_back(ReferenceAt(k, kLat, 0, g));
  std::array<Eigen::MatrixXd, 3> acc_exact;
  for (int i = 0; i < 3; ++i) {
    Eigen::MatrixXd x(n, 5);
    for (int k = 0; k < n; ++k) {
      const Vec3& f = refs[k].f_body_mps2;
      x.row(k) << 1, f[0], f[1], f[2], f[i] * f[i];
    }
    const Eigen::MatrixXd a = Estimator(x);
    acc_exact[i] = a * cov_a * a.transpose();
  }
  Eigen::MatrixXd xg(n, 4), xfull(n, 7);
  for (int k = 0; k < n; ++k) {
    const Vec3& f = refs[k].f_body_mps2;
    const Vec3& w = refs[k].omega_body_dph;
    xg.row(k) << 1, f[0] / kStandardGravityMps2, f[1] / kStandardGravityMps2,
        f[2] / kStandardGravityMps2;
    xfull.row(k) << 1, w[0], w[1], w[2], xg.row(k).tail(3);
  }
  const Eigen::MatrixXd ag = Estimator(xg), afull = Estimator(xfull);
  const Eigen::MatrixXd gyro_exact = ag * cov_g * ag.transpose();
  const Eigen::MatrixXd full_exact = afull * cov_g * afull.transpose();

  Group acc_bias{"accelerometer bias"}, acc_sf{"accelerometer scale factor"},
      acc_mis{"accelerometer misalignment"}, acc_k2{"accelerometer K2"}, gyr_bias{"gyro bias"},
      gyr_g{"gyro g-sensitivity"}, full_bias{"gyro bias (M_g estimated)"},
      full_sf{"gyro scale factor (M_g estimated)"}, full_mis{"gyro misalignment (M_g estimated)"},
      full_g{"gyro g-sensitivity (M_g estimated)"};
  for (int run = 0; run < kRuns; ++run) {
    const std::uint64_t seed = 1000 * (static_cast<int>(grade) + 1) + run;
    const sim::ImuErrorParams t = sim::DrawImu(grade, seed);
    sim::ImuModel imu = *sim::ImuModel::Create(t, seed);
    const auto pos = testing::SimulatePositions(imu, MultipositionScheme::kSixteenPosition, kLat, 0,
                                                g, {kSettleS, kDwellS});
    MultipositionOptions o;
    o.latitude_deg = kLat;
    o.height_m = kHeight;
    o.accel_sigma_mps2 = {sa, sa, sa};
    o.gyro_sigma_dph = {sg, sg, sg};
    // As the reference Monte Carlo: gyro bias + G with M_g from a rate test (here: the truth).
    o.gyro_scale_misalignment = GyroScaleMisalignmentMode::kFixed;
    o.gyro_scale_misalignment_fixed = t.gyro_scale_misalignment;
    Result<MultipositionResult> r = AnalyzeMultiposition(pos, o);
    ASSERT_TRUE(r.ok()) << r.status();
    o.gyro_scale_misalignment = GyroScaleMisalignmentMode::kEstimateIfIdentifiable;
    Result<MultipositionResult> rf = AnalyzeMultiposition(pos, o);
    ASSERT_TRUE(rf.ok()) << rf.status();
    ASSERT_TRUE(rf->gyro.scale_misalignment_estimated);
    const AccelerometerEstimate& a = r->accelerometer;
    const GyroEstimate& gy = r->gyro;
    for (int i = 0; i < 3; ++i) {
      const Eigen::MatrixXd& c = acc_exact[i];
      acc_bias.Add(a.bias_mps2[i] - t.accel_bias_mps2[i], std::sqrt(c(0, 0)),
                   a.bias_mps2_uncertainty[i]);
      for (int j = 0; j < 3; ++j) {
        Group& grp = i == j ? acc_sf : acc_mis;
        grp.Add(a.scale_misalignment[i][j] - t.accel_scale_misalignment[i][j],
                std::sqrt(c(1 + j, 1 + j)), a.scale_misalignment_uncertainty[i][j]);
      }
      acc_k2.Add(a.k2_per_mps2[i] - t.accel_k2_per_mps2[i], std::sqrt(c(4, 4)),
                 a.k2_per_mps2_uncertainty[i]);
      gyr_bias.Add(gy.bias_dph[i] - t.gyro_bias_dph[i], std::sqrt(gyro_exact(0, 0)),
                   gy.bias_dph_uncertainty[i]);
      for (int j = 0; j < 3; ++j) {
        gyr_g.Add(gy.g_sensitivity_dph_per_g[i][j] - t.gyro_g_sensitivity_dph_per_g[i][j],
                  std::sqrt(gyro_exact(1 + j, 1 + j)),
                  gy.g_sensitivity_dph_per_g_uncertainty[i][j]);
      }
      const GyroEstimate& fg = rf->gyro;
      full_bias.Add(fg.bias_dph[i] - t.gyro_bias_dph[i], std::sqrt(full_exact(0, 0)),
                    fg.bias_dph_uncertainty[i]);
      for (int j = 0; j < 3; ++j) {
        Group& grp = i == j ? full_sf : full_mis;
        grp.Add(fg.scale_misalignment[i][j] - t.gyro_scale_misalignment[i][j],
                std::sqrt(full_exact(1 + j, 1 + j)), fg.scale_misalignment_uncertainty[i][j]);
        full_g.Add(fg.g_sensitivity_dph_per_g[i][j] - t.gyro_g_sensitivity_dph_per_g[i][j],
                   std::sqrt(full_exact(4 + j, 4 + j)),
                   fg.g_sensitivity_dph_per_g_uncertainty[i][j]);
      }
    }
  }
  const char* name = sim::ImuGradeName(grade).data();
  std::printf(
      "%s (%d runs)   RMS error (target x%.1f)   e/sigma_exact RMS   sigma_exact/sigma_reported\n",
      name, kRuns, kRmsRule);
  auto row = [&](const Group& grp, double scale, const char* unit, double tgt) {
    std::printf("  %-38s %10.4g %-9s (%8.4g)  %6.3f  %6.3f\n", grp.name.c_str(), grp.Rms() / scale,
                unit, tgt, grp.ZRms(), grp.Inflation());
  };
  row(acc_bias, kMicroG, "ug", target.acc_bias_ug);
  row(acc_sf, 1e-6, "ppm", target.acc_sf_ppm);
  row(acc_mis, kArcsec, "arcsec", target.acc_misal_arcsec);
  row(acc_k2, kMicroG / (kStandardGravityMps2 * kStandardGravityMps2), "ug/g^2",
      target.acc_k2_ug_per_g2);
  row(gyr_bias, 1, "deg/h", target.gyro_bias_dph);
  row(gyr_g, 1, "deg/h/g", target.gyro_g_dph_per_g);
  row(full_bias, 1, "deg/h", NAN);
  row(full_sf, 1e-6, "ppm", NAN);
  row(full_mis, 1e-6, "urad", NAN);
  row(full_g, 1, "deg/h/g", NAN);
  for (const Group* grp : {&acc_bias, &acc_sf, &acc_mis, &acc_k2, &gyr_bias, &gyr_g, &full_bias,
                           &full_sf, &full_mis, &full_g}) {
    ExpectChiSquareBand(*grp, kRuns);
  }
  EXPECT_LE(acc_bias.Rms() / kMicroG, kRmsRule * target.acc_bias_ug);
  EXPECT_LE(acc_sf.Rms() / 1e-6, kRmsRule * target.acc_sf_ppm);
  EXPECT_LE(acc_mis.Rms() / kArcsec, kRmsRule * target.acc_misal_arcsec);
  EXPECT_LE(acc_k2.Rms() / (kMicroG / (kStandardGravityMps2 * kStandardGravityMps2)),
            kRmsRule * target.acc_k2_ug_per_g2);
  EXPECT_LE(gyr_bias.Rms(), kRmsRule * target.gyro_bias_dph);
  EXPECT_LE(gyr_g.Rms(), kRmsRule * target.gyro_g_dph_per_g);
  // Correlated instability: the reported (independent-stop) σ of the biases is low by at
  // most the factor the reference Monte Carlo observed, and never high.
  for (const Group* grp : {&acc_bias, &gyr_bias}) {
    EXPECT_GE(grp->Inflation(), 1.0) << grp->name;
    EXPECT_LE(grp->Inflation(), kMaxBiasInflation) << grp->name;
  }
}

// With a noise model of every channel the fit's σ covers the errors of correlated stops.
// A tactical IMU (white noise + its Gauss–Markov instability, ImuModel) plus a rate random
// walk this test adds to every channel, through 16 stops of 120 s, each after a 5 s move
// and 10 s of settling during which the noise runs on. 10 Hz keeps the 200 runs fast: the
// mean of m samples of white noise has σ_w²/m = N²/T exactly, and the sampled Gauss–Markov
// and random walk differ from their continuous forms by O(dt/T_c) = 2e-3.
// The fit weights the stops equally (no σ given, as the multiposition job) and takes its
// covariance from the noise models (stop_noise.h): z = e/σ_reported is then N(0, 1), and
// the RMS of z over a group of ν independent values is within ±1/√(2ν) (1σ) of 1; the band
// is 3× that, with ν the independent rows (runs × 3 axes, as ExpectChiSquareBand). The same
// data without the noise models (today's independent stops, σ from the residuals) must
// fall outside that band for the biases, which the correlated instability and random walk
// leave under-covered.
TEST(MultipositionMonteCarloTest, NoiseModelCoversCorrelatedStops) {
  constexpr int kModelRuns = 200;
  constexpr double kRate = 10, kMoveS = 5, kSettle = 10, kDwell = 120;
  constexpr double kBandSigmas = 3;
  // Random walks of the size of the tactical instabilities over the ~2200 s test:
  // K·√2200 s ≈ 0.24 deg/h (gyro, 0.3 deg/h/√h) and 23 µg (accelerometer).
  constexpr double kGyroRrwDphPerSqrtS = 0.3 / 60;
  constexpr double kAccelRrwMps2PerSqrtS = 5e-6;
  const double g = NormalGravityMps2(kLat, kHeight);
  const sim::ImuGradeSpec spec = sim::GradeSpec(sim::ImuGrade::kTactical);
  struct Z {
    std::string name;
    double zz_model = 0, zz_plain = 0;
    int n = 0;
    void Add(double e, double u_model, double u_plain) {
      zz_model += (e / u_model) * (e / u_model);
      zz_plain += (e / u_plain) * (e / u_plain);
      ++n;
    }
  };
  std::vector<Z> groups = {{"accelerometer bias"},
                           {"accelerometer scale factor"},
                           {"accelerometer misalignment"},
                           {"accelerometer K2"},
                           {"gyro bias"},
                           {"gyro scale factor"},
                           {"gyro misalignment"},
                           {"gyro g-sensitivity"}};
  for (int run = 0; run < kModelRuns; ++run) {
    const std::uint64_t seed = 7000 + run;
    sim::ImuErrorParams t = sim::DrawImu(sim::ImuGrade::kTactical, seed);
    t.sample_rate_hz = kRate;
    sim::ImuModel imu = *sim::ImuModel::Create(t, seed);
    sim::Rng rng(sim::DeriveSeed(seed, 99));
    const double dt = 1 / kRate, step_a = kAccelRrwMps2PerSqrtS * std::sqrt(dt),
                 step_g = kGyroRrwDphPerSqrtS * std::sqrt(dt);
    Vec3 rw_a{}, rw_g{};  // 0 at the first averaged sample: the bias is the one there
    bool started = false;
    std::vector<PositionMeans> pos;
    for (int k = 1; k <= 16; ++k) {
      const PositionReference r = ReferenceAt(k, kLat, 0, g);
      const sim::StopMean m = imu.Stop(r.f_body_mps2, r.omega_body_dph, kMoveS + kSettle, kDwell);
      PositionMeans pm;
      pm.position = k;
      pm.f_mps2 = m.f_mps2;
      pm.omega_dph = m.omega_dph;
      pm.start_s = (k - 1) * (kMoveS + kSettle + kDwell) + kMoveS + kSettle;
      pm.duration_s = static_cast<double>(m.samples) * dt;
      const auto gap = std::llround((kMoveS + kSettle) / dt);
      for (std::int64_t q = 0; started && q < gap; ++q) {
        for (int i = 0; i < 3; ++i) {
          rw_a[i] += step_a * rng.Gaussian();
          rw_g[i] += step_g * rng.Gaussian();
        }
      }
      started = true;
      Vec3 sum_a{}, sum_g{};
      for (std::int64_t q = 0; q < m.samples; ++q) {
        for (int i = 0; i < 3; ++i) {
          sum_a[i] += rw_a[i];
          sum_g[i] += rw_g[i];
          rw_a[i] += step_a * rng.Gaussian();
          rw_g[i] += step_g * rng.Gaussian();
        }
      }
      for (int i = 0; i < 3; ++i) {
        pm.f_mps2[i] += sum_a[i] / static_cast<double>(m.samples);
        pm.omega_dph[i] += sum_g[i] / static_cast<double>(m.samples);
      }
      pos.push_back(pm);
    }
    MultipositionOptions o;
    o.latitude_deg = kLat;
    o.height_m = kHeight;
    Result<MultipositionResult> plain = AnalyzeMultiposition(pos, o);
    for (int i = 0; i < 3; ++i) {
      o.accel_noise[i] = {.white = spec.accel_noise_density_mps2_per_sqrt_hz,
                          .bias_instability = spec.accel_bias_instability_mps2,
                          .correlation_time_s = t.bias_instability_tau_c_s,
                          .rate_random_walk = kAccelRrwMps2PerSqrtS,
                          .source = "test"};
      o.gyro_noise[i] = {.white = 60 * spec.gyro_arw_deg_per_sqrt_h,
                         .bias_instability = spec.gyro_bias_instability_dph,
                         .correlation_time_s = t.bias_instability_tau_c_s,
                         .rate_random_walk = kGyroRrwDphPerSqrtS,
                         .source = "test"};
    }
    Result<MultipositionResult> model = AnalyzeMultiposition(pos, o);
    ASSERT_TRUE(plain.ok() && model.ok()) << model.status();
    ASSERT_TRUE(model->gyro.scale_misalignment_estimated);
    const AccelerometerEstimate &a = model->accelerometer, &ap = plain->accelerometer;
    const GyroEstimate &gy = model->gyro, &gp = plain->gyro;
    for (int i = 0; i < 3; ++i) {
      groups[0].Add(a.bias_mps2[i] - t.accel_bias_mps2[i], a.bias_mps2_uncertainty[i],
                    ap.bias_mps2_uncertainty[i]);
      groups[3].Add(a.k2_per_mps2[i] - t.accel_k2_per_mps2[i], a.k2_per_mps2_uncertainty[i],
                    ap.k2_per_mps2_uncertainty[i]);
      groups[4].Add(gy.bias_dph[i] - t.gyro_bias_dph[i], gy.bias_dph_uncertainty[i],
                    gp.bias_dph_uncertainty[i]);
      for (int j = 0; j < 3; ++j) {
        groups[i == j ? 1 : 2].Add(a.scale_misalignment[i][j] - t.accel_scale_misalignment[i][j],
                                   a.scale_misalignment_uncertainty[i][j],
                                   ap.scale_misalignment_uncertainty[i][j]);
        groups[i == j ? 5 : 6].Add(gy.scale_misalignment[i][j] - t.gyro_scale_misalignment[i][j],
                                   gy.scale_misalignment_uncertainty[i][j],
                                   gp.scale_misalignment_uncertainty[i][j]);
        groups[7].Add(gy.g_sensitivity_dph_per_g[i][j] - t.gyro_g_sensitivity_dph_per_g[i][j],
                      gy.g_sensitivity_dph_per_g_uncertainty[i][j],
                      gp.g_sensitivity_dph_per_g_uncertainty[i][j]);
      }
    }
    if (run == 0) {
      EXPECT_THAT(model->warnings,
                  ::testing::Not(::testing::Contains(::testing::HasSubstr("independent"))));
    }
  }
  const double nu = 3.0 * kModelRuns;
  const double half_band = kBandSigmas / std::sqrt(2 * nu);
  std::printf("tactical + RRW, %d runs: RMS of e/sigma (band 1 +- %.3f)\n", kModelRuns, half_band);
  std::printf("  %-28s %12s %14s\n", "", "noise model", "independent");
  for (const Z& z : groups) {
    const double model = std::sqrt(z.zz_model / z.n), plain = std::sqrt(z.zz_plain / z.n);
    std::printf("  %-28s %12.3f %14.3f\n", z.name.c_str(), model, plain);
    EXPECT_NEAR(model, 1.0, half_band) << z.name;
  }
  for (const int b : {0, 4}) {
    EXPECT_GT(std::sqrt(groups[b].zz_plain / groups[b].n), 1 + half_band) << groups[b].name;
  }
}

TEST(MultipositionMonteCarloTest, ConsumerMems) {
  RunGrade(sim::ImuGrade::kConsumerMems, {17, 21, 3.9, 23, 1.9, 2.9});
}
TEST(MultipositionMonteCarloTest, Tactical) {
  RunGrade(sim::ImuGrade::kTactical, {8, 10, 1.8, 11, 0.20, 0.33});
}
TEST(MultipositionMonteCarloTest, Navigation) {
  // "≈" values of docs/validation.md §6.2 read as the upper end.
  RunGrade(sim::ImuGrade::kNavigation, {1.0, 0.9, 0.2, 1.0, 0.0035, 0.007});
}

}  // namespace
}  // namespace gyrocal::analysis
