// Seeded recovery of the IEEE Std 952 noise terms by AnalyzeAllan (docs/methods.md §4):
// records from the simulator with known coefficients, each estimate checked against its
// own reported uncertainty.
//
// Reference ("target") for each estimate. The simulated processes are not exactly the
// IEEE 952 model: Kasdin flicker and the Gauss–Markov sum are flat only asymptotically,
// a carry-over quantizer's error is white only for a strong dither, and a sampled random
// walk carries a small white part. Each test therefore also fits the *exact* expected
// Allan variance of the generated sequence (ExpectedAvar below, from the simulator's own
// formulas) at the same τ with the same EDFs: that noise-free fit is what the estimator
// converges to, so target − truth is the model-mismatch systematic (bounded separately,
// from the sim headers) and estimate − target is the statistical error that the reported
// uncertainty must cover.
//
// Calibration of the reported uncertainty σ̂. AnalyzeAllan's fit is the generalised least
// squares of docs/methods.md §4 (the covariance of the Allan points across τ), so σ̂ is
// meant as a standard uncertainty. DISABLED_CalibratePulls runs every scenario below over
// many seeds and prints the pull (estimate − target)/σ̂; the k of each test is 3 SD of
// that measured pull plus its measured mean (numbers at each constant). Run it with
// --gtest_also_run_disabled_tests --gtest_filter=*Calibrate*. DISABLED_ValidationSetupPulls
// does the same for the setup of `gyrocal validate --procedure allan_variance`.
#include <gtest/gtest.h>

#include <boost/math/special_functions/trigamma.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "gyrocal/analysis/allan.h"
#include "gyrocal/analysis/edf.h"
#include "gyrocal/analysis/noise_fit.h"
#include "gyrocal/analysis/units.h"
#include "gyrocal/common/check.h"
#include "gyrocal/common/executor.h"
#include "gyrocal/sim/bias_instability.h"
#include "gyrocal/sim/flicker_noise.h"
#include "gyrocal/sim/gyro_model.h"
#include "gyrocal/sim/noise.h"
#include "gyrocal/sim/presets.h"

namespace gyrocal {
namespace {

using analysis::AllanOptions;
using analysis::AllanPoint;
using analysis::AllanResult;
using analysis::AnalyzeAllan;
using analysis::AvarPoint;
using analysis::FitAllanNoise;
using analysis::kNumNoiseTerms;
using analysis::kPi;
using analysis::NoiseFitSummary;
using analysis::NoiseTerm;
using analysis::NoiseTermKey;
using analysis::NoiseTermReport;
using sim::BiasInstabilityModel;
using sim::GyroErrorParams;
using sim::GyroModel;

constexpr double kSecondsPerHour = 3600.0;
constexpr double kSqrtSecondsPerSqrtHour = 60.0;
constexpr int kThreads = 2;

// Customary unit per native deg/s-based unit, in NoiseTerm order (allan.cc): Q deg, N
// deg/√h, B deg/h, K deg/h/√h, R deg/h².
constexpr std::array<double, kNumNoiseTerms> kCustomaryPerNative = {
    1.0, kSqrtSecondsPerSqrtHour, kSecondsPerHour, (kSecondsPerHour * kSqrtSecondsPerSqrtHour),
    (kSecondsPerHour * kSecondsPerHour)};

std::size_t Index(NoiseTerm t) { return static_cast<std::size_t>(t); }

// ---------------------------------------------------------------------------------------
// Truth and exact expected Allan variance of a GyroModel record (zero input rate,
// scale factor 1, output deg/s).

// The injected coefficients in customary units, NoiseTerm order.
std::array<double, kNumNoiseTerms> InjectedTerms(const GyroErrorParams& p) {
  return {p.angle_quantum_deg / std::sqrt(12.0), p.arw_deg_per_sqrt_h, p.bias_instability_deg_per_h,
          p.rrw_deg_per_h_per_sqrt_h, p.rate_ramp_deg_per_h2};
}

// Allan variance ((deg/s)²) at τ = m·dt of the sequence GyroModel generates, as a sum of
// its independent parts, each from the simulator's own exact formula:
//   white        σ_w²/m, σ_w = N/√dt                                       (noise.h)
//   random walk  s²·(2m² + 1)/(6m), s = K·√dt                              (noise.h)
//   GM sum       GaussMarkovSum::SampledAllanVariance(m)          (bias_instability.h)
//   flicker      B²·Σ_j g_j²/2, g the Allan filter convolved with the Kasdin
//                coefficients (flicker_noise.h; as sim/flicker_noise_test.cc)
//   ramp         R²τ²/2 (exact for a line)
//   quantizer    (6R_0 − 8R_m + 2R_2m)/(2τ²) with R_j the autocovariance of the carry-over
//                residual r_k (the output angle is the true angle minus r_k). r_k is the
//                true angle wrapped into [−q/2, q/2); for a Gaussian angle step of variance
//                V_j over j samples and a uniform start, the Fourier series of the sawtooth
//                gives R_j = q²/(2π²)·Σ_n exp(−2π²n²V_j/q²)/n², R_0 = q²/12. V_j is taken
//                from the white part alone (j·σ_w²·dt²): R_j matters only for j of a few
//                samples, where the other parts add < 1e-3 of that variance here. The cross
//                terms vanish because the wrapped angle is uniform and independent of
//                later steps.
class ExpectedAvar {
 public:
  explicit ExpectedAvar(const GyroErrorParams& p) : dt_(1.0 / p.sample_rate_hz) {
    white_var_ = std::pow(p.arw_deg_per_sqrt_h / kSqrtSecondsPerSqrtHour, 2) / dt_;
    rrw_step_var_ =
        std::pow(p.rrw_deg_per_h_per_sqrt_h / (kSecondsPerHour * kSqrtSecondsPerSqrtHour), 2) * dt_;
    ramp_ = p.rate_ramp_deg_per_h2 / (kSecondsPerHour * kSecondsPerHour);
    quantum_ = p.angle_quantum_deg;
    const double b_dps = p.bias_instability_deg_per_h / kSecondsPerHour;
    if (b_dps > 0 && p.bias_instability_model == BiasInstabilityModel::kGaussMarkovSum) {
      auto gm = sim::GaussMarkovSum::Create({.bias_instability = b_dps,
                                             .tau_min_s = p.bias_instability_tau_min_s,
                                             .tau_max_s = p.bias_instability_tau_max_s,
                                             .dt_s = dt_},
                                            0);
      GYROCAL_CHECK(gm.ok(), "GaussMarkovSum options");
      gm_ = std::make_unique<sim::GaussMarkovSum>(std::move(*gm));
    }
    if (b_dps > 0 && p.bias_instability_model == BiasInstabilityModel::kFlicker) {
      flicker_b_ = b_dps;
      const std::vector<double> h = sim::KasdinFlickerCoefficients(p.flicker_filter_length);
      flicker_prefix_.resize(h.size());
      double s = 0;
      for (std::size_t i = 0; i < h.size(); ++i) flicker_prefix_[i] = s += h[i];
    }
  }

