// Quadrature decoding: Heydemann imperfections corrected to the noise floor
// (docs/validation.md §5.1), sign conventions, and the errors.
#include "gyrocal/analysis/quadrature.h"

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

// The imperfection set of docs/validation.md §5.1 (5 % / −3 % offsets, 8 % gain mismatch, 4°).
constexpr double kAmplitude = 1.3;
constexpr QuadratureParams kTruth{.offset_x = 0.05 * kAmplitude,
                                  .offset_y = -0.03 * kAmplitude,
                                  .amplitude = kAmplitude,
                                  .amplitude_ratio = 1.08,
                                  .quadrature_error_rad = 4 * kPi / 180};

// Noise-free: the fit is exact up to rounding in the 3×3 eigenproblem of centred,
// scaled data (condition ≲ 1e4 here), so 1e-9 leaves five decades of margin.
constexpr double kNoiseFreeTol = 1e-9;

struct Signals {
  std::vector<double> ux, uy, phase;
};

// Φ(i): a non-uniform sweep over `periods` periods (so the phase is not sampled evenly).
Signals Make(const QuadratureParams& p, double periods, std::size_t n, double sigma = 0,
             std::uint64_t seed = 1, double phase0 = 0.3) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  Signals s;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = static_cast<double>(i) / static_cast<double>(n - 1);
    const double ph = phase0 + 2 * kPi * periods * (u + 0.05 * std::sin(2 * kPi * u));
    s.phase.push_back(ph);
    s.ux.push_back(p.amplitude * std::cos(ph) + p.offset_x + sigma * noise(rng));
    s.uy.push_back(p.amplitude / p.amplitude_ratio * std::sin(ph + p.quadrature_error_rad) +
                   p.offset_y + sigma * noise(rng));
  }
  return s;
}

TEST(QuadratureTest, NoiseFreeImperfectionsAreRemovedExactly) {
  const Signals s = Make(kTruth, 3.0, 5000);
  Result<QuadratureDecodeResult> r = DecodeQuadrature(s.ux, s.uy, 0.01);
  ASSERT_TRUE(r.ok()) << r.status();
  const QuadratureParams& f = r->fit.params;
  EXPECT_NEAR(f.offset_x, kTruth.offset_x, kNoiseFreeTol);
  EXPECT_NEAR(f.offset_y, kTruth.offset_y, kNoiseFreeTol);
  EXPECT_NEAR(f.amplitude, kTruth.amplitude, kNoiseFreeTol);
  EXPECT_NEAR(f.amplitude_ratio, kTruth.amplitude_ratio, kNoiseFreeTol);
  EXPECT_NEAR(f.quadrature_error_rad, kTruth.quadrature_error_rad, kNoiseFreeTol);
  EXPECT_LT(r->fit.radius_residual_rms, kNoiseFreeTol);
  EXPECT_NEAR(r->fit.arc_periods, 3.0, 1e-6);
  double max_err = 0, raw_max = 0;
  for (std::size_t i = 0; i < s.phase.size(); ++i) {
    max_err = std::max(max_err, std::abs(r->phase_rad[i] - s.phase[i]));
    raw_max = std::max(
        raw_max, std::abs(std::remainder(std::atan2(s.uy[i], s.ux[i]) - s.phase[i], 2 * kPi)));
  }
  EXPECT_LT(max_err, kNoiseFreeTol);
  // The imperfections are large: uncorrected atan2 is ~0.1 rad off (113 mrad peak, §5.1).
  EXPECT_GT(raw_max, 0.05);
}

TEST(QuadratureTest, AngleIsPitchTimesPhaseOverTwoPiAndFollowsTheRotationSense) {
  constexpr double kPitchDeg = 0.036;  // 10000 lines
  const Signals ccw = Make(kTruth, 4.0, 4000);
  Result<QuadratureDecodeResult> r = DecodeQuadrature(ccw.ux, ccw.uy, kPitchDeg);
  ASSERT_TRUE(r.ok()) << r.status();
  // u_y leading u_x by 90° (counter-clockwise Lissajous) = increasing angle.
  EXPECT_NEAR(r->angle_deg.back() - r->angle_deg.front(), 4.0 * kPitchDeg, 1e-9);
  EXPECT_NEAR(r->angle_deg[17], kPitchDeg * r->phase_rad[17] / (2 * kPi), 1e-15);
  // Reversed motion: the same parameters come back (α keeps its sign), the angle falls.
  Signals cw = ccw;
  std::reverse(cw.ux.begin(), cw.ux.end());
  std::reverse(cw.uy.begin(), cw.uy.end());
  Result<QuadratureDecodeResult> b = DecodeQuadrature(cw.ux, cw.uy, kPitchDeg);
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_NEAR(b->angle_deg.back() - b->angle_deg.front(), -4.0 * kPitchDeg, 1e-9);
  EXPECT_NEAR(b->fit.params.quadrature_error_rad, kTruth.quadrature_error_rad, kNoiseFreeTol);
  // A negative quadrature error is recovered with its sign.
  QuadratureParams neg = kTruth;
  neg.quadrature_error_rad = -0.1;
  const Signals n = Make(neg, 2.0, 3000);
  Result<QuadratureFit> fn = FitQuadrature(n.ux, n.uy);
  ASSERT_TRUE(fn.ok()) << fn.status();
  EXPECT_NEAR(fn->params.quadrature_error_rad, -0.1, kNoiseFreeTol);
}

