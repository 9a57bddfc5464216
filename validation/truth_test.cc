// The validation setups: reference errors drawn within the certificate, and truths that
// follow the reference errors (docs/validation.md).
#include "gyrocal/validation/truth.h"

#include <gtest/gtest.h>

#include <cmath>

namespace gyrocal::validation {
namespace {

// Over 400 seeds the sample SD of the drawn rate scale errors estimates the certificate's
// 5e-6 with a relative standard error of 1/sqrt(2·400) = 3.5 %: within 4 of them (14 %).
TEST(TruthTest, ReferenceScaleErrorsAreDrawnWithinTheCertificate) {
  double sum2 = 0;
  constexpr int kSeeds = 400;
  for (int s = 1; s <= kSeeds; ++s) {
    Result<ValidationSetup> v = MakeValidationSetup("rate_scale_factor", s, "val_truth", 0);
    ASSERT_TRUE(v.ok()) << v.status();
    const double e = v->station.reference_errors.scale;
    sum2 += e * e;
  }
  const double sd = std::sqrt(sum2 / kSeeds);
  EXPECT_NEAR(sd, 5e-6, 4 * 0.035 * 5e-6);
}

// The rate truth is the analysis of the noise-free response at the rates the table really
// turned: a table turning (1 + ε) faster makes the DUT's true K (per deg/s of real rate)
// independent of ε, while the output per commanded deg/s would grow by (1 + ε).
TEST(TruthTest, TheRateTruthIsPerDegreePerSecondOfTheRealRate) {
  Result<ValidationSetup> a = MakeValidationSetup("rate_scale_factor", 3, "val_truth", 0);
  Result<ValidationSetup> b = MakeValidationSetup("rate_scale_factor", 4, "val_truth", 0);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_NE(a->station.reference_errors.scale, b->station.reference_errors.scale);
  const auto ta = a->truth({}), tb = b->truth({});
  ASSERT_TRUE(ta.contains("rate.scale_factor"));
  // fog-analog: K = 6.6 mV/(deg/s), ε₀ = 200 ppm, a cubic sag of −500 ppm FS: the
  // least-squares K over ±{10, 50, 200, 450} lies within 500 ppm of K(1 + ε₀).
  EXPECT_NEAR(ta.at("rate.scale_factor"), 6.6 * (1 + 200e-6), 6.6 * 500e-6);
  // The real rates differ by Δε = ε_a − ε_b (~1e-5): only the cubic term, whose share of the
  // least-squares K is below 500 ppm, grows with Ω², so K changes by less than
  // 2·Δε·500e-6 relative (the linear term not at all).
  const double d_eps =
      std::abs(a->station.reference_errors.scale - b->station.reference_errors.scale);
  EXPECT_NEAR(ta.at("rate.scale_factor") / tb.at("rate.scale_factor"), 1, 2 * d_eps * 500e-6);
  EXPECT_GT(std::abs(ta.at("rate.scale_factor") / tb.at("rate.scale_factor") - 1), 0);
  EXPECT_NEAR(ta.at("rate.asymmetry_ppm"), 50, 5);
}

}  // namespace
}  // namespace gyrocal::validation
