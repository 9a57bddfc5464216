// Response-model fit: the Monte Carlo of docs/validation.md §4.3 (every parameter within
// k·σ of its reported uncertainty, scatter matching the reported σ), model selection both
// ways, bandwidth null + lower bound, wrapped phases, unweighted fits, and the errors.
#include "gyrocal/analysis/response_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <vector>

namespace gyrocal::analysis {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = std::numbers::pi;

// Per-trial bound on |error|/σ for a Gaussian estimate: P(|z| > 5) = 5.7e-7, so over the
// 200 trials × 6 quantities here a false failure has probability < 1e-3.
constexpr double kSigmaBound = 5;
// Scatter vs reported σ: a standard deviation from M trials has relative sampling error
// 1/√(2(M − 1)); 4 of those at M = 200 is 20 %.
constexpr int kTrials = 200;
const double kScatterTol = 4 / std::sqrt(2.0 * (kTrials - 1));

struct Truth {
  double s0 = 1, fn = 400, zeta = 0.55, tau = 0.6e-3;
  bool lowpass = true;
  std::complex<double> H(double f) const {
    const std::complex<double> s(0, 2 * kPi * f);
    std::complex<double> h = s0 * std::exp(-s * tau);
    if (lowpass) {
      const double wn = 2 * kPi * fn;
      h *= wn * wn / (s * s + 2 * zeta * wn * s + wn * wn);
    }
    return h;
  }
  double F3db() const {
    const double q = 1 - 2 * zeta * zeta;
    return fn * std::sqrt(q + std::sqrt(q * q + 1));
  }
};

std::vector<double> LogSpaced(double lo, double hi, int n) {
  std::vector<double> f;
  for (int i = 0; i < n; ++i) f.push_back(lo * std::pow(hi / lo, i / (n - 1.0)));
  return f;
}

// Points with relative magnitude noise u_rel and phase noise u_deg; the phase is given
// wrapped to (−180, 180] as a sine analysis reports it.
std::vector<ResponsePoint> Measure(const Truth& t, const std::vector<double>& f, double u_rel,
                                   double u_deg, std::mt19937_64& rng, bool give_u = true) {
  std::normal_distribution<double> unit(0, 1);
  std::vector<ResponsePoint> pts;
  for (double fi : f) {
    const std::complex<double> h = t.H(fi);
    const double mag = std::abs(h) * (1 + u_rel * unit(rng));
    double lag = -std::arg(h) * 180 / kPi + u_deg * unit(rng);
    lag = std::remainder(lag, 360.0);
    pts.push_back({fi, mag, lag, give_u ? u_rel * std::abs(h) : 0.0, give_u ? u_deg : 0.0});
  }
  return pts;
}

double Param(const ResponseModelResult& r, const std::string& name, bool unc = false) {
  for (const ModelParameter& p : r.parameters) {
    if (p.name == name) return unc ? p.uncertainty : p.value;
  }
  ADD_FAILURE() << "no parameter " << name;
  return NAN;
}

// docs/validation.md §4.3: 31 log-spaced points 1–1000 Hz, u = 0.1 % and 0.1°, truth
// f_n = 400 Hz, ζ = 0.55, τ = 0.6 ms; its Monte Carlo spread: S0 ±0.021 %, f_n ±0.126 Hz,
// ζ ±0.00038, τ ±0.2 µs, f_3dB 485.01 ± 0.15 Hz, τ_g(0) ±0.36 µs.
TEST(ResponseModelTest, MonteCarloRecoversLowPassWithinReportedUncertainty) {
  const Truth truth;
  const std::vector<double> f = LogSpaced(1, 1000, 31);
  const std::vector<std::string> names = {"dc_sensitivity", "natural_frequency_hz", "damping_ratio",
                                          "pure_delay_s"};
  const std::vector<double> want = {truth.s0, truth.fn, truth.zeta, truth.tau};
  std::vector<double> e2(4, 0), u(4, 0);
  double b_e2 = 0, b_u = 0;
  std::mt19937_64 rng(424242);
  for (int k = 0; k < kTrials; ++k) {
    const std::vector<ResponsePoint> pts = Measure(truth, f, 1e-3, 0.1, rng);
    Result<ResponseModelResult> r = FitResponseModel(pts);
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_EQ(r->model, ResponseModelKind::kLowPass2Delay) << r->selection;
    for (int j = 0; j < 4; ++j) {
      const double e = Param(*r, names[j]) - want[j], s = Param(*r, names[j], true);
      EXPECT_LE(std::abs(e), kSigmaBound * s) << names[j] << " trial " << k;
      e2[j] += e * e;
      u[j] += s;
    }
    ASSERT_TRUE(r->bandwidth_3db_hz.has_value());
    const double eb = *r->bandwidth_3db_hz - truth.F3db();
    EXPECT_LE(std::abs(eb), kSigmaBound * r->bandwidth_3db_uncertainty_hz);
    b_e2 += eb * eb;
    b_u += r->bandwidth_3db_uncertainty_hz;
    const double tg0 = truth.tau + truth.zeta / (kPi * truth.fn);
    EXPECT_LE(std::abs(r->delay_s - tg0), kSigmaBound * r->delay_uncertainty_s);
    EXPECT_FALSE(r->bandwidth_lower_bound_hz.has_value());
  }
  for (int j = 0; j < 4; ++j) {
    EXPECT_NEAR(std::sqrt(e2[j] / kTrials) / (u[j] / kTrials), 1, kScatterTol) << names[j];
  }
  EXPECT_NEAR(std::sqrt(b_e2 / kTrials) / (b_u / kTrials), 1, kScatterTol);
  // The reported σ agrees with the reference Monte-Carlo spreads (themselves ±10 % at 200
  // trials, so 2 × that sampling error plus ours).
  EXPECT_NEAR(u[1] / kTrials / 0.126, 1, 2 * kScatterTol);
  EXPECT_NEAR(b_u / kTrials / 0.15, 1, 2 * kScatterTol);
  EXPECT_NEAR(truth.F3db(), 485.0, 0.05);  // the closed form against the reference's 485.01
}

TEST(ResponseModelTest, PureDelayDataPicksTheDelayModel) {
  // A FOG: flat magnitude, linear phase, 1175 µs (docs/validation.md §4.3), 1–400 Hz:
  // the lag reaches 169° and, wrapped, jumps — unwrapping must handle it.
  Truth fog{.s0 = 0.02, .tau = 1175e-6, .lowpass = false};
  const std::vector<double> f = LogSpaced(1, 400, 25);
  std::mt19937_64 rng(7);
  int wrong = 0;
  constexpr int kRuns = 20;
  for (int k = 0; k < kRuns; ++k) {
    Result<ResponseModelResult> r = FitResponseModel(Measure(fog, f, 1e-3, 0.1, rng));
    ASSERT_TRUE(r.ok()) << r.status();
    if (r->model != ResponseModelKind::kDelay) {
      ++wrong;
      continue;
    }
    EXPECT_LE(std::abs(r->delay_s - fog.tau), kSigmaBound * r->delay_uncertainty_s);
    EXPECT_LE(std::abs(r->dc_sensitivity - fog.s0), kSigmaBound * r->dc_sensitivity_uncertainty);
    EXPECT_FALSE(r->bandwidth_3db_hz.has_value());
    ASSERT_TRUE(r->bandwidth_lower_bound_hz.has_value());
    EXPECT_EQ(*r->bandwidth_lower_bound_hz, 400);
    ASSERT_TRUE(r->phase_90deg_frequency_hz.has_value());  // 1/(4τ) = 212.8 Hz
    EXPECT_NEAR(*r->phase_90deg_frequency_hz, 1 / (4 * fog.tau),
                kSigmaBound * r->phase_90deg_frequency_uncertainty_hz);
  }
  // The nested test at alpha = 1e-3 picks lowpass2_delay wrongly with probability ≈ 1e-3
  // per run: 2 or more of 20 has probability 2e-4.
  EXPECT_LE(wrong, 1);
}

TEST(ResponseModelTest, LowPassBeyondTheBandGivesNullBandwidthAndLowerBound) {
  // Band 1–200 Hz, f_3dB = 485 Hz: the response stays within 3 dB; never extrapolate.
  const Truth truth;
  std::mt19937_64 rng(11);
  Result<ResponseModelResult> r =
      FitResponseModel(Measure(truth, LogSpaced(1, 200, 25), 1e-3, 0.1, rng));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->model, ResponseModelKind::kLowPass2Delay) << r->selection;
  EXPECT_FALSE(r->bandwidth_3db_hz.has_value());
  ASSERT_TRUE(r->bandwidth_lower_bound_hz.has_value());
  EXPECT_EQ(*r->bandwidth_lower_bound_hz, 200);
  // τ_g(0) stays well determined (docs/validation.md §4.3: ±1.7 µs at this band).
  const double tg0 = truth.tau + truth.zeta / (kPi * truth.fn);
  EXPECT_LE(std::abs(r->delay_s - tg0), kSigmaBound * r->delay_uncertainty_s);
  EXPECT_LT(r->delay_uncertainty_s, 5e-6);
  EXPECT_THAT(r->warnings, ::testing::Contains(HasSubstr("correlated")));
}

