// The closed-form covariances of stop means (stop_noise.h) against direct numerical double
// integrals of each process' autocovariance, the flicker mixture against the IEEE 952
// floor, and the input checks.
#include "gyrocal/analysis/stop_noise.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

#include "gyrocal/sim/bias_instability.h"
#include "gyrocal/sim/imu_model.h"

namespace gyrocal::analysis {
namespace {

using ::testing::HasSubstr;

// Unordered, of unequal lengths, with unequal gaps (the covariance must not assume order).
const std::vector<StopInterval> kStops = {{250, 60}, {10, 100}, {130, 90}, {400, 30}};

// (1/(T_i T_j)) ∫∫ k(s, t) over the two intervals by the midpoint rule on m × m cells.
// The kernels below are smooth off the diagonal (error ~h²/24 relative per unit curvature)
// and have a kink on it (error ~h³ per diagonal cell): with h ≤ 0.25 s against correlation
// times of tens of seconds both stay below 1e-5 relative.
double Average(const StopInterval& a, const StopInterval& b,
               const std::function<double(double, double)>& k, int m = 400) {
  const double ha = a.duration_s / m, hb = b.duration_s / m;
  double s = 0;
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) s += k(a.start_s + (i + 0.5) * ha, b.start_s + (j + 0.5) * hb);
  }
  return s / (static_cast<double>(m) * m);
}
constexpr double kQuadrature = 1e-5;

void ExpectMatches(const StopNoiseModel& m, const std::function<double(double, double)>& k) {
  Result<std::vector<double>> c = StopMeanCovariance(m, kStops);
  ASSERT_TRUE(c.ok()) << c.status();
  const std::size_t n = kStops.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double want = Average(kStops[i], kStops[j], k);
      EXPECT_NEAR((*c)[i * n + j], want, kQuadrature * std::abs(want)) << i << ", " << j;
    }
  }
}

TEST(StopNoiseTest, WhiteNoiseAveragesAsOneOverTheDuration) {
  Result<std::vector<double>> c = StopMeanCovariance({.white = 0.3}, kStops);
  ASSERT_TRUE(c.ok());
  for (std::size_t i = 0; i < 4; ++i) {
    for (std::size_t j = 0; j < 4; ++j) {
      EXPECT_DOUBLE_EQ((*c)[i * 4 + j], i == j ? 0.09 / kStops[i].duration_s : 0.0);
    }
  }
}

TEST(StopNoiseTest, GaussMarkovIsTheAverageOfItsExponentialAutocovariance) {
  const double b = 0.5, tc = 63.4;
  const double sigma = kGaussMarkovSigmaPerBiasInstability * b;
  ExpectMatches({.bias_instability = b, .correlation_time_s = tc}, [&](double s, double t) {
    return sigma * sigma * std::exp(-std::abs(s - t) / tc);
  });
  // The simulator uses the same σ per unit B.
  EXPECT_EQ(kGaussMarkovSigmaPerBiasInstability, sim::kGaussMarkovSigmaPerBiasInstability);
  EXPECT_EQ(kGaussMarkovPeakTauPerTauC, sim::kGaussMarkovPeakTauPerTauC);
  // A correlation time far above the stops: the series branch (x < 1e-2) joins the closed
  // form; the means are then all but one constant, σ² each.
  Result<std::vector<double>> slow =
      StopMeanCovariance({.bias_instability = b, .correlation_time_s = 1e6}, kStops);
  ASSERT_TRUE(slow.ok());
  const double x = 60 / 1e6;
  EXPECT_NEAR((*slow)[0], sigma * sigma * (1 - x / 3 + x * x / 12), 1e-14);  // a few ulp
}

TEST(StopNoiseTest, RateRandomWalkIsTheAverageOfMinFromTheFirstStart) {
  const double k = 0.02;
  const double t0 = 10;  // the earliest start
  ExpectMatches({.rate_random_walk = k},
                [&](double s, double t) { return k * k * std::min(s - t0, t - t0); });
}

TEST(StopNoiseTest, TermsAdd) {
  const StopNoiseModel all{
      .white = 0.3, .bias_instability = 0.5, .correlation_time_s = 40, .rate_random_walk = 0.02};
  Result<std::vector<double>> c = StopMeanCovariance(all, kStops);
  ASSERT_TRUE(c.ok());
  std::vector<double> sum(16, 0.0);
  for (const StopNoiseModel& m : {StopNoiseModel{.white = 0.3},
                                  StopNoiseModel{.bias_instability = 0.5, .correlation_time_s = 40},
                                  StopNoiseModel{.rate_random_walk = 0.02}}) {
    Result<std::vector<double>> part = StopMeanCovariance(m, kStops);
    ASSERT_TRUE(part.ok());
    for (std::size_t i = 0; i < 16; ++i) sum[i] += (*part)[i];
  }
  for (std::size_t i = 0; i < 16; ++i) EXPECT_NEAR((*c)[i], sum[i], 1e-15 * std::abs(sum[i]));
}

