// Sine fits: exact recovery on noiseless records 0.5 Hz – 1 kHz, the phase convention and
// time origin, the Cramér–Rao bound in a seeded Monte Carlo, the free-frequency fit on a
// clock 50 ppm off, and the errors.
#include "gyrocal/analysis/sine_fit.h"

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
constexpr double kDeg = 180.0 / kPi;

// Noiseless records: the fit's own error is rounding — ~1e-13 relative over 10^5 samples
// (Householder QR is backward stable; the phasor recurrence adds ≤ 64 ulps). These bounds
// keep a 1000× margin below the requirement (sub-ppm, 1e-5°) and still fail on
// any modelling error (a wrong convention or a missed ω·t_c term is ≥ 1e-3).
constexpr double kNoiselessAmplitudeRel = 1e-9;
constexpr double kNoiselessPhaseDeg = 1e-7;
constexpr double kNoiselessFrequencyRel = 1e-12;

struct Record {
  std::vector<double> t, u;
};

// u = amp·cos(2π f t + phase) + offset + drift·t, t_i = t0 + i/fs (+ jitter).
Record Tone(double f_hz, double amp, double phase_rad, double fs_hz, std::size_t n, double t0 = 0,
            double offset = 0, double drift = 0) {
  Record r;
  r.t.resize(n);
  r.u.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r.t[i] = t0 + static_cast<double>(i) / fs_hz;
    r.u[i] = amp * std::cos(2 * kPi * f_hz * r.t[i] + phase_rad) + offset + drift * r.t[i];
  }
  return r;
}

double PhaseErrorDeg(double got_deg, double want_rad) {
  return std::remainder(got_deg - want_rad * kDeg, 360.0);
}

TEST(SineFitTest, NoiselessKnownFrequencyFrom0p5HzTo1kHz) {
  for (double f : {0.5, 1.0, 2.0, 5.0, 10.0, 31.6, 100.0, 316.0, 1000.0}) {
    SCOPED_TRACE(f);
    const double fs = f < 10 ? 200.0 : 20 * f;  // ≥ 20 samples per period
    const auto n = static_cast<std::size_t>(std::lround(fs * 10.37 / f));  // non-integer periods
    const Record r = Tone(f, 2.5, 0.7, fs, n, 0, 0.3);
    Result<SineFit> fit = FitSineKnownFrequency(r.t, r.u, f);
    ASSERT_TRUE(fit.ok()) << fit.status();
    EXPECT_NEAR(fit->amplitude / 2.5 - 1, 0, kNoiselessAmplitudeRel);
    EXPECT_NEAR(PhaseErrorDeg(fit->phase_deg, 0.7), 0, kNoiselessPhaseDeg);
    EXPECT_NEAR(fit->offset, 0.3, 2.5 * kNoiselessAmplitudeRel);
    EXPECT_EQ(fit->parameters, 3);
    EXPECT_NEAR(fit->periods, 10.37, 1e-9 * 10.37 + f / fs);
  }
}

TEST(SineFitTest, DriftColumnRemovesLinearDrift) {
  // 5 % of the amplitude drift over the record: −1.5 % bias without the drift column
  // (docs/validation.md §4.2), exact recovery with it.
  const double f = 7, fs = 1000, amp = 1;
  const std::size_t n = 10 * 1000 / 7;
  const double drift = 0.05 * amp / (static_cast<double>(n) / fs);
  const Record r = Tone(f, amp, -1.2, fs, n, 0, 0.1, drift);
  SineFitOptions with_drift;
  with_drift.fit_drift = true;
  Result<SineFit> fit = FitSineKnownFrequency(r.t, r.u, f, with_drift);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_NEAR(fit->amplitude - amp, 0, kNoiselessAmplitudeRel);
  EXPECT_NEAR(PhaseErrorDeg(fit->phase_deg, -1.2), 0, kNoiselessPhaseDeg);
  EXPECT_NEAR(fit->drift_per_s, drift, 1e-9 * drift);
  Result<SineFit> plain = FitSineKnownFrequency(r.t, r.u, f);
  ASSERT_TRUE(plain.ok());
  EXPECT_GT(std::abs(plain->amplitude - amp), 1e-3);  // the drift column is what fixes it
}