TEST(QuadratureTest, WithNoiseThePhaseErrorIsTheNoiseFloor) {
  // 60 dB SNR: σ = 1e-3·a on each signal. After correction the phase noise is
  // (σ/a)·sqrt((1 + r²)/(2 cos² α)) (x' carries σ, y' carries σ·r/cos α plus the x' sin α
  // term; averaged over Φ). The fit's own parameter errors add O(σ/(a√N)): 1e-4 of that.
  constexpr std::size_t kN = 40000;
  const double sigma = 1e-3 * kAmplitude;
  const Signals s = Make(kTruth, 7.0, kN, sigma, 42);
  Result<QuadratureDecodeResult> r = DecodeQuadrature(s.ux, s.uy, 1.0);
  ASSERT_TRUE(r.ok()) << r.status();
  const double r2 = kTruth.amplitude_ratio * kTruth.amplitude_ratio;
  const double expected_rms =
      sigma / kAmplitude *
      std::sqrt((1 + r2) / (2 * std::pow(std::cos(kTruth.quadrature_error_rad), 2)));
  double ss = 0;
  for (std::size_t i = 0; i < kN; ++i) ss += std::pow(r->phase_rad[i] - s.phase[i], 2);
  const double rms = std::sqrt(ss / kN);
  // The sample rms of N values has relative sd 1/sqrt(2N) = 0.35 %: 2 % is ~6 sd.
  constexpr double kRmsRelTol = 0.02;
  EXPECT_NEAR(rms / expected_rms, 1.0, kRmsRelTol);
  // The radial residual has the same variance as the tangential one.
  EXPECT_NEAR(r->fit.radius_residual_rms / expected_rms, 1.0, kRmsRelTol);
  // Offsets: a circle fit's centre has sd σ·sqrt(2/N) per coordinate; 5 sd.
  const double u_centre = sigma * std::sqrt(2.0 / kN);
  EXPECT_NEAR(r->fit.params.offset_x, kTruth.offset_x, 5 * u_centre);
  EXPECT_NEAR(r->fit.params.offset_y, kTruth.offset_y, 5 * u_centre * kTruth.amplitude_ratio);
}

TEST(QuadratureTest, TooShortAnArcIsRefused) {
  const Signals s = Make(kTruth, 0.5, 2000);
  Result<QuadratureFit> r = FitQuadrature(s.ux, s.uy);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("periods of arc"));
}

TEST(QuadratureTest, DegenerateDataIsRefused) {
  std::vector<double> x(100), y(100);
  for (std::size_t i = 0; i < x.size(); ++i) {
    x[i] = 0.01 * static_cast<double>(i);
    y[i] = 2 * x[i] + 1;  // a line
  }
  Result<QuadratureFit> line = FitQuadrature(x, y);
  ASSERT_FALSE(line.ok());
  EXPECT_THAT(line.status().message(), HasSubstr("degenerate"));
  std::vector<double> c(50, 1.0);
  Result<QuadratureFit> point = FitQuadrature(c, c);
  ASSERT_FALSE(point.ok());
  EXPECT_THAT(point.status().message(), HasSubstr("degenerate"));
  EXPECT_FALSE(FitQuadrature(std::vector<double>{1, 2}, std::vector<double>{1, 2}).ok());
  EXPECT_FALSE(DecodeQuadrature(x, y, 0.0).ok());  // pitch must be > 0
}

TEST(QuadratureTest, AStepBeyondPiIsReportedAsAliasingWithItsSample) {
  // The phase step per sample grows linearly from 0.1 to 1.5π: it passes π near sample
  // 700 of 1000 (the fringe rate reaches f_s/2 there).
  std::vector<double> ux, uy;
  double ph = 0;
  for (int i = 0; i < 1000; ++i) {
    ph += 0.1 + (1.5 * kPi - 0.1) * i / 999.0;
    ux.push_back(std::cos(ph));
    uy.push_back(std::sin(ph));
  }
  Result<QuadratureDecodeResult> r =
      DecodeWithParams(ux, uy, QuadratureParams{.amplitude = 1.0}, 1.0);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("aliasing"));
  // The step 0.1 + (1.5π − 0.1)·i/999 passes the 0.9π limit between samples 590 and 591.
  EXPECT_THAT(r.status().message(), HasSubstr("between samples 590 and 591"));
}

}  // namespace
}  // namespace gyrocal::analysis