TEST(ResponseModelTest, DelayModelOnLowPassDataShowsTheMisfit) {
  const Truth truth;
  std::mt19937_64 rng(13);
  ResponseModelOptions o;
  o.model = ResponseModelKind::kDelay;
  Result<ResponseModelResult> r =
      FitResponseModel(Measure(truth, LogSpaced(1, 1000, 31), 1e-3, 0.1, rng), o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->candidates.size(), 1u);
  EXPECT_GT(r->candidates[0].reduced_chi2, 100);  // gross misfit, 1 ± 0.18 expected
  EXPECT_THAT(r->warnings, ::testing::Contains(HasSubstr("does not fit")));
}

// Stated uncertainties 5x smaller than the real noise: chi2/dof ≈ 25, the fit warns, and the
// model-misfit term (Birge ratio) brings the reported delay uncertainty back to the real
// scatter, which the covariance alone would understate 5-fold.
TEST(ResponseModelTest, UnderstatedUncertaintiesGetAModelMisfitTerm) {
  const Truth truth;
  const std::vector<double> f = LogSpaced(1, 1000, 31);
  std::mt19937_64 rng(19);
  double e2 = 0, u = 0;
  for (int k = 0; k < kTrials; ++k) {
    std::vector<ResponsePoint> pts = Measure(truth, f, 1e-3, 0.1, rng);
    for (ResponsePoint& p : pts) {
      p.sensitivity_uncertainty /= 5;
      p.phase_lag_uncertainty_deg /= 5;
    }
    Result<ResponseModelResult> r = FitResponseModel(pts);
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_EQ(r->model, ResponseModelKind::kLowPass2Delay);
    ASSERT_EQ(r->delay_budget.components().size(), 3u);  // fit, misfit, reference timing
    EXPECT_THAT(r->delay_budget.components()[1].name, HasSubstr("model misfit"));
    e2 += std::pow(r->delay_s - (truth.tau + 2 * truth.zeta / (2 * kPi * truth.fn)), 2);
    u += r->delay_uncertainty_s;
  }
  EXPECT_NEAR(std::sqrt(e2 / kTrials) / (u / kTrials), 1, kScatterTol);
}