TEST(SineFitTest, PhaseRefersToTimeZeroWhateverTheRecordStart) {
  // The record starts at t = 12345.6 s; the phase is still that of cos(ωt + φ) at t = 0,
  // and a delay δ reads as φ = −ωδ (cosine convention).
  const double f = 13, fs = 2000, delay = 1.1e-3;
  const Record r = Tone(f, 1, -2 * kPi * f * delay, fs, 20000, 12345.6);
  Result<SineFit> fit = FitSineKnownFrequency(r.t, r.u, f);
  ASSERT_TRUE(fit.ok()) << fit.status();
  // t ≈ 1.2e4 s carries rounding ~2e-12 s per sample: ω·2e-12 ≈ 2e-10 rad, far below this.
  EXPECT_NEAR(PhaseErrorDeg(fit->phase_deg, -2 * kPi * f * delay), 0, kNoiselessPhaseDeg);
  EXPECT_NEAR(fit->centre_time_s, 12345.6 + 19999 / 2.0 / fs, 1e-9);
}

TEST(SineFitTest, NonUniformTimeStampsUseDirectEvaluation) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  const double f = 50, fs = 1000;
  Record r;
  for (int i = 0; i < 5000; ++i) {
    const double t = (i + jitter(rng)) / fs;
    r.t.push_back(t);
    r.u.push_back(0.8 * std::cos(2 * kPi * f * t + 0.4));
  }
  Result<SineFit> fit = FitSineKnownFrequency(r.t, r.u, f);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_NEAR(fit->amplitude / 0.8 - 1, 0, kNoiselessAmplitudeRel);
  EXPECT_NEAR(PhaseErrorDeg(fit->phase_deg, 0.4), 0, kNoiselessPhaseDeg);
}

// Seeded Monte Carlo of docs/validation.md §4.1: N = 4000, σ/A = 0.05, white noise.
// For whole periods the LS covariance is exactly the CRB: σ_A = √(2/N)·σ,
// σ_φ = √(2/N)·σ/A. With M trials the sample standard deviation of the errors has a
// relative standard deviation of 1/√(2(M − 1)) (χ² with M − 1 dof): 3.5 % at M = 400,
// so 4 of those (14 %) bound the scatter/bound ratio. The reported uncertainty uses
// s from N − p dof: its relative spread per trial is 1/√(2(N − p)) = 1.1 %, so the mean
// over trials is within 2 % of the bound.
TEST(SineFitTest, MonteCarloMatchesCramerRaoBound) {
  constexpr int kTrials = 400;
  constexpr std::size_t kN = 4000;
  constexpr double kAmp = 1, kSigma = 0.05, kF = 10, kFs = 1000;  // 40 whole periods
  const double scatter_tol = 4 / std::sqrt(2.0 * (kTrials - 1));
  constexpr double kMeanUncertaintyTol = 0.02;
  const double crb_amp = std::sqrt(2.0 / kN) * kSigma;
  const double crb_phase_deg = crb_amp / kAmp * kDeg;
  std::mt19937_64 rng(20240613);
  std::normal_distribution<double> noise(0, kSigma);
  double sum_a2 = 0, sum_p2 = 0, sum_ua = 0, sum_up = 0, sum_a = 0;
  int covered = 0;
  for (int k = 0; k < kTrials; ++k) {
    Record r = Tone(kF, kAmp, 0.3, kFs, kN);
    for (double& x : r.u) x += noise(rng);
    Result<SineFit> fit = FitSineKnownFrequency(r.t, r.u, kF);
    ASSERT_TRUE(fit.ok()) << fit.status();
    const double ea = fit->amplitude - kAmp, ep = PhaseErrorDeg(fit->phase_deg, 0.3);
    sum_a += ea;
    sum_a2 += ea * ea;
    sum_p2 += ep * ep;
    sum_ua += fit->amplitude_uncertainty;
    sum_up += fit->phase_uncertainty_deg;
    covered += std::abs(ea) <= 2 * fit->amplitude_uncertainty;
  }
  EXPECT_NEAR(std::sqrt(sum_a2 / kTrials) / crb_amp, 1, scatter_tol);
  EXPECT_NEAR(std::sqrt(sum_p2 / kTrials) / crb_phase_deg, 1, scatter_tol);
  EXPECT_NEAR(sum_ua / kTrials / crb_amp, 1, kMeanUncertaintyTol);
  EXPECT_NEAR(sum_up / kTrials / crb_phase_deg, 1, kMeanUncertaintyTol);
  // Amplitude bias is O(σ²/A) = 0.0025·σ_A here: the mean error is within 4 σ_A/√M.
  EXPECT_NEAR(sum_a / kTrials, 0, 4 * crb_amp / std::sqrt(kTrials));
  // |e| ≤ 2u for 95.45 %; binomial σ over 400 trials is 1.04 %: 4σ → [91.3, 99.6] %.
  EXPECT_GE(covered, 365);
  EXPECT_LE(covered, 399);
}