  double operator()(std::int64_t m) const {
    const double md = static_cast<double>(m);
    const double tau = md * dt_;
    double v = white_var_ / md + rrw_step_var_ * (2 * md * md + 1) / (6 * md) +
               ramp_ * ramp_ * tau * tau / 2;
    if (gm_) v += gm_->SampledAllanVariance(m);
    if (!flicker_prefix_.empty()) v += FlickerAvar(m);
    return v + Quantization(m);
  }

  // The quantizer's part alone.
  double Quantization(std::int64_t m) const {
    if (quantum_ <= 0) return 0;
    const double tau = static_cast<double>(m) * dt_;
    return (6 * ResidualCov(0) - 8 * ResidualCov(m) + 2 * ResidualCov(2 * m)) / (2 * tau * tau);
  }

 private:
  double FlickerAvar(std::int64_t m) const {
    const auto length = static_cast<std::int64_t>(flicker_prefix_.size());
    auto big_h = [&](std::int64_t j) {
      return j < 0 ? 0.0 : flicker_prefix_[static_cast<std::size_t>(std::min(j, length - 1))];
    };
    double sum = 0;
    for (std::int64_t j = 0; j < length + 2 * m - 1; ++j) {
      const double g = (2 * big_h(j - m) - big_h(j) - big_h(j - 2 * m)) / static_cast<double>(m);
      sum += g * g;
    }
    return flicker_b_ * flicker_b_ * sum / 2;
  }

  double ResidualCov(std::int64_t lag) const {
    const double q2 = quantum_ * quantum_;
    if (lag == 0) return q2 / 12;
    const double step_var = static_cast<double>(lag) * white_var_ * dt_ * dt_;
    double s = 0;
    for (int n = 1; n <= 64; ++n) {
      const double term = std::exp(-2 * kPi * kPi * n * n * step_var / q2) / (n * n);
      s += term;
      if (term < 1e-18 * s) break;
    }
    return q2 / (2 * kPi * kPi) * s;
  }

