#include "gyrocal/analysis/taus.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace gyrocal::analysis {
namespace {

using Kind = TauSpec::Kind;

TEST(TauSpecTest, Parses) {
  EXPECT_EQ(TauSpec::Parse("octave")->kind, Kind::kOctave);
  EXPECT_EQ(TauSpec::Parse("")->kind, Kind::kOctave);
  auto log = TauSpec::Parse("log:100");
  ASSERT_TRUE(log.ok());
  EXPECT_EQ(log->kind, Kind::kLog);
  EXPECT_EQ(log->log_points, 100);
  auto ex = TauSpec::Parse("0.1, 1,10");
  ASSERT_TRUE(ex.ok());
  EXPECT_EQ(ex->kind, Kind::kExplicit);
  EXPECT_EQ(ex->taus_s, (std::vector<double>{0.1, 1, 10}));
  EXPECT_EQ(ex->ToString(), "0.1,1,10");
  EXPECT_EQ(log->ToString(), "log:100");
}

TEST(TauSpecTest, RejectsBadText) {
  for (const char* bad :
       {"log:", "log:0", "log:-3", "log:1.5", "abc", "1,,2", "1,", "0", "-1", "1,nan"}) {
    auto r = TauSpec::Parse(bad);
    EXPECT_FALSE(r.ok()) << bad;
    if (!r.ok()) {
      EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << bad;
    }
  }
}

TEST(AveragingFactorsTest, OctaveGoesUpToHalfTheRecord) {
  // N = 1000 samples: m_max = floor((M−1)/2) = 500 → 1..256.
  auto af = SelectAveragingFactors(TauSpec{}, 1000, 1.0);
  ASSERT_TRUE(af.ok());
  EXPECT_EQ(af->m, (std::vector<std::int64_t>{1, 2, 4, 8, 16, 32, 64, 128, 256}));
  // N = 1024: m_max = 512 is included.
  af = SelectAveragingFactors(TauSpec{}, 1024, 1.0);
  EXPECT_EQ(af->m.back(), 512);
  af = SelectAveragingFactors(TauSpec{}, 2, 1.0);
  EXPECT_EQ(af->m, (std::vector<std::int64_t>{1}));
}

TEST(AveragingFactorsTest, TooShortRecord) {
  auto af = SelectAveragingFactors(TauSpec{}, 1, 1.0);
  ASSERT_FALSE(af.ok());
  EXPECT_NE(af.status().message().find("at least 2"), std::string::npos);
}

TEST(AveragingFactorsTest, LogIsDeduplicatedAndSpansTheRange) {
  auto af = SelectAveragingFactors(*TauSpec::Parse("log:100"), 1'000'000, 100.0);
  ASSERT_TRUE(af.ok());
  const auto& m = af->m;
  EXPECT_EQ(m.front(), 1);
  EXPECT_EQ(m.back(), 500'000);
  EXPECT_LT(m.size(), 100u);  // small m collide and are merged
  EXPECT_GT(m.size(), 80u);
  for (std::size_t i = 1; i < m.size(); ++i) EXPECT_GT(m[i], m[i - 1]);
}

// Large log:N m are rounded to multiples of 2^(floor(log2 m) - b), b the fewest bits whose
// rounding 2^-(b+1) is within a quarter of the grid step (taus.h); no grid point is merged.
void ExpectRoundedLogGrid(int points, std::int64_t n, int bits) {
  SCOPED_TRACE(testing::Message() << "log:" << points << " at " << n << " samples");
  auto af = SelectAveragingFactors(*TauSpec::Parse("log:" + std::to_string(points)), n, 1.0);
  ASSERT_TRUE(af.ok());
  const double log_max = std::log(static_cast<double>(n / 2));
  const double step = std::expm1(log_max / (points - 1));
  int large = 0;
  for (std::int64_t m : af->m) {
    if (m <= kLogExactMax || m == n / 2) continue;  // exact ones
    ++large;
    const int band = 63 - __builtin_clzll(static_cast<unsigned long long>(m));
    EXPECT_EQ(m % (std::int64_t{1} << (band - bits)), 0) << m;
    // Distance to the nearest ideal log-grid point: at most 2^-(bits+1) relative, which is
    // at most a quarter of the step when bits < 7.
    double best = 1e9;
    for (int i = 0; i < points; ++i) {
      best = std::min(best, std::abs(m / std::exp(log_max * i / (points - 1)) - 1.0));
    }
    EXPECT_LE(best, std::ldexp(1.0, -(bits + 1)) + 1e-12) << m;
    if (bits < kLogMaxBits) EXPECT_LE(best, step / 4) << m;
  }
  EXPECT_GT(large, 0);
}

TEST(AveragingFactorsTest, LargeLogTausAreRoundedToSharedStridesWithinAQuarterStep) {
  ExpectRoundedLogGrid(100, 100'000'000, 4);   // step 19.6 %: 2^-4 <= step/2
  ExpectRoundedLogGrid(200, 100'000'000, 5);   // step 9.3 %
  ExpectRoundedLogGrid(1000, 100'000'000, 7);  // step 1.8 %: the finest rounding
}

TEST(AveragingFactorsTest, CoarseRoundingMergesNoLogGridPoints) {
  // Every ideal point of log:100 at 10^8 is distinct after rounding: 95 of 100 remain, the
  // five lost being integer collisions among the smallest m (1, 1, 1, 2, ...).
  const std::int64_t n = 100'000'000;
  auto af = SelectAveragingFactors(*TauSpec::Parse("log:100"), n, 1.0);
  ASSERT_TRUE(af.ok());
  const double log_max = std::log(static_cast<double>(n / 2));
  std::set<std::int64_t> exact_small;
  int ideal_large = 0;
  for (int i = 0; i < 100; ++i) {
    const double p = std::exp(log_max * i / 99);
    if (p > kLogExactMax + 0.5) {
      ++ideal_large;
    } else {
      exact_small.insert(std::max<std::int64_t>(1, std::llround(p)));
    }
  }
  const auto large =
      std::count_if(af->m.begin(), af->m.end(), [](std::int64_t m) { return m > kLogExactMax; });
  EXPECT_EQ(large, ideal_large);
  EXPECT_EQ(af->m.size(), exact_small.size() + static_cast<std::size_t>(ideal_large));
}

TEST(AveragingFactorsTest, ExplicitTausRoundToSamplesAndSayWhatWasUsed) {
  auto af = SelectAveragingFactors(*TauSpec::Parse("0.01,0.015,1,1.004"), 10000, 100.0);
  ASSERT_TRUE(af.ok()) << af.status();
  // 0.015 s at 100 Hz = 1.5 samples → 2 (round half away), 1.004 s → m = 100, merged.
  EXPECT_EQ(af->m, (std::vector<std::int64_t>{1, 2, 100}));
  ASSERT_GE(af->notes.size(), 2u);
  EXPECT_NE(af->notes[0].find("0.015"), std::string::npos);
  EXPECT_NE(af->notes.back().find("merged"), std::string::npos);
  // Below one sample rounds up to m = 1 and says so.
  af = SelectAveragingFactors(*TauSpec::Parse("0.001"), 10000, 100.0);
  EXPECT_EQ(af->m, (std::vector<std::int64_t>{1}));
  EXPECT_FALSE(af->notes.empty());
}

TEST(AveragingFactorsTest, ExplicitTauTooLongNamesTheNeed) {
  auto af = SelectAveragingFactors(*TauSpec::Parse("1,60"), 1000, 10.0);
  ASSERT_FALSE(af.ok());
  EXPECT_EQ(af.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(af.status().message().find("at least 1200 samples"), std::string::npos) << af.status();
}

TEST(AveragingFactorsTest, BadRate) {
  EXPECT_FALSE(SelectAveragingFactors(TauSpec{}, 100, 0.0).ok());
  EXPECT_FALSE(SelectAveragingFactors(TauSpec{}, 100, -1.0).ok());
  EXPECT_FALSE(SelectAveragingFactors(TauSpec{}, 100, NAN).ok());
}

}  // namespace
}  // namespace gyrocal::analysis