TEST(SineFitTest, FreeFrequencyRecoversClock50PpmOff) {
  const double f_nominal = 100, f_true = f_nominal * (1 + 50e-6), fs = 4000;
  const Record r = Tone(f_true, 1.7, 2.1, fs, 8000, 0, -0.2);
  Result<SineFit> fit = FitSineFreeFrequency(r.t, r.u, f_nominal);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_NEAR(fit->frequency_hz / f_true - 1, 0, kNoiselessFrequencyRel);
  EXPECT_NEAR(fit->amplitude / 1.7 - 1, 0, kNoiselessAmplitudeRel);
  EXPECT_NEAR(PhaseErrorDeg(fit->phase_deg, 2.1), 0, kNoiselessPhaseDeg);
  EXPECT_GE(fit->iterations, 1);
  EXPECT_LE(fit->iterations, 10);
  EXPECT_EQ(fit->parameters, 4);
  // The 3-parameter fit at the nominal frequency is biased by ~1.8° (docs/validation.md §4.2).
  Result<SineFit> fixed = FitSineKnownFrequency(r.t, r.u, f_nominal);
  ASSERT_TRUE(fixed.ok());
  EXPECT_GT(std::abs(PhaseErrorDeg(fixed->phase_deg, 2.1)), 0.5);
}

TEST(SineFitTest, FreeFrequencyWithoutGuessFindsTheSpectralPeak) {
  const Record r = Tone(123.456, 0.5, -0.9, 2000, 30000, 0, 1.0);
  Result<SineFit> fit = FitSineFreeFrequency(r.t, r.u, std::nullopt);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_NEAR(fit->frequency_hz / 123.456 - 1, 0, kNoiselessFrequencyRel);
  EXPECT_NEAR(fit->amplitude / 0.5 - 1, 0, kNoiselessAmplitudeRel);
  EXPECT_NEAR(PhaseErrorDeg(fit->phase_deg, -0.9), 0, kNoiselessPhaseDeg);
}

TEST(SineFitTest, FreeFrequencyConvergesFromOneAndAHalfPeriods) {
  // docs/validation.md §4.1: from the IpDFT start, Gauss–Newton converges at ≥ 1.5 cycles.
  for (double periods : {1.6, 2.3, 3.7}) {
    SCOPED_TRACE(periods);
    const double f = 2, fs = 500;
    const auto n = static_cast<std::size_t>(periods / f * fs);
    SineFitOptions o;
    o.fit_drift = true;
    const Record r = Tone(f, 1, 0.5, fs, n, 0, 0.2, 0.01);
    Result<SineFit> fit = FitSineFreeFrequency(r.t, r.u, std::nullopt, o);
    ASSERT_TRUE(fit.ok()) << fit.status();
    EXPECT_NEAR(fit->frequency_hz / f - 1, 0, 1e-9);
    EXPECT_NEAR(fit->amplitude - 1, 0, 1e-8);
  }
}