  double dt_;
  double white_var_ = 0;
  double rrw_step_var_ = 0;
  double ramp_ = 0;
  double quantum_ = 0;
  std::unique_ptr<sim::GaussMarkovSum> gm_;
  double flicker_b_ = 0;
  std::vector<double> flicker_prefix_;
};

// ---------------------------------------------------------------------------------------
// Scenarios (shared by the tests and DISABLED_CalibratePulls).

struct Scenario {
  const char* name;
  GyroErrorParams params;
  std::size_t n_samples;
};

GyroErrorParams Base(double sample_rate_hz) {
  GyroErrorParams p;
  p.sample_rate_hz = sample_rate_hz;
  return p;
}

// 1: white rate noise only, N = 0.05 deg/√h at 100 Hz, 2^20 samples (2.9 h).
Scenario WhiteScenario() {
  GyroErrorParams p = Base(100);
  p.arw_deg_per_sqrt_h = 0.05;
  return {"white", p, std::size_t{1} << 20};
}

// 2: rate random walk K = 1 deg/h/√h (top of the tactical range) + N = 0.05 deg/√h. The
// crossover √3·N/K is 312 s, so a 29 h record (10 Hz, 2^20 samples) gives K seven
// octaves of its own.
Scenario RrwScenario() {
  GyroErrorParams p = Base(10);
  p.arw_deg_per_sqrt_h = 0.05;
  p.rrw_deg_per_h_per_sqrt_h = 1.0;
  return {"rrw", p, std::size_t{1} << 20};
}

// 3: Kasdin flicker B = 0.5 deg/h + N = 0.05 deg/√h at 100 Hz, 2^20 samples; flat from the
// crossover (N/(0.664·B))² = 82 s to the end. L = 2^22 = 4·n keeps the longest τ (n/2) at
// L/8, inside the 1/f range (flicker_noise.h).
Scenario FlickerScenario() {
  GyroErrorParams p = Base(100);
  p.arw_deg_per_sqrt_h = 0.05;
  p.bias_instability_deg_per_h = 0.5;
  p.bias_instability_model = BiasInstabilityModel::kFlicker;
  p.flicker_filter_length = std::int64_t{1} << 22;
  return {"flicker", p, std::size_t{1} << 20};
}

// Per-sample angle step of the white part, deg: σ_Δθ = N·√dt.
double WhiteAngleStepDeg(const GyroErrorParams& p) {
  return p.arw_deg_per_sqrt_h / kSqrtSecondsPerSqrtHour * std::sqrt(1.0 / p.sample_rate_hz);
}

// 4: Δθ quantizer on white rate noise, quantum = σ_Δθ / dither. At τ0 the quantization
// term 3Q²/τ0² = q²/(4τ0²) and the white term σ_Δθ²/τ0² stand in the ratio
// 1/(4·dither²): Q is the largest term somewhere only for dither < 0.5.
Scenario QuantizedScenario(double dither) {
  GyroErrorParams p = Base(100);
  p.arw_deg_per_sqrt_h = 0.05;
  p.angle_quantum_deg = WhiteAngleStepDeg(p) / dither;
  return {"quantized", p, std::size_t{1} << 20};
}
// Dither 0.45: Q is the largest term at τ0 (ratio 1.23). The residual is then slightly
// correlated (R_1/R_0 = 0.011), which ExpectedAvar carries.
constexpr double kResolvableDither = 0.45;
// Dither 1: the header's condition for a white quantization error (R_1/R_0 = 1.6e-9).
constexpr double kWhiteErrorDither = 1.0;

// 5: the "tactical" preset (docs/simulator.md "Gyro presets": N 0.05 deg/√h,
// B 0.3 deg/h Gauss–Markov sum over 0.1…1e4 s, K 0.3 deg/h/√h, 1.5 µrad pulses, 1.2 deg/h
// bias) at 200 Hz instead of 400 Hz, so that 2^21 samples span 2.9 h within the budget.
Scenario TacticalScenario() {
  auto p = sim::GyroPreset("tactical");
  GYROCAL_CHECK(p.ok(), "tactical preset");
  p->sample_rate_hz = 200;
  return {"tactical", *p, std::size_t{1} << 21};
}

// ---------------------------------------------------------------------------------------
// Analysis.

std::vector<double> Simulate(const GyroErrorParams& p, std::uint64_t seed, std::size_t n) {
  auto gyro = GyroModel::Create(p, seed);
  GYROCAL_CHECK(gyro.ok(), "GyroModel parameters");
  std::vector<double> y(n);
  for (double& v : y) v = (*gyro)->Step(0.0);
  return y;
}

struct Recovery {
  AllanResult result;
  // The same fit on ExpectedAvar at the same τ with the same EDFs, native units.
  NoiseFitSummary target;
  // Share of the quantizer in the expected Allan variance, per point.
  std::vector<double> quantization_share;
};

Recovery AnalyzeWithTarget(const std::vector<double>& y, const GyroErrorParams& p,
                           AllanOptions options, Executor* executor) {
  options.sample_rate_hz = p.sample_rate_hz;
  options.executor = executor;
  auto r = AnalyzeAllan(y, options);
  GYROCAL_CHECK(r.ok(), "AnalyzeAllan failed on a simulated record");
  const ExpectedAvar expected(p);
  std::vector<AvarPoint> curve;
  std::vector<double> share;
  for (const AllanPoint& pt : r->points) {
    const double avar = expected(pt.m);
    curve.push_back({pt.tau_s, avar, pt.edf});
    share.push_back(expected.Quantization(pt.m) / avar);
  }
  auto target = FitAllanNoise(curve, options.noise_fit);
  GYROCAL_CHECK(target.ok(), "noise fit of the expected curve");
  return {std::move(*r), *target, std::move(share)};
}

Recovery RunScenario(const Scenario& s, std::uint64_t seed, Executor* executor,
                     AllanOptions options = {}) {
  return AnalyzeWithTarget(Simulate(s.params, seed, s.n_samples), s.params, options, executor);
}

double TargetCustomary(const Recovery& r, NoiseTerm t) {
  return r.target.terms[Index(t)].value * kCustomaryPerNative[Index(t)];
}

// x = A⁻¹·b for a symmetric positive definite A (n × n, row-major), by Cholesky.
std::vector<double> SolveSpd(std::vector<double> a, std::vector<double> b) {
  const std::size_t n = b.size();
  for (std::size_t j = 0; j < n; ++j) {
    for (std::size_t k = 0; k < j; ++k) a[j * n + j] -= a[j * n + k] * a[j * n + k];
    GYROCAL_CHECK(a[j * n + j] > 0, "SolveSpd: not positive definite");
    a[j * n + j] = std::sqrt(a[j * n + j]);
    for (std::size_t i = j + 1; i < n; ++i) {
      for (std::size_t k = 0; k < j; ++k) a[i * n + j] -= a[i * n + k] * a[j * n + k];
      a[i * n + j] /= a[j * n + j];
    }
  }
  for (std::size_t i = 0; i < n; ++i) {  // L y = b
    for (std::size_t k = 0; k < i; ++k) b[i] -= a[i * n + k] * b[k];
    b[i] /= a[i * n + i];
  }
  for (std::size_t i = n; i-- > 0;) {  // Lᵀ x = y
    for (std::size_t k = i + 1; k < n; ++k) b[i] -= a[k * n + i] * b[k];
    b[i] /= a[i * n + i];
  }
  return b;
}

// How strongly the fit's own χ² excludes term `t` at its reported upper limit UL,
// UL² = a + 2σ_a (noise_fit.h), to first order: adding ΔA = UL² − a of the term to the
// fitted curve moves the log of point i by ΔA·J_i, J_i = f_t(τ_i)/model_i, so in the
// fit's metric — the generalised least squares of methods.md §4, log covariance Σ with
// the correlations of OverlappingAvarCovariance at the fitted model and variances
// ψ′(ν_i/2) at the model EDFs the fit used, times its covariance scale when applied —
// with the other terms held, Z = ΔA·√(JᵀΣ⁻¹J). That is 2σ_a/σ_a|others, which is >= 2
// because the marginal σ_a the fit uses is at least the conditional one; it equals
// 2/√(1 − ρ²), ρ the multiple correlation of the term with the free ones.
double UpperLimitExclusion(const AllanResult& r, NoiseTerm t) {
  const NoiseFitSummary& fit = r.noise_fit;
  GYROCAL_CHECK(fit.generalized && fit.model_edf.size() == r.points.size(),
                "UpperLimitExclusion: expects the generalised fit of every point");
  std::array<double, kNumNoiseTerms> c{}, a{};
  for (int j = 0; j < kNumNoiseTerms; ++j) {
    c[j] = fit.terms[j].value;
    a[j] = fit.terms[j].variance_scale;
  }
  const auto& term = fit.terms[Index(t)];
  const double added = term.upper_limit * term.upper_limit - term.variance_scale;
  const double scale = fit.covariance_scaled ? fit.reduced_chi2 : 1.0;
  std::vector<std::int64_t> m;
  for (const AllanPoint& p : r.points) m.push_back(p.m);
  const std::vector<double> cov =
      analysis::OverlappingAvarCovariance(m, r.n_samples + 1, 1.0 / r.sample_rate_hz, a);
  const std::size_t n = m.size();
  std::vector<double> log_cov(n * n), jt(n);
  for (std::size_t i = 0; i < n; ++i) {
    jt[i] = analysis::NoiseTermAvar(t, 1.0, r.points[i].tau_s) /
            analysis::NoiseModelAvar(c, r.points[i].tau_s);
    for (std::size_t k = 0; k < n; ++k) {
      log_cov[i * n + k] = cov[i * n + k] / std::sqrt(cov[i * n + i] * cov[k * n + k]) *
                           std::sqrt(boost::math::trigamma(fit.model_edf[i] / 2) *
                                     boost::math::trigamma(fit.model_edf[k] / 2));
    }
  }
  const std::vector<double> x = SolveSpd(log_cov, jt);
  double j2 = 0;
  for (std::size_t i = 0; i < n; ++i) j2 += jt[i] * x[i];
  return added * std::sqrt(j2 / scale);
}

// Points whose 95 % upper bound the term alone, at its upper limit, would exceed: where a
// term that large would visibly lift the curve above the data.
constexpr double kVisibleConfidence = 0.95;
int PointsExceededAtUpperLimit(const AllanResult& r, NoiseTerm t) {
  const double ul = r.noise_fit.terms[Index(t)].upper_limit;
  int count = 0;
  for (const AllanPoint& p : r.points) {
    auto ci = analysis::ChiSquareInterval(p.adev, p.edf, kVisibleConfidence);
    GYROCAL_CHECK(ci.ok(), "chi-square interval");
    if (std::sqrt(analysis::NoiseTermAvar(t, ul, p.tau_s)) > ci->hi) ++count;
  }
  return count;
}

void PrintTerm(const char* scenario, const Recovery& r, NoiseTerm t, double truth) {
  const NoiseTermReport& rep = r.result.noise[Index(t)];
  const double target = TargetCustomary(r, t);
  if (rep.resolved) {
    std::printf("[recovery] %-10s %-18s %.6g +- %.3g %s (truth %.6g, target %.6g, pull %+.2f)\n",
                scenario, std::string(NoiseTermKey(t)).c_str(), rep.value, rep.uncertainty,
                rep.unit.c_str(), truth, target, (rep.value - target) / rep.uncertainty);
  } else {
    std::printf("[recovery] %-10s %-18s not resolved, upper limit %.3g %s (truth %.6g)\n", scenario,
                std::string(NoiseTermKey(t)).c_str(), rep.upper_limit, rep.unit.c_str(), truth);
  }
}

// `t` is resolved and within k·σ̂ of the target; the target is within max_systematic_rel
// of the truth.
void ExpectRecovered(const char* scenario, const Recovery& r, NoiseTerm t, double truth,
                     double k_sigma, double max_systematic_rel) {
  SCOPED_TRACE(std::string(scenario) + " " + std::string(NoiseTermKey(t)));
  PrintTerm(scenario, r, t, truth);
  const NoiseTermReport& rep = r.result.noise[Index(t)];
  ASSERT_TRUE(rep.resolved);
  const double target = TargetCustomary(r, t);
  EXPECT_NEAR(target, truth, max_systematic_rel * truth) << "model-mismatch systematic";
  EXPECT_NEAR(rep.value, target, k_sigma * rep.uncertainty)
      << "truth " << truth << ", uncertainty " << rep.uncertainty;
}

void ExpectNotResolved(const char* scenario, const Recovery& r, NoiseTerm t, double truth) {
  SCOPED_TRACE(std::string(scenario) + " " + std::string(NoiseTermKey(t)));
  PrintTerm(scenario, r, t, truth);
  const NoiseTermReport& rep = r.result.noise[Index(t)];
  EXPECT_FALSE(rep.resolved) << "value " << rep.value << " +- " << rep.uncertainty;
  EXPECT_TRUE(std::isfinite(rep.upper_limit));
  EXPECT_GE(rep.upper_limit, 0);
}

// ---------------------------------------------------------------------------------------
// Tolerances. "Measured" numbers come from DISABLED_CalibratePulls (seeds 1…n of each
// scenario), run with the power-law noise identification kept monotone in τ (a local
// patch of allan.cc, the fix CountSpuriousPhaseNoise asks for). With today's allan.cc the
// misidentified seeds (≈ 9 % of white-noise records) widen the pull SD by up to 0.5.

// k for N: |mean| + 3 SD of the pull (estimate − target)/σ̂. Over the scenarios the pull
// SD is 0.87 … 1.09 and the mean −0.29 … +0.52 (white, 300 seeds: −0.29, 0.96; tactical,
// 100 seeds: +0.07, 1.09; quantized at dither 0.45, 200 seeds: +0.52, 0.87, the Q–N
// correlation under a quantizer whose error is not quite white, which the target fit of
// the exact curve weighs differently).
constexpr double kArwPullK = 0.6 + 3 * 1.1;
// k for K: RrwScenario, 200 seeds: pull mean −0.31, SD 0.77 (the fit now uses the exact
// mean of ln(χ²_ν/ν) at the few low-EDF points that carry K).
constexpr double kRrwPullK = 0.4 + 3 * 0.8;
// k for B: FlickerScenario, 100 seeds: pull mean −0.10, SD 0.90; TacticalScenario
// (Gauss–Markov sum), the 86 of 100 seeds where B is resolved: +0.18, 0.83.
constexpr double kBiasInstabilityPullK = 0.2 + 3 * 0.9;
// k for Q: QuantizedScenario(0.45), 200 seeds: pull mean −0.47, SD 0.87 (against the
// truth instead of the target: mean −3.4, the −0.8 % systematic of kQuantizerModelRelTol).
constexpr double kQuantizationPullK = 0.5 + 3 * 0.9;
// The realized scatter of N̂/N for white noise, independent of σ̂ (which the fit inflates
// when it goes wrong): WhiteScenario, 300 seeds, robust SD 0.090 % at n = 2^20, 1.31 × the
// Cramér–Rao bound 1/√(2n) = 0.069 % (the log fit of octave points is not efficient). 5 SD
// of that.
constexpr double kArwScatterPerCramerRao = 1.31;
constexpr double kArwScatterK = 5;

// The expected curve of white noise is the IEEE model itself (N²/τ), so the target equals
// the truth up to the solver's convergence (parameter tolerance 1e-14 relative, then
// Newton polish to the roundoff floor) and the rounding of σ_w = N/√dt: 1e-9 leaves five
// decades of margin over both.
constexpr double kExactModelRelTol = 1e-9;
// Sampled random walk: s²(2m² + 1)/(6m) = K²τ/3 + K²·dt²/(6τ); the extra part is white
// (N² gains K²dt²/6, 1e-8 of N² here) and leaves K unbiased; the target moves only by the
// fit's reaction to that and to roundoff: 1e-6.
constexpr double kRrwModelRelTol = 1e-6;
// Kasdin flicker: the discrete filter's excess (+20 % ADEV at τ0, +0.5 % at 10τ0) sits
// below the white noise; the truncated filter lifts the longest τ (L/8) by < 2 % ADEV
// (flicker_noise.h: +1.3 % at L/10, +4.9 % at L/3), so B is high by < 2 %.
constexpr double kFlickerModelRelTol = 0.02;
// ... and the filter's short-τ excess acts as extra white noise: +44 % of a flicker
// variance that is 1.2e-4 of the white one at τ0, so N² gains ≈ 5e-5 and N ≈ 3e-5; 1e-4.
constexpr double kArwUnderFlickerModelRelTol = 1e-4;
// Quantizer at dither 0.45: R_1/R_0 = (6/π²)·exp(−2π²·0.45²) = 0.011 lowers the
// quantization part of the first point by 8·R_1/(6·R_0) = 1.5 %, so Q by up to 1.5 %.
constexpr double kQuantizerModelRelTol = 0.015;
// ... a deficit of 0.8 % of the first point's variance (Q is 55 % of it), which the white
// term partly absorbs: N² moves by less than that, N by < 0.4 %; 0.5 %.
constexpr double kArwUnderQuantizerModelRelTol = 0.005;
// At dither 1 the residual's correlation is (6/π²)·exp(−2π²) = 1.6e-9: the curve is IEEE
// to 1e-8.
constexpr double kWhiteQuantizerModelRelTol = 1e-6;
// Gauss–Markov sum: flat to 0.05 % in continuous time; the sampled sequence is +1.2 % at
// 10·dt, +0.1 % at 100·dt, where white noise dominates: B within 1 %. There the B part is
// < 1e-3 of the white variance, so its excess moves N² by < 1e-5; the quantizer at dither
// 0.69 has R_1/R_0 = 6e-5. N within 1e-3.
constexpr double kGaussMarkovModelRelTol = 0.01;
constexpr double kArwUnderGaussMarkovModelRelTol = 1e-3;

// ADEV inside its 95 % interval: of n points ≈ 0.05·n outside (1.0 for 20 points,
// binomial SD 0.97). Adjacent octaves are positively correlated, which widens the spread
// of the count; allowing 1 + 4 SD = 5 outside covers a correlation inflation of 1.3.
constexpr double kCiConfidence = 0.95;
constexpr int kMaxOutsideCi = 5;

// Upper limits of unresolved terms. Z (UpperLimitExclusion) >= 2 by construction, up to
// the rounding of the SVD covariance (1e-12 relative). The limit must also not be so loose
// that the term alone would rise above the data: each point's 95 % upper bound lies below
// the true curve with probability 2.5 %, mostly at the long-τ, low-EDF points where a
// B, K or R term would show (≈ 8 of them: 0.2 expected); 1 allowed. Measured: never 2 in
// ≈ 3600 term-records (today's misidentified seeds: up to 3 %). (Whether the limits cover a
// present term at their nominal ~97.7 % is UpperLimitCoversAPresentTerm.)
constexpr double kMinUpperLimitZ = 2 * (1 - 1e-6);
constexpr int kMaxPointsExceededAtUpperLimit = 1;

// False resolutions of absent terms: a term is resolved at a >= 2σ_a (one-sided 2.3 % for
// a Gaussian a, less because a sits on its bound half the time): over 20 seeds × 4 absent
// terms at most 1.8 expected, SD 1.3: 1.8 + 3·1.3 → 6. Measured (white): 0.4 % of
// term-records, i.e. 0.3 expected (1.0 % with today's misidentified seeds).
constexpr int kMaxFalseResolutions = 6;

void ExpectUpperLimitsConsistent(const char* scenario, const Recovery& r,
                                 std::initializer_list<NoiseTerm> terms) {
  for (NoiseTerm t : terms) {
    if (r.result.noise[Index(t)].resolved) continue;  // reported by ExpectNotResolved
    const double z = UpperLimitExclusion(r.result, t);
    const int below = PointsExceededAtUpperLimit(r.result, t);
    std::printf(
        "[recovery] %-10s %-18s upper limit: Z %.2f, above the 95 %% bound at %d "
        "points\n",
        scenario, std::string(NoiseTermKey(t)).c_str(), z, below);
    EXPECT_GE(z, kMinUpperLimitZ) << NoiseTermKey(t) << ": tighter than 2 sigma";
    EXPECT_LE(below, kMaxPointsExceededAtUpperLimit) << NoiseTermKey(t) << ": looser than the data";
  }
}

// Noise identification where the record has no phase noise: the simulated records have
// phase-type noise (white PM, alpha +2) only from the quantizer, so at τ where it is
// below kPhaseNoiseShare of the expected Allan variance an identified alpha of +1 or +2 is
// wrong, and a harmful one: the PM EDF is ≈ n/2 at every τ instead of ≈ n/m for white FM,
// so such a point outweighs all others in the fit. Returns the number of such points.
constexpr double kPhaseNoiseShare = 0.1;
int CountSpuriousPhaseNoise(const std::string& what, const Recovery& r) {
  int count = 0;
  for (std::size_t i = 0; i < r.result.points.size(); ++i) {
    const AllanPoint& p = r.result.points[i];
    if (p.noise_alpha <= 0 || r.quantization_share[i] >= kPhaseNoiseShare) continue;
    ++count;
    std::printf(
        "[recovery] %s: tau %.4g s identified as alpha %+d (%s), edf %.4g; white FM "
        "would give %.4g\n",
        what.c_str(), p.tau_s, p.noise_alpha, p.noise_alpha_measured ? "measured" : "inherited",
        p.edf, *analysis::GreenhallEdf(0, 2, p.m, r.result.n_samples + 1, true, false));
  }
  return count;
}

// ---------------------------------------------------------------------------------------
// 1. White rate noise.

TEST(AllanRecoveryTest, WhiteRateNoiseGivesArwAndNothingElse) {
  ThreadPool pool(kThreads);
  const Scenario s = WhiteScenario();
  const auto truth = InjectedTerms(s.params);
  AllanOptions options;
  options.confidence = kCiConfidence;
  const Recovery r = RunScenario(s, 1, &pool, options);

  EXPECT_EQ(CountSpuriousPhaseNoise(s.name, r), 0);
  ExpectRecovered(s.name, r, NoiseTerm::kAngleRandomWalk, truth[1], kArwPullK, kExactModelRelTol);
  const NoiseTermReport& n = r.result.noise[Index(NoiseTerm::kAngleRandomWalk)];
  const double sigma_w = WhiteAngleStepDeg(s.params) * s.params.sample_rate_hz;
  EXPECT_NEAR(n.per_sample_sigma, sigma_w, kArwPullK * n.uncertainty / n.value * sigma_w)
      << "per-sample sigma against the simulator's";
  const auto absent = {NoiseTerm::kQuantization, NoiseTerm::kBiasInstability,
                       NoiseTerm::kRateRandomWalk, NoiseTerm::kRateRamp};
  for (NoiseTerm t : absent) ExpectNotResolved(s.name, r, t, 0.0);
  ExpectUpperLimitsConsistent(s.name, r, absent);

  // ADEV against σ_w/√m, the exact value for white noise, inside its own 95 % interval.
  int outside = 0;
  for (const AllanPoint& p : r.result.points) {
    const double theory = sigma_w / std::sqrt(static_cast<double>(p.m));
    if (theory < p.adev_lo || theory > p.adev_hi) {
      ++outside;
      std::printf(
          "[recovery] white: tau %.4g s adev %.4g outside [%.4g, %.4g] (theory %.4g, "
          "edf %.4g)\n",
          p.tau_s, p.adev, p.adev_lo, p.adev_hi, theory, p.edf);
    }
  }
  EXPECT_LE(outside, kMaxOutsideCi) << "of " << r.result.points.size() << " points";
}

// The same over 20 seeds, against the truth with a tolerance that does not depend on σ̂.
TEST(AllanRecoveryTest, WhiteRateNoiseAcrossSeeds) {
  ThreadPool pool(kThreads);
  const Scenario s = WhiteScenario();
  const double truth = s.params.arw_deg_per_sqrt_h;
  const double tol =
      kArwScatterK * kArwScatterPerCramerRao / std::sqrt(2.0 * static_cast<double>(s.n_samples));
  constexpr int kSeeds = 20;
  int false_resolutions = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const std::string what = "white seed " + std::to_string(seed);
    SCOPED_TRACE(what);
    const Recovery r = RunScenario(s, static_cast<std::uint64_t>(seed), &pool);
    EXPECT_EQ(CountSpuriousPhaseNoise(what, r), 0);
    const NoiseTermReport& n = r.result.noise[Index(NoiseTerm::kAngleRandomWalk)];
    ASSERT_TRUE(n.resolved);
    EXPECT_NEAR(n.value / truth, 1.0, tol) << "N " << n.value << " +- " << n.uncertainty;
    for (NoiseTerm t : {NoiseTerm::kQuantization, NoiseTerm::kBiasInstability,
                        NoiseTerm::kRateRandomWalk, NoiseTerm::kRateRamp}) {
      if (r.result.noise[Index(t)].resolved) ++false_resolutions;
    }
  }
  EXPECT_LE(false_resolutions, kMaxFalseResolutions);
}

// ---------------------------------------------------------------------------------------
// 2. Rate random walk.

TEST(AllanRecoveryTest, RateRandomWalkAndWhiteNoise) {
  ThreadPool pool(kThreads);
  const Scenario s = RrwScenario();
  const auto truth = InjectedTerms(s.params);
  const Recovery r = RunScenario(s, 2, &pool);
  EXPECT_EQ(CountSpuriousPhaseNoise(s.name, r), 0);
  ExpectRecovered(s.name, r, NoiseTerm::kRateRandomWalk, truth[3], kRrwPullK, kRrwModelRelTol);
  ExpectRecovered(s.name, r, NoiseTerm::kAngleRandomWalk, truth[1], kArwPullK, kRrwModelRelTol);
  const auto absent = {NoiseTerm::kQuantization, NoiseTerm::kBiasInstability, NoiseTerm::kRateRamp};
  for (NoiseTerm t : absent) ExpectNotResolved(s.name, r, t, 0.0);
  ExpectUpperLimitsConsistent(s.name, r, absent);
}

// ---------------------------------------------------------------------------------------
// 3. Flicker (bias instability).

TEST(AllanRecoveryTest, FlickerBiasInstabilityAndWhiteNoise) {
  ThreadPool pool(kThreads);
  const Scenario s = FlickerScenario();
  const auto truth = InjectedTerms(s.params);
  const Recovery r = RunScenario(s, 3, &pool);
  EXPECT_EQ(CountSpuriousPhaseNoise(s.name, r), 0);
  ExpectRecovered(s.name, r, NoiseTerm::kBiasInstability, truth[2], kBiasInstabilityPullK,
                  kFlickerModelRelTol);
  ExpectRecovered(s.name, r, NoiseTerm::kAngleRandomWalk, truth[1], kArwPullK,
                  kArwUnderFlickerModelRelTol);
  const auto absent = {NoiseTerm::kQuantization, NoiseTerm::kRateRandomWalk, NoiseTerm::kRateRamp};
  for (NoiseTerm t : absent) ExpectNotResolved(s.name, r, t, 0.0);
  ExpectUpperLimitsConsistent(s.name, r, absent);
}

// ---------------------------------------------------------------------------------------
// 4. Quantization.

TEST(AllanRecoveryTest, QuantizationWhereItDominatesTheFirstPoint) {
  ThreadPool pool(kThreads);
  const Scenario s = QuantizedScenario(kResolvableDither);
  const auto truth = InjectedTerms(s.params);
  EXPECT_DOUBLE_EQ(truth[0],
                   sim::AngleQuantizer(s.params.angle_quantum_deg).IeeeQuantizationCoefficient());
  const Recovery r = RunScenario(s, 4, &pool);
  EXPECT_EQ(CountSpuriousPhaseNoise(s.name, r), 0);
  ExpectRecovered(s.name, r, NoiseTerm::kQuantization, truth[0], kQuantizationPullK,
                  kQuantizerModelRelTol);
  ExpectRecovered(s.name, r, NoiseTerm::kAngleRandomWalk, truth[1], kArwPullK,
                  kArwUnderQuantizerModelRelTol);
  const auto absent = {NoiseTerm::kBiasInstability, NoiseTerm::kRateRandomWalk,
                       NoiseTerm::kRateRamp};
  for (NoiseTerm t : absent) ExpectNotResolved(s.name, r, t, 0.0);
  ExpectUpperLimitsConsistent(s.name, r, absent);
}

// With a dither strong enough for a white quantization error, Q is below N at every
// measured τ (ratio 1/(4·dither²) = 0.25 at τ0): the fit measures it, but the report calls
// it not resolved because it is the largest term nowhere (noise_fit.h). The raw fit still
// recovers it, and the reported upper limit covers it.
TEST(AllanRecoveryTest, QuantizationWithWhiteErrorIsMeasuredButNotDominant) {
  ThreadPool pool(kThreads);
  const Scenario s = QuantizedScenario(kWhiteErrorDither);
  const auto truth = InjectedTerms(s.params);
  const Recovery r = RunScenario(s, 5, &pool);
  EXPECT_EQ(CountSpuriousPhaseNoise(s.name, r), 0);
  const auto& raw = r.result.noise_fit.terms[Index(NoiseTerm::kQuantization)];
  std::printf(
      "[recovery] %-10s quantization (raw fit) %.6g +- %.3g deg, a/sigma_a %.3g "
      "(truth %.6g, target %.6g)\n",
      s.name, raw.value, raw.uncertainty, raw.variance_scale / raw.variance_scale_uncertainty,
      truth[0], TargetCustomary(r, NoiseTerm::kQuantization));
  ExpectNotResolved(s.name, r, NoiseTerm::kQuantization, truth[0]);
  EXPECT_GE(r.result.noise[Index(NoiseTerm::kQuantization)].upper_limit, truth[0]);
  EXPECT_NEAR(TargetCustomary(r, NoiseTerm::kQuantization), truth[0],
              kWhiteQuantizerModelRelTol * truth[0]);
  EXPECT_NEAR(raw.value, TargetCustomary(r, NoiseTerm::kQuantization),
              kQuantizationPullK * raw.uncertainty);
  ExpectRecovered(s.name, r, NoiseTerm::kAngleRandomWalk, truth[1], kArwPullK,
                  kWhiteQuantizerModelRelTol);
}

// ---------------------------------------------------------------------------------------
// 5. Everything at tactical grade.

TEST(AllanRecoveryTest, TacticalGradeAllTerms) {
  ThreadPool pool(kThreads);
  const Scenario s = TacticalScenario();
  const auto truth = InjectedTerms(s.params);
  const Recovery r = RunScenario(s, 6, &pool);
  EXPECT_EQ(CountSpuriousPhaseNoise(s.name, r), 0);
  // Which terms this record can resolve, from the fit of the exact expected curve (the
  // estimator's limit): N and B with margin (a/σ_a 672 and 4.4). Q (dither 0.69) is below
  // N everywhere; K overtakes B only beyond 3(0.664·B/K)² = 4800 s, at the last point
  // (edf ≈ 1; a/σ_a 0.3); there is no ramp.
  for (int j = 0; j < kNumNoiseTerms; ++j) {
    const auto& t = r.target.terms[j];
    std::printf("[recovery] %-10s target %-18s a/sigma_a %.3g resolved %d\n", s.name,
                std::string(NoiseTermKey(static_cast<NoiseTerm>(j))).c_str(),
                t.variance_scale / t.variance_scale_uncertainty, t.resolved);
  }
  const std::array<bool, kNumNoiseTerms> resolvable = {false, true, true, false, false};
  for (int j = 0; j < kNumNoiseTerms; ++j) {
    ASSERT_EQ(r.target.terms[j].resolved, resolvable[j]) << "scenario changed: " << j;
  }
  ExpectRecovered(s.name, r, NoiseTerm::kAngleRandomWalk, truth[1], kArwPullK,
                  kArwUnderGaussMarkovModelRelTol);
  ExpectRecovered(s.name, r, NoiseTerm::kBiasInstability, truth[2], kBiasInstabilityPullK,
                  kGaussMarkovModelRelTol);
  const auto absent = {NoiseTerm::kQuantization, NoiseTerm::kRateRandomWalk, NoiseTerm::kRateRamp};
  for (NoiseTerm t : absent) {
    ExpectNotResolved(s.name, r, t, truth[Index(t)]);
    // Nominally one-sided 97.7 % (noise_fit.h); deterministic for the fixed seed.
    EXPECT_GE(r.result.noise[Index(t)].upper_limit, truth[Index(t)]) << NoiseTermKey(t);
  }
  ExpectUpperLimitsConsistent(s.name, r, absent);
}

// ---------------------------------------------------------------------------------------
// 7. Coverage of the reported uncertainty of N (6, units, is allan_recovery_units_test.cc).

TEST(AllanRecoveryTest, ArwUncertaintyCoverage) {
  ThreadPool pool(kThreads);
  // Shorter records (2^16 samples, 11 min at 100 Hz) keep 50 seeds within budget.
  Scenario s = WhiteScenario();
  s.n_samples = std::size_t{1} << 16;
  const double truth = s.params.arw_deg_per_sqrt_h;
  constexpr int kSeeds = 50;
  int covered = 0;
  for (int seed = 101; seed < 101 + kSeeds; ++seed) {
    const Recovery r = RunScenario(s, static_cast<std::uint64_t>(seed), &pool);
    const NoiseTermReport& n = r.result.noise[Index(NoiseTerm::kAngleRandomWalk)];
    ASSERT_TRUE(n.resolved) << "seed " << seed;
    if (std::abs(n.value - truth) < n.uncertainty) ++covered;
  }
  std::printf("[recovery] coverage of |N - truth| < sigma: %d of %d\n", covered, kSeeds);
  // If σ̂ were a true standard uncertainty, covered ~ Binomial(50, 0.683): mean 34.1,
  // SD 3.3, so 3 SD is [24, 44]. The independent-point fit's σ̂, about 1/√2 of the truth
  // here, gave P(|z| < 1/√2) = 0.52, mean 26; the band catches a σ̂ off by more than that
  // (for 2σ̂ too small the coverage is 0.38, mean 19) or 1.6 times too large (0.89, 44).
  constexpr int kMinCovered = 24;
  constexpr int kMaxCovered = 44;
  EXPECT_GE(covered, kMinCovered);
  EXPECT_LE(covered, kMaxCovered);
}

// ---------------------------------------------------------------------------------------
// Upper limits of a present, unresolved term.

// An upper limit is a one-sided bound at a nominal ~97.7 % (noise_fit.h): for a term that
// is present but too weak to resolve it should lie above the truth about that often.
TEST(AllanRecoveryTest, UpperLimitCoversAPresentTerm) {
  ThreadPool pool(kThreads);
  // K = 0.3 deg/h/√h under N = 0.05 deg/√h at 100 Hz, 2^18 samples (44 min): the crossover
  // √3·N/K = 1040 s is at the end of the curve (τ_max = 1311 s), so K is not resolved.
  Scenario s{"weak-rrw", Base(100), std::size_t{1} << 18};
  s.params.arw_deg_per_sqrt_h = 0.05;
  s.params.rrw_deg_per_h_per_sqrt_h = 0.3;
  const double truth = s.params.rrw_deg_per_h_per_sqrt_h;
  constexpr int kSeeds = 40;
  int unresolved = 0;
  int covered = 0;
  for (int seed = 301; seed < 301 + kSeeds; ++seed) {
    const Recovery r = RunScenario(s, static_cast<std::uint64_t>(seed), &pool);
    const NoiseTermReport& k = r.result.noise[Index(NoiseTerm::kRateRandomWalk)];
    if (k.resolved) continue;
    ++unresolved;
    if (k.upper_limit >= truth) ++covered;
  }
  std::printf("[recovery] %s: upper limit >= truth in %d of %d unresolved\n", s.name, covered,
              unresolved);
  // Binomial(n, 0.977) less 3 SD: 36 of 40. Measured over 200 seeds: 97.5 %, all unresolved.
  constexpr double kNominalCoverage = 0.977;
  constexpr int kMinUnresolved = 30;
  ASSERT_GE(unresolved, kMinUnresolved);
  const double n = unresolved;
  EXPECT_GE(covered, std::floor(n * kNominalCoverage -
                                3 * std::sqrt(n * kNominalCoverage * (1 - kNominalCoverage))));
}

// ---------------------------------------------------------------------------------------
// Calibration behind the constants above: pulls over many seeds. Not a test (5 minutes).

struct Stats {
  std::vector<double> v;
  double Mean() const {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  }
  double Sd() const {
    const double m = Mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size()));
  }
  double Median() const {
    std::vector<double> w = v;
    std::nth_element(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(w.size() / 2), w.end());
    return w[w.size() / 2];
  }
  // 1.4826 × the median absolute deviation: the SD for Gaussian data, blind to outliers.
  double RobustSd() const {
    const double m = Median();
    Stats d;
    for (double x : v) d.v.push_back(std::abs(x - m));
    return 1.4826 * d.Median();
  }
  double FractionBelow(double limit) const {
    return static_cast<double>(
               std::count_if(v.begin(), v.end(), [&](double x) { return std::abs(x) < limit; })) /
           static_cast<double>(v.size());
  }
};

