#include "gyrocal/sim/gyro_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <vector>

#include "testing_allan.h"

namespace gyrocal::sim {
namespace {

using ::testing::HasSubstr;

constexpr double kSigmas = 5.0;  // statistical tolerances are 5 standard errors
constexpr double kEps = std::numeric_limits<double>::epsilon();
// A transfer-function value is a handful of roundings of terms <= |K·Ω|: bound 16·eps.
constexpr double kTransferRounding = 16 * kEps;

std::unique_ptr<GyroModel> Make(const GyroErrorParams& p, std::uint64_t seed = 1) {
  Result<std::unique_ptr<GyroModel>> model = GyroModel::Create(p, seed);
  GYROCAL_CHECK(model.ok(), model.status().ToString());
  return std::move(model).value();
}

// A noise-free analog FOG with every static error term.
GyroErrorParams StaticTerms() {
  GyroErrorParams p;
  p.output_unit = "mV";
  p.scale_factor = 6.6;
  p.scale_factor_error_ppm = 200;
  p.asymmetry_ppm = 50;
  p.nonlinearity_square_ppm_fs = 20;
  p.nonlinearity_abs_square_ppm_fs = 30;
  p.nonlinearity_cube_ppm_fs = -500;
  p.full_scale_dps = 500;
  p.bias_dps = 0.01;
  return p;
}

TEST(GyroModelTest, TransferFunctionIsTheDocumentedPolynomial) {
  const GyroErrorParams p = StaticTerms();
  auto model = Make(p);
  for (double r : {0.5, 10.0, 100.0, 400.0, 500.0}) {
    for (double omega : {r, -r}) {
      const double x = omega / p.full_scale_dps;
      const double sign = omega >= 0 ? 1 : -1;
      const double u = (1 + 200e-6 + sign * 25e-6) * omega +
                       1e-6 * 500 * (20 * x * x + 30 * x * std::abs(x) - 500 * x * x * x);
      const double expected = 6.6 * (u + 0.01);
      EXPECT_NEAR(model->MeanOutput(omega), expected, kTransferRounding * 6.6 * (r + 1));
      EXPECT_NEAR(model->SensedRate(omega), u, kTransferRounding * (r + 1));
    }
  }
  EXPECT_DOUBLE_EQ(model->MeanOutput(0), 6.6 * 0.01);
}

TEST(GyroModelTest, EachTermMatchesItsDefinition) {
  constexpr double kK = 6.6, kR = 200, kFs = 500, kB0 = 0.01;
  auto with = [&](auto set) {
    GyroErrorParams p;
    p.scale_factor = kK;
    p.full_scale_dps = kFs;
    p.bias_dps = kB0;
    set(p);
    return Make(p);
  };
  // Scale-factor error: slope K(1 + ε₀).
  auto sf = with([](GyroErrorParams& p) { p.scale_factor_error_ppm = 200; });
  EXPECT_NEAR((sf->MeanOutput(kR) - sf->MeanOutput(0)) / kR, kK * (1 + 200e-6), 4 * kEps * kK);
  // Asymmetry of the model: K± = (U(±Ω) − B)/(±Ω), (K₊ − K₋)/((K₊ + K₋)/2) = a.
  // Rounding: U carries ~eps·K·Ω, the difference K₊ − K₋ ≈ 50e-6·K, so ≈ 1e-11 relative.
  auto asym = with([](GyroErrorParams& p) { p.asymmetry_ppm = 50; });
  const double b = asym->MeanOutput(0);
  const double k_pos = (asym->MeanOutput(kR) - b) / kR;
  const double k_neg = (asym->MeanOutput(-kR) - b) / -kR;
  EXPECT_NEAR((k_pos - k_neg) / ((k_pos + k_neg) / 2) * 1e6, 50.0, 1e-6);
  // Nonlinearity terms, each c·10⁻⁶·K·FS at Ω = FS (ppm of full scale).
  auto cube = with([](GyroErrorParams& p) { p.nonlinearity_cube_ppm_fs = -500; });
  EXPECT_NEAR(cube->MeanOutput(kFs) - cube->MeanOutput(0) - kK * kFs, -500e-6 * kK * kFs,
              8 * kEps * kK * kFs);
  EXPECT_NEAR(cube->MeanOutput(kFs / 2) - cube->MeanOutput(0) - kK * kFs / 2,
              -500e-6 * kK * kFs / 8, 8 * kEps * kK * kFs);
  auto square = with([](GyroErrorParams& p) { p.nonlinearity_square_ppm_fs = 20; });
  EXPECT_NEAR(square->MeanOutput(kFs) + square->MeanOutput(-kFs) - 2 * square->MeanOutput(0),
              2 * 20e-6 * kK * kFs, 8 * kEps * kK * kFs);
  auto abs_square = with([](GyroErrorParams& p) { p.nonlinearity_abs_square_ppm_fs = 30; });
  EXPECT_NEAR(abs_square->MeanOutput(kFs) - abs_square->MeanOutput(-kFs) - 2 * kK * kFs,
              2 * 30e-6 * kK * kFs, 8 * kEps * kK * kFs);
  EXPECT_NEAR(abs_square->MeanOutput(kFs) + abs_square->MeanOutput(-kFs), 2 * kK * kB0,
              8 * kEps * kK * kFs);  // odd term: no effect on the ± sum
}

TEST(GyroModelTest, SaturationClips) {
  GyroErrorParams p;
  p.scale_factor = 6.6;
  p.saturation_dps = 300;
  p.arw_deg_per_sqrt_h = 1.0;  // σ = 0.17 deg/s per sample at 100 Hz ≪ the 300 deg/s excess
  auto model = Make(p);
  EXPECT_EQ(model->MeanOutput(400), 6.6 * 300);
  EXPECT_EQ(model->MeanOutput(-1000), -6.6 * 300);
  EXPECT_NEAR(model->MeanOutput(299), 6.6 * 299, 1e-12);
  std::vector<double> y(1000);
  model->GenerateConstantRate(600, y);
  for (double v : y) ASSERT_EQ(v, 6.6 * 300);
  p.scale_factor = -2.0;  // reversed polarity clips symmetrically too
  EXPECT_EQ(Make(p)->MeanOutput(400), -600.0);
  EXPECT_EQ(Make(p)->MeanOutput(-400), 600.0);
}

TEST(GyroModelTest, WhiteNoiseHasTheArwOfItsParameters) {
  GyroErrorParams p;
  p.scale_factor = 6.6;
  p.arw_deg_per_sqrt_h = 0.3;
  p.sample_rate_hz = 100;
  p.bias_dps = 0.002;
  auto model = Make(p, 42);
  constexpr std::int64_t kN = 1 << 20;
  constexpr double kEarthComponentDps = 0.0029;  // an input rate, e.g. Ω sin φ
  std::vector<double> y(kN);
  model->GenerateConstantRate(kEarthComponentDps, y);
  const double sigma = 6.6 * 0.3 / 60 / std::sqrt(0.01);  // K·N[°/√s]/sqrt(dt)
  double s1 = 0, s2 = 0;
  for (double v : y) s1 += v;
  const double mean = s1 / kN;
  for (double v : y) s2 += (v - mean) * (v - mean);
  // SE of the mean σ/sqrt(n), of the variance σ²·sqrt(2/(n − 1)).
  EXPECT_NEAR(mean, model->MeanOutput(kEarthComponentDps), kSigmas * sigma / std::sqrt(kN));
  EXPECT_NEAR(s2 / (kN - 1) / (sigma * sigma), 1.0, kSigmas * std::sqrt(2.0 / (kN - 1)));
  // IEEE 952 read-off: σ(τ = 1 s) = N, in output units K·N[°/√s]. White-FM EDF.
  const double adev_1s = std::sqrt(testing::OverlappingAvar(y, 100));
  EXPECT_NEAR(adev_1s / (6.6 * 0.3 / 60), 1.0,
              kSigmas * std::sqrt(1 / (2 * testing::EdfWhiteFm(kN + 1.0, 100))));
}

TEST(GyroModelTest, RateRandomWalkAndRampFollowTheirDefinitions) {
  GyroErrorParams p;
  p.scale_factor = 2.0;
  p.sample_rate_hz = 50;
  p.rrw_deg_per_h_per_sqrt_h = 20;
  auto rrw = Make(p, 3);
  constexpr std::int64_t kN = 1 << 20;
  std::vector<double> y(kN);
  rrw->GenerateConstantRate(1.0, y);
  const double step = 2.0 * 20 / (3600 * 60) * std::sqrt(1 / 50.0);  // K·K_rrw·sqrt(dt)
  double s2 = 0;
  for (std::int64_t k = 1; k < kN; ++k) s2 += (y[k] - y[k - 1]) * (y[k] - y[k - 1]);
  EXPECT_NEAR(s2 / (kN - 1) / (step * step), 1.0, kSigmas * std::sqrt(2.0 / (kN - 2)));
  EXPECT_EQ(y[0], 2.0 * 1.0);  // b_RRW(0) = 0

  GyroErrorParams q;
  q.scale_factor = 2.0;
  q.sample_rate_hz = 50;
  q.rate_ramp_deg_per_h2 = 36;  // 36/3600² deg/s per s
  auto ramp = Make(q);
  for (std::int64_t k = 0; k <= 100000; ++k) {
    const double yk = ramp->Step(1.0);
    if (k % 25000 == 0) {
      EXPECT_NEAR(yk, 2.0 * (1.0 + 36.0 / (3600.0 * 3600.0) * (k / 50.0)), 8 * kEps * 2) << k;
    }
  }
  EXPECT_DOUBLE_EQ(ramp->time_s(), 100001 / 50.0);
}

// ADEV of a bias-instability-only record at τ = 100 samples; relative SE from `edf`.
double BiasInstabilityAdev(const GyroErrorParams& p, std::int64_t n, std::int64_t m) {
  auto model = Make(p, 17);
  std::vector<double> y(static_cast<std::size_t>(n));
  model->GenerateConstantRate(0.0, y);
  return std::sqrt(testing::OverlappingAvar(y, m));
}

TEST(GyroModelTest, BiasInstabilityHasItsFloorInOutputUnits) {
  constexpr std::int64_t kN = 1 << 20, kM = 100;
  GyroErrorParams p;
  p.output_unit = "mV";
  p.scale_factor = 6.6;
  p.sample_rate_hz = 10;
  p.bias_instability_deg_per_h = 0.3;
  p.bias_instability_tau_min_s = 1;
  p.bias_instability_tau_max_s = 1000;
  const double floor = 6.6 * kBiasInstabilityAllanFloor * 0.3 / 3600;
  {
    // Gauss–Markov sum: theory is its exact sampled AVAR (≈ floor + 0.1 % at m = 100).
    GaussMarkovSum theory = *GaussMarkovSum::Create(
        {.bias_instability = 0.3 / 3600, .tau_min_s = 1, .tau_max_s = 1000, .dt_s = 0.1}, 0);
    const double expected = 6.6 * std::sqrt(theory.SampledAllanVariance(kM));
    EXPECT_NEAR(expected / floor, 1.0, 0.002);
    const double edf =
        std::min(testing::EdfFlickerFm(kN + 1.0, kM), testing::EdfRandomWalkFm(kN + 1.0, kM));
    EXPECT_NEAR(BiasInstabilityAdev(p, kN, kM) / expected, 1.0, kSigmas * std::sqrt(1 / (2 * edf)));
  }
  {
    // Kasdin flicker, L = 2^16: exact ADEV at m = 100 is the floor within +0.25 %
    // (flicker_noise.h table).
    p.bias_instability_model = BiasInstabilityModel::kFlicker;
    p.flicker_filter_length = 1 << 16;
    const double edf = testing::EdfFlickerFm(kN + 1.0, kM);
    EXPECT_NEAR(BiasInstabilityAdev(p, kN, kM) / floor, 1.0,
                0.0025 + kSigmas * std::sqrt(1 / (2 * edf)));
  }
}

TEST(GyroModelTest, AngleQuantizedOutputKeepsTheAngle) {
  GyroErrorParams p;
  p.scale_factor = 1.0;
  p.sample_rate_hz = 400;
  p.angle_quantum_deg = 1e-4;
  p.arw_deg_per_sqrt_h = 0.05;
  auto model = Make(p, 9);
  const double dt = 1 / 400.0;
  long double output_angle = 0;
  for (std::int64_t k = 1; k <= 400000; ++k) {
    const double y = model->Step(12.345);
    const double pulses = y * dt / 1e-4;
    ASSERT_NEAR(pulses, std::round(pulses), 1e-6);  // whole pulses only
    output_angle += y * dt;
  }
  // Output angle = true angle + ARW angle − residual: the residual adds at most Q/2; the
  // ARW angle after 1000 s has σ = N·sqrt(t) = 0.05/60·sqrt(1000) deg (5σ bound).
  const double true_angle = 12.345 * 1000;
  EXPECT_NEAR(static_cast<double>(output_angle), true_angle,
              0.5e-4 + kSigmas * 0.05 / 60 * std::sqrt(1000.0) + 1e-9 * true_angle);
}

TEST(GyroModelTest, RateLsbQuantizes) {
  GyroErrorParams p;
  p.output_lsb = 250.0 / 32768;
  p.arw_deg_per_sqrt_h = 0.3;
  auto model = Make(p, 4);
  for (int k = 0; k < 1000; ++k) {
    const double counts = model->Step(3.21) / p.output_lsb;
    ASSERT_EQ(counts, std::round(counts));
  }
}

TEST(GyroModelTest, AverageOverDwellSimulatesTheSamples) {
  GyroErrorParams p;
  p.scale_factor = 6.6;
  p.arw_deg_per_sqrt_h = 0.3;
  p.bias_dps = 0.01;
  auto a = Make(p, 21);
  auto b = Make(p, 21);
  Result<DwellAverage> dwell = a->AverageOverDwell(50.0, 0.1234);  // 12.34 → 12 samples
  ASSERT_TRUE(dwell.ok());
  EXPECT_EQ(dwell->samples, 12);
  EXPECT_DOUBLE_EQ(dwell->dwell_s, 0.12);
  std::vector<double> y(12);
  b->GenerateConstantRate(50.0, y);
  double sum = 0;
  for (double v : y) sum += v;
  EXPECT_NEAR(dwell->mean_output, sum / 12, 4 * kEps * 6.6 * 50);

  // Means of successive 1-s dwells: centred on MeanOutput, scatter σ/sqrt(n).
  constexpr int kDwells = 400;
  const double sigma_mean = 6.6 * 0.3 / 60 / std::sqrt(0.01) / std::sqrt(100.0);
  double s1 = 0, s2 = 0;
  for (int i = 0; i < kDwells; ++i) {
    const double m = a->AverageOverDwell(-20.0, 1.0)->mean_output - a->MeanOutput(-20.0);
    s1 += m;
    s2 += m * m;
  }
  EXPECT_NEAR(s1 / kDwells, 0.0, kSigmas * sigma_mean / std::sqrt(kDwells));
  EXPECT_NEAR(s2 / kDwells / (sigma_mean * sigma_mean), 1.0, kSigmas * std::sqrt(2.0 / kDwells));

  EXPECT_EQ(a->AverageOverDwell(1.0, 0.001).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(a->AverageOverDwell(1.0, std::nan("")).status().code(), StatusCode::kInvalidArgument);
}

TEST(GyroModelTest, SeedsAndStreams) {
  GyroErrorParams p;
  p.arw_deg_per_sqrt_h = 0.3;
  p.bias_instability_deg_per_h = 5;
  p.rrw_deg_per_h_per_sqrt_h = 20;
  std::vector<double> a(500), b(500), c(500);
  Make(p, 5)->GenerateConstantRate(1.0, a);
  Make(p, 5)->GenerateConstantRate(1.0, b);
  Make(p, 6)->GenerateConstantRate(1.0, c);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // Independent streams: the white noise of seed 5 is the same with the other terms off.
  GyroErrorParams white_only;
  white_only.arw_deg_per_sqrt_h = 0.3;
  GyroErrorParams no_rrw = p;
  no_rrw.rrw_deg_per_h_per_sqrt_h = 0;
  no_rrw.bias_instability_deg_per_h = 0;
  std::vector<double> w1(500), w2(500);
  Make(white_only, 5)->GenerateConstantRate(0.0, w1);
  Make(no_rrw, 5)->GenerateConstantRate(0.0, w2);
  EXPECT_EQ(w1, w2);
}

TEST(GyroModelTest, ValidateNamesTheField) {
  struct Case {
    void (*set)(GyroErrorParams&);
    const char* field;
  };
  const Case cases[] = {
      {[](GyroErrorParams& p) { p.scale_factor = 0; }, "scale_factor"},
      {[](GyroErrorParams& p) { p.sample_rate_hz = -1; }, "sample_rate_hz"},
      {[](GyroErrorParams& p) { p.output_unit = ""; }, "output_unit"},
      {[](GyroErrorParams& p) { p.arw_deg_per_sqrt_h = -0.1; }, "arw_deg_per_sqrt_h"},
      {[](GyroErrorParams& p) { p.rrw_deg_per_h_per_sqrt_h = NAN; }, "rrw_deg_per_h_per_sqrt_h"},
      {[](GyroErrorParams& p) { p.nonlinearity_cube_ppm_fs = 5; }, "full_scale_dps"},
      {[](GyroErrorParams& p) { p.saturation_dps = -1; }, "saturation_dps"},
      {[](GyroErrorParams& p) { p.bias_instability_tau_min_s = 0.001; }, "tau_min"},
      {[](GyroErrorParams& p) {
         p.bias_instability_model = BiasInstabilityModel::kFlicker;
         p.flicker_filter_length = 1000;
       },
       "flicker_filter_length"},
      {[](GyroErrorParams& p) { p.angle_quantum_deg = 1e-4, p.output_lsb = 0.01; },
       "angle_quantum_deg"},
      {[](GyroErrorParams& p) { p.scale_factor_error_ppm = -2e6; }, "scale_factor_error_ppm"},
  };
  EXPECT_TRUE(GyroErrorParams{}.Validate().ok());
  for (const Case& c : cases) {
    GyroErrorParams p;
    c.set(p);
    const Status s = p.Validate();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.field;
    EXPECT_THAT(s.message(), HasSubstr(c.field));
    EXPECT_FALSE(GyroModel::Create(p, 1).ok());
  }
}

TEST(GyroModelTest, TruthListsEveryParameterWithItsUnit) {
  GyroErrorParams p = StaticTerms();
  p.output_lsb = 0.001;
  const std::vector<TruthEntry> truth = Make(p)->Truth();
  const std::vector<std::string> keys = {"scale_factor",
                                         "sample_rate_hz",
                                         "scale_factor_error_ppm",
                                         "asymmetry_ppm",
                                         "nonlinearity_square_ppm_fs",
                                         "nonlinearity_abs_square_ppm_fs",
                                         "nonlinearity_cube_ppm_fs",
                                         "full_scale_dps",
                                         "saturation_dps",
                                         "bias_dps",
                                         "arw_deg_per_sqrt_h",
                                         "bias_instability_deg_per_h",
                                         "bias_instability_model",
                                         "bias_instability_tau_min_s",
                                         "bias_instability_tau_max_s",
                                         "flicker_filter_length",
                                         "rrw_deg_per_h_per_sqrt_h",
                                         "rate_ramp_deg_per_h2",
                                         "angle_quantum_deg",
                                         "output_lsb"};
  ASSERT_EQ(truth.size(), keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    EXPECT_EQ(truth[i].key, keys[i]);
    EXPECT_FALSE(truth[i].unit.empty()) << keys[i];
  }
  EXPECT_EQ(truth[0].unit, "mV/(deg/s)");
  EXPECT_EQ(truth[0].value, 6.6);
  EXPECT_EQ(truth[6].value, -500);
  EXPECT_EQ(truth.back().unit, "mV");
  EXPECT_EQ(BiasInstabilityModelName(BiasInstabilityModel::kFlicker), "flicker");
}

}  // namespace
}  // namespace gyrocal::sim
