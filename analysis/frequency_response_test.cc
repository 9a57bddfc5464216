// Per-frequency sensitivity and phase lag: the noiseless chain 0.5 Hz – 1 kHz for every
// quantity conversion, the DUT clock 50 ppm off, whole-period trimming, the budgets, a
// seeded Monte Carlo of the reported uncertainties, and the errors.
#include "gyrocal/analysis/frequency_response.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace gyrocal::analysis {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;

// Noiseless: rounding only (~1e-13, see sine_fit_test.cc); 1000× below the required
// sub-ppm / 1e-5° and far below any convention error (≥ 1e-3).
constexpr double kNoiselessRel = 1e-9;
constexpr double kNoiselessDeg = 1e-7;

struct Chain {
  std::vector<double> t, ref, out;
};

// Reference in quantity qr with amplitude a_ref and phase phi_ref (rad) at t = 0; the
// DUT senses quantity qd: its output is S·(reference converted to qd), lagging by lag_deg,
// on a clock (1 + clock_error) fast.
Chain MakeChain(double f, double fs, double periods, MotionQuantity qr, MotionQuantity qd, double s,
                double lag_deg, double clock_error = 0, double a_ref = 0.8, double phi_ref = 0.4) {
  Chain c;
  const double w = 2 * kPi * f;
  const int k = static_cast<int>(qd) - static_cast<int>(qr);
  const auto n = static_cast<std::size_t>(std::lround(periods * fs / f));
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    c.t.push_back(t);
    c.ref.push_back(a_ref * std::cos(w * t + phi_ref) + 0.05);
    const double td = t * (1 + clock_error);  // the instant the DUT sampled
    c.out.push_back(s * a_ref * std::pow(w, k) *
                        std::cos(w * td + phi_ref + k * kPi / 2 - lag_deg * kPi / 180) -
                    0.02);
  }
  return c;
}

TEST(FrequencyResponseTest, NoiselessChainFrom0p5HzTo1kHzEveryConversion) {
  const MotionQuantity kA = MotionQuantity::kAngle, kR = MotionQuantity::kRate,
                       kAcc = MotionQuantity::kAcceleration;
  for (auto [qr, qd] : std::vector<std::pair<MotionQuantity, MotionQuantity>>{
           {kA, kR}, {kA, kAcc}, {kR, kA}, {kAcc, kR}, {kR, kR}}) {
    for (double f : {0.5, 1.0, 10.0, 100.0, 1000.0}) {
      SCOPED_TRACE(::testing::Message() << MotionQuantityName(qr) << "->" << MotionQuantityName(qd)
                                        << " " << f << " Hz");
      const double lag = 360 * f * 0.6e-3 + 5;  // a delay and a fixed lag, maybe > 180°
      const Chain c = MakeChain(f, std::max(200.0, 20 * f), 12.37, qr, qd, 1.23, lag);
      SineResponseOptions o;
      o.reference_quantity = qr;
      o.dut_quantity = qd;
      Result<SineResponseResult> r = AnalyzeSineResponse(c.t, c.ref, c.out, f, o);
      ASSERT_TRUE(r.ok()) << r.status();
      EXPECT_NEAR(r->sensitivity / 1.23 - 1, 0, kNoiselessRel);
      EXPECT_NEAR(std::remainder(r->phase_lag_deg - lag, 360.0), 0, kNoiselessDeg);
      EXPECT_GT(r->phase_lag_deg, -180);
      EXPECT_LE(r->phase_lag_deg, 180);
      EXPECT_NEAR(r->periods_used, 12, 1e-9);  // trimmed to whole periods
      EXPECT_EQ(r->conversion_order, static_cast<int>(qd) - static_cast<int>(qr));
    }
  }
}