// Allan variance of one Gauss–Markov process (σ, T_c) at τ, the closed form
// σ²·(T_c/τ)²·(2τ/T_c − 3 + 4e^(−τ/T_c) − e^(−2τ/T_c)).
double GaussMarkovAvar(double sigma, double tc, double tau) {
  const double x = tau / tc;
  return sigma * sigma / (x * x) * (2 * x - 3 + 4 * std::exp(-x) - std::exp(-2 * x));
}

// The flicker mixture shows the IEEE 952 floor 0.6643·B across its band. Equal weights
// fall off towards the band's edges (2.4 % at its ends, measured over 200 log-spaced τ;
// 0.2 % in its middle); the simulator's least-squares weights reach 0.05 %
// (hardware/sim/bias_instability.h). The bound is the documented 2.5 %.
TEST(StopNoiseTest, FlickerMixtureHasTheBiasInstabilityFloorOverItsBand) {
  constexpr double kFloorTolerance = 0.025;
  const double b = 0.5, lo = 1, hi = 1e4;
  const std::vector<FlickerComponent> mix = FlickerMixture(b, lo, hi);
  ASSERT_GE(mix.size(), 10u);
  double worst = 0;
  for (int i = 0; i < 200; ++i) {
    const double tau = lo * std::pow(hi / lo, i / 199.0);
    double avar = 0;
    for (const FlickerComponent& c : mix) avar += GaussMarkovAvar(c.sigma, c.tau_c_s, tau);
    worst = std::max(worst, std::abs(std::sqrt(avar) / (sim::kBiasInstabilityAllanFloor * b) - 1));
  }
  std::printf("flicker mixture: max |ADEV/(0.6643 B) - 1| over the band = %.4f\n", worst);
  EXPECT_LE(worst, kFloorTolerance);
  // The same Allan variance from the covariance of two adjacent stop means,
  // ½·(C₁₁ + C₂₂ − 2C₁₂), for one component through the Gauss–Markov model.
  const FlickerComponent& c = mix[mix.size() / 2];
  Result<std::vector<double>> two =
      StopMeanCovariance({.bias_instability = c.sigma / kGaussMarkovSigmaPerBiasInstability,
                          .correlation_time_s = c.tau_c_s},
                         {{0, 100}, {100, 100}});
  ASSERT_TRUE(two.ok());
  EXPECT_NEAR(0.5 * ((*two)[0] + (*two)[3] - 2 * (*two)[1]),
              GaussMarkovAvar(c.sigma, c.tau_c_s, 100),
              1e-12 * GaussMarkovAvar(c.sigma, c.tau_c_s, 100));
}

// A flicker model is that mixture over [shortest stop / 10, first start to last end].
TEST(StopNoiseTest, FlickerIsTheMixtureOverTheTest) {
  Result<std::vector<double>> c =
      StopMeanCovariance({.bias_instability = 0.5, .correlation_time_s = 0}, kStops);
  ASSERT_TRUE(c.ok());
  std::vector<double> want(16, 0.0);
  for (const FlickerComponent& f : FlickerMixture(0.5, 3, 420)) {
    Result<std::vector<double>> part =
        StopMeanCovariance({.bias_instability = f.sigma / kGaussMarkovSigmaPerBiasInstability,
                            .correlation_time_s = f.tau_c_s},
                           kStops);
    ASSERT_TRUE(part.ok());
    for (std::size_t i = 0; i < 16; ++i) want[i] += (*part)[i];
  }
  for (std::size_t i = 0; i < 16; ++i) EXPECT_NEAR((*c)[i], want[i], 1e-14 * std::abs(want[i]));
}

TEST(StopNoiseTest, BadInputsAreRefused) {
  EXPECT_THAT(StopMeanCovariance({.white = -1}, kStops).status().message(),
              HasSubstr("white must be finite and >= 0"));
  EXPECT_THAT(StopMeanCovariance({.white = 1}, {{0, 10}, {5, 10}}).status().message(),
              HasSubstr("stops 1 and 2 overlap"));
  EXPECT_THAT(StopMeanCovariance({.white = 1}, {{0, 0}}).status().message(),
              HasSubstr("the duration > 0"));
  EXPECT_FALSE(StopNoiseModel{}.given());
  EXPECT_TRUE(StopNoiseModel{.rate_random_walk = 1e-9}.given());
}

}  // namespace
}  // namespace gyrocal::analysis