TEST(AllanRecoveryTest, DISABLED_CalibratePulls) {
  ThreadPool pool(kThreads);
  struct Case {
    Scenario scenario;
    int seeds;
  };
  const Case cases[] = {{WhiteScenario(), 300},
                        {RrwScenario(), 200},
                        {FlickerScenario(), 100},
                        {QuantizedScenario(kResolvableDither), 200},
                        {QuantizedScenario(kWhiteErrorDither), 100},
                        {TacticalScenario(), 100}};
  for (const Case& c : cases) {
    const auto truth = InjectedTerms(c.scenario.params);
    std::array<Stats, kNumNoiseTerms> pull_target, pull_truth, rel_error, z, below, covers;
    for (int seed = 1; seed <= c.seeds; ++seed) {
      const Recovery r = RunScenario(c.scenario, static_cast<std::uint64_t>(seed), &pool);
      for (int j = 0; j < kNumNoiseTerms; ++j) {
        const NoiseTermReport& rep = r.result.noise[j];
        const auto t = static_cast<NoiseTerm>(j);
        if (!rep.resolved) {
          z[j].v.push_back(UpperLimitExclusion(r.result, t));
          below[j].v.push_back(PointsExceededAtUpperLimit(r.result, t));
          if (truth[j] > 0) covers[j].v.push_back(rep.upper_limit >= truth[j] ? 1 : 0);
          continue;
        }
        pull_target[j].v.push_back((rep.value - TargetCustomary(r, t)) / rep.uncertainty);
        pull_truth[j].v.push_back((rep.value - truth[j]) / rep.uncertainty);
        if (truth[j] > 0) rel_error[j].v.push_back(rep.value / truth[j] - 1);
      }
    }
    for (int j = 0; j < kNumNoiseTerms; ++j) {
      const auto key = std::string(NoiseTermKey(static_cast<NoiseTerm>(j)));
      std::printf("[calibrate] %-10s %-18s resolved %3zu/%d", c.scenario.name, key.c_str(),
                  pull_target[j].v.size(), c.seeds);
      if (!pull_target[j].v.empty()) {
        std::printf(
            "  pull vs target mean %+.2f SD %.2f |pull|<1 %.2f; vs truth mean %+.2f "
            "SD %.2f",
            pull_target[j].Mean(), pull_target[j].Sd(), pull_target[j].FractionBelow(1),
            pull_truth[j].Mean(), pull_truth[j].Sd());
      }
      if (!rel_error[j].v.empty()) {
        std::printf("  rel error median %+.3g robust SD %.3g", rel_error[j].Median(),
                    rel_error[j].RobustSd());
      }
      if (!z[j].v.empty()) {
        std::printf("  UL Z min %.4f, points below max %.0f (seeds with >= 2: %.3f)",
                    *std::min_element(z[j].v.begin(), z[j].v.end()),
                    *std::max_element(below[j].v.begin(), below[j].v.end()),
                    1 - below[j].FractionBelow(1.5));
      }
      if (!covers[j].v.empty()) std::printf("  UL >= truth %.3f", covers[j].Mean());
      std::printf("\n");
    }
  }
}

