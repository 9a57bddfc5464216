// Known answers (NBS/NIST reference sets) and invariances of AnalyzeAllan.
#include "gyrocal/analysis/allan.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace gyrocal::analysis {
namespace {

// NBS 1000-point set (Riley, "The Calculation of Time Domain Frequency Stability",
// Table III; NIST SP 1065 pp. 107–108): Park–Miller LCG, n[0] = 1234567890 included,
// y[i] = n[i] / (2^31 − 1).
std::vector<double> Nbs1000() {
  std::vector<double> y;
  std::uint64_t n = 1234567890;
  for (int i = 0; i < 1000; ++i) {
    y.push_back(static_cast<double>(n) / 2147483647.0);
    n = (16807 * n) % 2147483647;
  }
  return y;
}

// NBS 10-point set (frequency data), NIST SP 1065 p. 107.
const std::vector<double> kNbs10 = {892, 809, 823, 798, 671, 644, 883, 903, 677};

// Published values carry 7 significant digits: rounding alone is up to 5e-7 of the last
// digit's place relative to a leading digit of 1, i.e. < 5e-7 relative. The requirement
// is 1e-6 relative or better (docs/validation.md §1.1).
constexpr double kPublishedRelTol = 1e-6;

AllanOptions Options(const char* taus) {
  AllanOptions o;
  o.sample_rate_hz = 1.0;
  o.taus = *TauSpec::Parse(taus);
  o.modified = true;
  o.hadamard = true;
  o.fit_noise = false;
  return o;
}

void ExpectRel(double got, double want, const char* what) {
  EXPECT_NEAR(got / want, 1.0, kPublishedRelTol) << what << ": got " << got << " want " << want;
}

TEST(AllanNbsTest, Nbs1000PointSet) {
  const std::vector<double> y = Nbs1000();
  ASSERT_EQ(y[1], 395529916 / 2147483647.0);  // the paper's own sanity check
  auto r = AnalyzeAllan(y, Options("1,10,100"));
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->points.size(), 3u);
  const double oadev[] = {2.922319e-01, 9.159953e-02, 3.241343e-02};
  const double mdev[] = {2.922319e-01, 6.172376e-02, 2.170921e-02};
  const double ohdev[] = {2.943883e-01, 9.581083e-02, 3.237638e-02};
  for (int i = 0; i < 3; ++i) {
    ExpectRel(r->points[i].adev, oadev[i], "OADEV");
    ASSERT_TRUE(r->points[i].mdev.has_value());
    ExpectRel(*r->points[i].mdev, mdev[i], "MDEV");
    ASSERT_TRUE(r->points[i].hdev.has_value());
    ExpectRel(*r->points[i].hdev, ohdev[i], "OHDEV");
  }
  EXPECT_EQ(r->points[0].n_terms, 999);  // SP 1065 term counts
  EXPECT_EQ(r->points[1].n_terms, 981);
  EXPECT_EQ(r->points[2].n_terms, 801);
}

TEST(AllanNbsTest, Nbs10PointSet) {
  auto r = AnalyzeAllan(kNbs10, Options("1,2"));
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->points.size(), 2u);
  ExpectRel(r->points[0].adev, 91.22945, "OADEV tau 1");
  ExpectRel(r->points[1].adev, 85.95287, "OADEV tau 2");
  ExpectRel(*r->points[0].mdev, 91.22945, "MDEV tau 1");
  ExpectRel(*r->points[1].mdev, 74.78849, "MDEV tau 2");
  ExpectRel(*r->points[0].hdev, 70.80607, "OHDEV tau 1");
  ExpectRel(*r->points[1].hdev, 85.61487, "OHDEV tau 2");
}

TEST(AllanNbsTest, Stable32ConfidenceIntervalsOnPhaseDat) {
  // PHASE.DAT is the NBS 1000-point set as phase; Stable32 OADEV with its 68.3 % CI
  // (allantools tests/phasedat/phase_dat_oadev_octave.txt): AF 1 2.9223e-01
  // [2.8515e-01, 2.9987e-01]; AF 128 2.7674e-02 [2.3045e-02, 3.7027e-02]. White FM.
  // The printed values have 5 digits (±5e-5/2.3 relative) and the Greenhall EDF
  // reproduces them to 2e-4 (docs/validation.md §1.2): tolerance 3e-4.
  constexpr double kStable32RelTol = 3e-4;
  auto r = AnalyzeAllan(Nbs1000(), Options("octave"));
  ASSERT_TRUE(r.ok()) << r.status();
  const AllanPoint& p1 = r->points[0];
  const AllanPoint& p128 = r->points[7];
  ASSERT_EQ(p128.m, 128);
  EXPECT_EQ(p1.noise_alpha, 0);
  EXPECT_NEAR(p1.adev_lo / 2.8515e-01, 1.0, kStable32RelTol);
  EXPECT_NEAR(p1.adev_hi / 2.9987e-01, 1.0, kStable32RelTol);
  EXPECT_NEAR(p128.adev / 2.7674e-02, 1.0, kStable32RelTol);
  if (p128.noise_alpha == 0) {  // Stable32's row assumes white FM at this tau too
    EXPECT_NEAR(p128.adev_lo / 2.3045e-02, 1.0, kStable32RelTol);
    EXPECT_NEAR(p128.adev_hi / 3.7027e-02, 1.0, kStable32RelTol);
  }
  for (const AllanPoint& p : r->points) {
    EXPECT_LE(p.adev_lo, p.adev);
    EXPECT_GE(p.adev_hi, p.adev);
    EXPECT_GT(p.edf, 0);
  }
}