TEST(FrequencyResponseTest, DutClock50PpmOffIsHandledByTheFreeFrequencyFit) {
  // docs/validation.md §4.2: 2 s at 100 Hz, 3-parameter DUT fit → +1.8°, −139 ppm.
  const double f = 100, lag = 12.5;
  const Chain c =
      MakeChain(f, 10000, 200, MotionQuantity::kAngle, MotionQuantity::kRate, 0.9, lag, 50e-6);
  SineResponseOptions o;
  Result<SineResponseResult> fixed = AnalyzeSineResponse(c.t, c.ref, c.out, f, o);
  ASSERT_TRUE(fixed.ok()) << fixed.status();
  EXPECT_GT(std::abs(fixed->phase_lag_deg - lag), 1.0);  // the bias the free fit removes
  o.dut_free_frequency = true;
  Result<SineResponseResult> r = AnalyzeSineResponse(c.t, c.ref, c.out, f, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->sensitivity / 0.9 - 1, 0, kNoiselessRel);
  EXPECT_NEAR(r->phase_lag_deg - lag, 0, kNoiselessDeg);
  ASSERT_TRUE(r->dut_clock_offset_ppm.has_value());
  EXPECT_NEAR(*r->dut_clock_offset_ppm, 50, 1e-6);  // f·1e-12 relative noiseless floor
  EXPECT_EQ(r->output_fit.parameters, 5);           // a, b, c, drift, ω
}

TEST(FrequencyResponseTest, WholePeriodTrimmingRemovesHarmonicLeakage) {
  // 2 % 2nd + 1 % 3rd harmonic on the reference, 10.37 periods: −116 ppm untrimmed
  // (docs/validation.md §4.2); exactly 0 (to rounding) on 10 whole periods.
  const double f = 5, fs = 1000;
  Chain c = MakeChain(f, fs, 10.37, MotionQuantity::kRate, MotionQuantity::kRate, 1.0, 0);
  for (std::size_t i = 0; i < c.t.size(); ++i) {
    const double th = 2 * kPi * f * c.t[i] + 0.4;
    c.ref[i] += 0.8 * (0.02 * std::cos(2 * th) + 0.01 * std::cos(3 * th));
    c.out[i] += 0.8 * (0.02 * std::cos(2 * th) + 0.01 * std::cos(3 * th));
  }
  SineResponseOptions o;
  o.reference_quantity = o.dut_quantity = MotionQuantity::kRate;
  o.fit.fit_drift = false;
  Result<SineResponseResult> trimmed = AnalyzeSineResponse(c.t, c.ref, c.out, f, o);
  ASSERT_TRUE(trimmed.ok()) << trimmed.status();
  EXPECT_EQ(trimmed->samples_used, 2000u);
  EXPECT_NEAR(trimmed->reference_fit.amplitude / 0.8 - 1, 0, kNoiselessRel);
  o.trim_to_whole_periods = false;
  Result<SineResponseResult> whole = AnalyzeSineResponse(c.t, c.ref, c.out, f, o);
  ASSERT_TRUE(whole.ok());
  EXPECT_GT(std::abs(whole->reference_fit.amplitude / 0.8 - 1), 1e-5);
}

TEST(FrequencyResponseTest, BudgetsCarryReferenceStandardAndTimingSkew) {
  const double f = 100;
  const Chain c = MakeChain(f, 10000, 50, MotionQuantity::kAngle, MotionQuantity::kRate, 1.0, 3.0);
  SineResponseOptions o;
  o.reference_amplitude_rel_uncertainty = 1e-3;
  o.reference_phase_uncertainty_deg = 0.05;
  o.timing_skew_uncertainty_s = 2e-6;  // 360·f·2 µs = 0.072° at 100 Hz
  Result<SineResponseResult> r = AnalyzeSineResponse(c.t, c.ref, c.out, f, o);
  ASSERT_TRUE(r.ok()) << r.status();
  // Noiseless fits contribute ~0: the combined uncertainty is the type B part exactly.
  EXPECT_NEAR(r->sensitivity_uncertainty, 1e-3 * r->sensitivity, 1e-9);
  EXPECT_NEAR(r->phase_lag_uncertainty_deg, std::hypot(0.05, 0.072), 1e-9);
  // The type B part (infinite dof) dominates and the fits carry N − p ≈ 10⁴ dof, so ν_eff is
  // effectively infinite and k the normal 1.96 (k − 1.959964 < 2.4/ν_eff, methods.md §10).
  const double k = r->phase_lag_budget.coverage_factor();
  EXPECT_EQ(k, CoverageFactor(r->phase_lag_budget.effective_dof()));
  EXPECT_NEAR(k, 1.959963984540054, 2.4e-4);
  EXPECT_NEAR(r->phase_lag_budget.expanded_uncertainty(), k * std::hypot(0.05, 0.072), 1e-9);
  std::vector<std::string> names;
  for (const UncertaintyComponent& x : r->phase_lag_budget.components()) names.push_back(x.name);
  EXPECT_THAT(names, ::testing::Contains("timing skew"));
  EXPECT_THAT(names, ::testing::Contains("reference standard (phase)"));
}

