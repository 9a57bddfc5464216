#include "gyrocal/hardware/acquisition.h"

#include <gtest/gtest.h>

namespace gyrocal::hardware {
namespace {

SampleBlock Block(std::uint64_t session, std::uint64_t seq, std::size_t n = 10) {
  SampleBlock b;
  b.station = "rt1";
  b.session = session;
  b.seq = seq;
  b.first_sample = seq * n;
  b.dt_s = 0.001;
  b.t0_s = static_cast<double>(b.first_sample) * b.dt_s;
  b.n_samples = n;
  b.channels = {{"a", "deg"}, {"b", "V"}};
  b.data.resize(n * 2);
  for (std::size_t i = 0; i < n; ++i) {
    b.data[2 * i] = static_cast<double>(i);
    b.data[2 * i + 1] = -static_cast<double>(i);
  }
  return b;
}

TEST(BlockSequenceCheckerTest, ContiguousBlocksPass) {
  BlockSequenceChecker c;
  for (std::uint64_t s = 5; s < 10; ++s) EXPECT_TRUE(c.Accept(Block(1, s)).ok());
  EXPECT_EQ(c.blocks_seen(), 5u);
  EXPECT_EQ(c.losses(), 0u);
}

TEST(BlockSequenceCheckerTest, GapNamesTheSamplesAndTimesLost) {
  BlockSequenceChecker c;
  ASSERT_TRUE(c.Accept(Block(1, 0)).ok());
  const Status s = c.Accept(Block(1, 3));
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_NE(s.message().find("2 sample block(s) lost (seq 1..2)"), std::string::npos) << s;
  EXPECT_NE(s.message().find("samples 10..30"), std::string::npos) << s;
  EXPECT_NE(s.message().find("0.010000 .. 0.030000 s"), std::string::npos) << s;
  EXPECT_TRUE(c.Accept(Block(1, 4)).ok());  // continues from the block received
  EXPECT_EQ(c.losses(), 1u);
}

TEST(BlockSequenceCheckerTest, ReorderDuplicateAndRestartAreLosses) {
  BlockSequenceChecker c;
  ASSERT_TRUE(c.Accept(Block(1, 0)).ok());
  ASSERT_TRUE(c.Accept(Block(1, 1)).ok());
  EXPECT_NE(c.Accept(Block(1, 1)).message().find("out of order"), std::string::npos);
  const Status restart = c.Accept(Block(2, 0));  // new session
  EXPECT_EQ(restart.code(), StatusCode::kDataLoss);
  EXPECT_NE(restart.message().find("session 1 → 2"), std::string::npos) << restart;
  EXPECT_TRUE(c.Accept(Block(2, 1)).ok());
  // A block whose sample numbering jumps although its seq follows is a loss too.
  SampleBlock odd = Block(2, 2);
  odd.first_sample += 1;
  EXPECT_EQ(c.Accept(odd).code(), StatusCode::kDataLoss);
}

TEST(SampleBlockTest, ColumnsAreStridedViews) {
  const SampleBlock b = Block(1, 0, 4);
  ASSERT_EQ(b.FindChannel("b"), std::optional<std::size_t>(1));
  EXPECT_FALSE(b.FindChannel("c"));
  const SampleView v = b.column(1);
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[3], -3.0);
  EXPECT_DOUBLE_EQ(b.t_end_s(), 0.004);
}

}  // namespace
}  // namespace gyrocal::hardware