TEST(AllanInvarianceTest, ConstantOffsetLeavesDeviationUnchanged) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> y(20000), y_off(20000);
  for (std::size_t i = 0; i < y.size(); ++i) {
    y[i] = g(rng);
    y_off[i] = y[i] + 1234.5;
  }
  AllanOptions o = Options("octave");
  auto a = AnalyzeAllan(y, o);
  auto b = AnalyzeAllan(y_off, o);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->points.size(), b->points.size());
  for (std::size_t i = 0; i < a->points.size(); ++i) {
    // Adding 1234.5 to unit-variance samples rounds each by up to eps·1234.5 ≈ 1.4e-13;
    // the deviations then differ by about that relative to 1: 1e-10 is a wide margin.
    EXPECT_NEAR(b->points[i].adev / a->points[i].adev, 1.0, 1e-10) << a->points[i].m;
  }
  EXPECT_NEAR(b->mean - a->mean, 1234.5, 1e-9);
}

TEST(AllanInvarianceTest, ScalingScalesDeviation) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> y(5000), y2(5000);
  for (std::size_t i = 0; i < y.size(); ++i) {
    y[i] = g(rng);
    y2[i] = -3.0 * y[i];
  }
  auto a = AnalyzeAllan(y, Options("octave"));
  auto b = AnalyzeAllan(y2, Options("octave"));
  ASSERT_TRUE(a.ok() && b.ok());
  for (std::size_t i = 0; i < a->points.size(); ++i) {
    EXPECT_NEAR(b->points[i].adev / a->points[i].adev, 3.0, 3e-12);
  }
}

TEST(AllanInvarianceTest, TauFollowsSampleRate) {
  std::vector<double> y = Nbs1000();
  AllanOptions o = Options("octave");
  o.sample_rate_hz = 100.0;
  auto r = AnalyzeAllan(y, o);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->points[0].tau_s, 0.01);
  EXPECT_DOUBLE_EQ(r->points[3].tau_s, 0.08);
  // Rate-independent: the deviation of the same samples does not depend on tau0.
  ExpectRel(r->points[0].adev, 2.922319e-01, "OADEV");
}

TEST(AllanErrorsTest, BadInputs) {
  std::vector<double> y(100, 1.0);
  AllanOptions o = Options("octave");
  o.sample_rate_hz = 0;
  EXPECT_EQ(AnalyzeAllan(y, o).status().code(), StatusCode::kInvalidArgument);
  o.sample_rate_hz = -5;
  EXPECT_EQ(AnalyzeAllan(y, o).status().code(), StatusCode::kInvalidArgument);
  o = Options("100");  // needs 200 samples
  auto r = AnalyzeAllan(y, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("at least 200 samples"), std::string::npos);
  y[50] = NAN;
  r = AnalyzeAllan(y, Options("octave"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("sample 50"), std::string::npos);
}

TEST(AllanErrorsTest, ConstantRecordGivesZeroAndNoFit) {
  std::vector<double> y(1000, 3.0);
  AllanOptions o = Options("octave");
  o.fit_noise = true;
  auto r = AnalyzeAllan(y, o);
  ASSERT_TRUE(r.ok()) << r.status();
  for (const AllanPoint& p : r->points) EXPECT_EQ(p.adev, 0.0);
  ASSERT_EQ(r->noise.size(), 5u);
  for (const NoiseTermReport& t : r->noise) {
    EXPECT_FALSE(t.resolved);
    // No fit ran: no dominance range and no fit statistics (null in the JSON), not zeros.
    EXPECT_TRUE(std::isnan(t.dominant_tau_min_s) && std::isnan(t.dominant_tau_max_s));
  }
  EXPECT_TRUE(std::isnan(r->noise_fit.chi2));
  EXPECT_TRUE(std::isnan(r->noise_fit.reduced_chi2));
  EXPECT_FALSE(r->warnings.empty());
}

}  // namespace
}  // namespace gyrocal::analysis