// Without stated uncertainties the covariance is scaled by χ²/ν: with equal noise in
// both parts (0.1 % and 0.1° = 0.00175 rad, about equal in the 1 rad ≡ 1 weighting)
// the reported σ still matches the scatter.
TEST(ResponseModelTest, UnweightedFitScalesTheCovariance) {
  const Truth truth;
  const std::vector<double> f = LogSpaced(1, 1000, 31);
  std::mt19937_64 rng(17);
  double e2 = 0, u = 0;
  for (int k = 0; k < kTrials; ++k) {
    Result<ResponseModelResult> r =
        FitResponseModel(Measure(truth, f, 1e-3, 0.1, rng, /*give_u=*/false));
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_FALSE(r->weighted);
    ASSERT_EQ(r->model, ResponseModelKind::kLowPass2Delay);
    e2 += std::pow(Param(*r, "natural_frequency_hz") - truth.fn, 2);
    u += Param(*r, "natural_frequency_hz", true);
  }
  EXPECT_NEAR(std::sqrt(e2 / kTrials) / (u / kTrials), 1, kScatterTol);
}

TEST(ResponseModelTest, RejectsBadInput) {
  std::vector<ResponsePoint> one = {{10, 1, 0}};
  EXPECT_THAT(FitResponseModel(one).status().message(), HasSubstr("at least 2"));
  std::vector<ResponsePoint> neg = {{10, 1, 0}, {20, -1, 1}, {30, 1, 2}};
  EXPECT_THAT(FitResponseModel(neg).status().message(), HasSubstr("sensitivity must be > 0"));
  std::vector<ResponsePoint> zero_f = {{0, 1, 0}, {20, 1, 1}};
  EXPECT_THAT(FitResponseModel(zero_f).status().message(), HasSubstr("frequency_hz must be > 0"));
  std::vector<ResponsePoint> partial = {{10, 1, 0, 0.001, 0.1}, {20, 1, 1}, {30, 1, 2}};
  EXPECT_THAT(FitResponseModel(partial).status().message(), HasSubstr("every point or for none"));
  std::vector<ResponsePoint> nan = {{10, 1, NAN}, {20, 1, 1}};
  EXPECT_THAT(FitResponseModel(nan).status().message(), HasSubstr("non-finite"));
  std::vector<ResponsePoint> same = {{10, 1, 0}, {10, 1, 1}};
  EXPECT_THAT(FitResponseModel(same).status().message(), HasSubstr("distinct"));
  ResponseModelOptions o;
  o.model = ResponseModelKind::kLowPass2Delay;
  std::vector<ResponsePoint> two = {{10, 1, 0}, {20, 1, 1}};
  EXPECT_THAT(FitResponseModel(two, o).status().message(), HasSubstr("at least 3"));
  EXPECT_EQ(ParseResponseModel("sinc").status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace gyrocal::analysis