// Seeded Monte Carlo: DUT noise σ/A = 0.05 on N = 4000 samples, reference noise 0.01·A.
// The reported standard uncertainties must match the scatter within the sampling error of
// a standard deviation from M trials, 1/√(2(M − 1)); 4 of those at M = 300 is 16 %.
TEST(FrequencyResponseTest, ReportedUncertaintiesCoverTheScatter) {
  constexpr int kTrials = 300;
  const double tol = 4 / std::sqrt(2.0 * (kTrials - 1));
  const double f = 10, lag = 7;
  std::mt19937_64 rng(99);
  std::normal_distribution<double> unit(0, 1);
  double se2 = 0, su = 0, pe2 = 0, pu = 0;
  for (int k = 0; k < kTrials; ++k) {
    Chain c = MakeChain(f, 1000, 40, MotionQuantity::kRate, MotionQuantity::kRate, 2.0, lag);
    for (double& x : c.ref) x += 0.01 * 0.8 * unit(rng);
    for (double& x : c.out) x += 0.05 * 1.6 * unit(rng);
    SineResponseOptions o;
    o.reference_quantity = o.dut_quantity = MotionQuantity::kRate;
    Result<SineResponseResult> r = AnalyzeSineResponse(c.t, c.ref, c.out, f, o);
    ASSERT_TRUE(r.ok()) << r.status();
    se2 += std::pow(r->sensitivity - 2.0, 2);
    su += r->sensitivity_uncertainty;
    pe2 += std::pow(r->phase_lag_deg - lag, 2);
    pu += r->phase_lag_uncertainty_deg;
  }
  EXPECT_NEAR(std::sqrt(se2 / kTrials) / (su / kTrials), 1, tol);
  EXPECT_NEAR(std::sqrt(pe2 / kTrials) / (pu / kTrials), 1, tol);
}

TEST(FrequencyResponseTest, RejectsBadInputWithClearErrors) {
  const Chain c = MakeChain(10, 1000, 20, MotionQuantity::kAngle, MotionQuantity::kRate, 1, 0);
  EXPECT_THAT(AnalyzeSineResponse(c.t, c.ref, c.out, 0.3).status().message(), HasSubstr("periods"));
  std::vector<double> short_out(c.out.begin(), c.out.end() - 3);
  EXPECT_THAT(AnalyzeSineResponse(c.t, c.ref, short_out, 10).status().message(),
              HasSubstr("differ in length"));
  Chain bad = c;
  bad.out[5] = INFINITY;
  EXPECT_THAT(AnalyzeSineResponse(bad.t, bad.ref, bad.out, 10).status().message(),
              HasSubstr("output is not finite at row 5"));
  bad = c;
  bad.t[9] = bad.t[8];
  EXPECT_THAT(AnalyzeSineResponse(bad.t, bad.ref, bad.out, 10).status().message(),
              HasSubstr("not strictly increasing"));
  std::vector<double> flat(c.t.size(), 1.0);
  EXPECT_THAT(AnalyzeSineResponse(c.t, flat, c.out, 10).status().message(),
              HasSubstr("zero sine amplitude"));
  SineResponseOptions o;
  o.timing_skew_uncertainty_s = -1;
  EXPECT_EQ(AnalyzeSineResponse(c.t, c.ref, c.out, 10, o).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseMotionQuantity("speed").status().code(), StatusCode::kInvalidArgument);
}

TEST(FrequencyResponseTest, WarnsOnFewPeriodsAndPoorSnr) {
  Chain c = MakeChain(1, 200, 3.2, MotionQuantity::kRate, MotionQuantity::kRate, 1, 0);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 0.5);  // SNR ≈ 20·log10(0.8/(√2·0.5)) ≈ 1 dB
  for (double& x : c.out) x += noise(rng);
  SineResponseOptions o;
  o.reference_quantity = o.dut_quantity = MotionQuantity::kRate;
  Result<SineResponseResult> r = AnalyzeSineResponse(c.t, c.ref, c.out, 1, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->warnings, ::testing::Contains(HasSubstr("periods are used")));
  EXPECT_THAT(r->warnings, ::testing::Contains(HasSubstr("DUT output channel's SNR")));
}

}  // namespace
}  // namespace gyrocal::analysis