// Free-frequency Monte Carlo: the reported frequency and phase uncertainties cover the
// scatter (same χ² argument as above: 4/√(2(M − 1)) = 20 % at M = 200), and the phase at
// the record centre scatters about half as much as the phase at its start
// (docs/validation.md §4.1: 0.0268° vs 0.0515°).
TEST(SineFitTest, FreeFrequencyUncertaintiesCoverTheScatter) {
  constexpr int kTrials = 200;
  constexpr std::size_t kN = 4000;
  constexpr double kSigma = 0.05, kF = 10.2, kFs = 1000;
  const double tol = 4 / std::sqrt(2.0 * (kTrials - 1));
  std::mt19937_64 rng(77);
  std::normal_distribution<double> noise(0, kSigma);
  double sf2 = 0, suf = 0, sp2 = 0, sup = 0;
  for (int k = 0; k < kTrials; ++k) {
    Record r = Tone(kF, 1, 0.3, kFs, kN);
    for (double& x : r.u) x += noise(rng);
    Result<SineFit> fit = FitSineFreeFrequency(r.t, r.u, 10.0);
    ASSERT_TRUE(fit.ok()) << fit.status();
    sf2 += (fit->frequency_hz - kF) * (fit->frequency_hz - kF);
    suf += fit->frequency_uncertainty_hz;
    const double ep = PhaseErrorDeg(fit->phase_deg, 0.3);  // t = 0 is the record start
    sp2 += ep * ep;
    sup += fit->phase_uncertainty_deg;
  }
  EXPECT_NEAR(std::sqrt(sf2 / kTrials) / (suf / kTrials), 1, tol);
  EXPECT_NEAR(std::sqrt(sp2 / kTrials) / (sup / kTrials), 1, tol);
  // Phase at the start vs the centre: with the frequency free, var(φ_0) = var(φ_c)·4
  // for uniform sampling (t_c²·var(ω) = 3·var(φ_c)), i.e. twice the standard deviation.
  const double crb_centre_deg = std::sqrt(2.0 / kN) * kSigma * kDeg;
  EXPECT_NEAR(sup / kTrials / crb_centre_deg, 2, 2 * 0.02);
}

TEST(SineFitTest, RejectsBadInput) {
  const Record r = Tone(10, 1, 0, 1000, 1000);
  EXPECT_THAT(FitSineKnownFrequency(r.t, r.u, 0.5).status().message(),
              HasSubstr("periods"));  // 0.5 periods
  EXPECT_THAT(FitSineFreeFrequency(r.t, r.u, 1.2).status().message(), HasSubstr("periods"));
  EXPECT_THAT(FitSineKnownFrequency(r.t, r.u, 600).status().message(), HasSubstr("Nyquist"));
  EXPECT_THAT(FitSineKnownFrequency(r.t, r.u, -1).status().message(), HasSubstr("positive"));
  std::vector<double> short_u(r.u.begin(), r.u.end() - 1);
  EXPECT_THAT(FitSineKnownFrequency(r.t, short_u, 10).status().message(), HasSubstr("samples"));
  Record bad = r;
  bad.u[17] = std::nan("");
  EXPECT_THAT(FitSineKnownFrequency(bad.t, bad.u, 10).status().message(),
              HasSubstr("row 17 (0-based) is not finite"));
  bad = r;
  bad.t[40] = bad.t[39];
  EXPECT_THAT(FitSineKnownFrequency(bad.t, bad.u, 10).status().message(),
              HasSubstr("not strictly increasing at row 40"));
  SineFitOptions o;
  o.max_iterations = 0;
  EXPECT_EQ(FitSineFreeFrequency(r.t, r.u, 10.0, o).status().code(), StatusCode::kInvalidArgument);
  for (const Status& s : {FitSineKnownFrequency(r.t, r.u, 0.5).status(),
                          FitSineKnownFrequency(bad.t, bad.u, 10).status()}) {
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  }
}

}  // namespace
}  // namespace gyrocal::analysis