// The setup of `gyrocal validate --procedure allan_variance` (docs/validation.md §7.1):
// tactical at 200 Hz, one hour. Prints, per term, the raw fit's normalised errors
// against the truth, in the coefficient (value, uncertainty) and the variance scale
// (a, σ_a), and a/σ_a. Not a test (a minute).
TEST(AllanRecoveryTest, DISABLED_ValidationSetupPulls) {
  ThreadPool pool(kThreads);
  Scenario s = TacticalScenario();
  s.n_samples = 720000;
  const auto truth = InjectedTerms(s.params);
  constexpr int kSeeds = 200;
  std::array<Stats, kNumNoiseTerms> ne, ne_a, ratio, at_bound;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const Recovery r = RunScenario(s, static_cast<std::uint64_t>(seed), &pool);
    for (int j = 0; j < kNumNoiseTerms; ++j) {
      const auto& t = r.result.noise_fit.terms[j];
      const double f = kCustomaryPerNative[j];
      ne[j].v.push_back((t.value * f - truth[j]) / (t.uncertainty * f));
      ne_a[j].v.push_back((t.variance_scale - std::pow(truth[j] / f, 2)) /
                          t.variance_scale_uncertainty);
      ratio[j].v.push_back(t.variance_scale_uncertainty > 0
                               ? std::pow(truth[j] / f, 2) / t.variance_scale_uncertainty
                               : 0);
      at_bound[j].v.push_back(t.at_lower_bound ? 1 : 0);
    }
    if (seed == 1) {
      std::printf("[validation] generalized %d rounds %d chi2 %.2f dof %d\n",
                  r.result.noise_fit.generalized, r.result.noise_fit.gls_rounds,
                  r.result.noise_fit.chi2, r.result.noise_fit.dof);
    }
  }
  for (int j = 0; j < kNumNoiseTerms; ++j) {
    auto rms = [](const Stats& st) {
      double q = 0;
      for (double x : st.v) q += x * x;
      return std::sqrt(q / static_cast<double>(st.v.size()));
    };
    std::printf(
        "[validation] %-18s ne mean %+.2f rms %.2f cov2 %.2f | a: mean %+.2f rms %.2f cov2 %.2f | "
        "a_true/sigma_a %.3g at bound %.2f\n",
        std::string(NoiseTermKey(static_cast<NoiseTerm>(j))).c_str(), ne[j].Mean(), rms(ne[j]),
        ne[j].FractionBelow(2), ne_a[j].Mean(), rms(ne_a[j]), ne_a[j].FractionBelow(2),
        ratio[j].Median(), at_bound[j].Mean());
  }
}

}  // namespace
}  // namespace gyrocal
