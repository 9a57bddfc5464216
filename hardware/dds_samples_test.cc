// Sample blocks over real Cyclone DDS on loopback (CYCLONEDDS_URI is set by ctest).
#include "gyrocal/hardware/dds_samples.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

namespace gyrocal::hardware {
namespace {

using namespace std::chrono_literals;

// Each test uses its own station id (its own topic), so parallel test processes never mix.
std::string Station(const char* suffix) { return fmt::format("t{}_{}", ::getpid(), suffix); }

TEST(DdsSamplesTest, RunsOnlyOnLoopback) {
  const char* uri = std::getenv("CYCLONEDDS_URI");
  ASSERT_NE(uri, nullptr) << "tests must pin DDS to loopback";
  EXPECT_NE(std::string(uri).find("127.0.0.1"), std::string::npos);
}

std::vector<double> Rows(std::size_t n, std::size_t first) {
  std::vector<double> r(n * 2);
  for (std::size_t i = 0; i < n; ++i) {
    r[2 * i] = static_cast<double>(first + i);
    r[2 * i + 1] = 0.5 * static_cast<double>(first + i);
  }
  return r;
}

TEST(DdsSamplesTest, BlocksArriveContiguousAndIntact) {
  const std::string st = Station("ok");
  auto sub = DdsAcquisition::Create(st);
  ASSERT_TRUE(sub.ok()) << sub.status();
  auto pub = DdsSamplePublisher::Create(st, {{"table.axis0.rate", "deg/s"}, {"dut.rate", "V"}});
  ASSERT_TRUE(pub.ok()) << pub.status();
  ASSERT_TRUE((*sub)->WaitForPublisher(5s).ok());
  constexpr std::size_t kRows = 100, kBlocks = 200;
  for (std::size_t b = 0; b < kBlocks; ++b) {
    ASSERT_TRUE(
        (*pub)->Publish(static_cast<double>(b * kRows) * 5e-4, 5e-4, Rows(kRows, b * kRows)).ok());
  }
  for (std::size_t b = 0; b < kBlocks; ++b) {
    Result<SampleBlock> r = (*sub)->Next(5s);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->seq, b);
    EXPECT_EQ(r->first_sample, b * kRows);
    ASSERT_EQ(r->n_samples, kRows);
    ASSERT_EQ(r->channels.size(), 2u);
    EXPECT_EQ(r->channels[0], (ChannelInfo{"table.axis0.rate", "deg/s"}));
    EXPECT_EQ(r->column(0)[kRows - 1], static_cast<double>(b * kRows + kRows - 1));
    EXPECT_EQ(r->column(1)[0], 0.5 * static_cast<double>(b * kRows));
    EXPECT_EQ(r->session, (*pub)->session());
  }
  EXPECT_EQ((*sub)->checker().losses(), 0u);
}

TEST(DdsSamplesTest, DroppedBlocksAreReportedThenTheStreamContinues) {
  const std::string st = Station("drop");
  auto sub = DdsAcquisition::Create(st);
  ASSERT_TRUE(sub.ok()) << sub.status();
  auto pub = DdsSamplePublisher::Create(st, {{"a", "1"}, {"b", "1"}});
  ASSERT_TRUE(pub.ok()) << pub.status();
  ASSERT_TRUE((*sub)->WaitForPublisher(5s).ok());
  for (std::size_t b = 0; b < 6; ++b) {
    if (b == 2) (*pub)->DropNext(2);  // blocks 2 and 3 are numbered but never sent
    ASSERT_TRUE((*pub)->Publish(static_cast<double>(b) * 0.01, 0.001, Rows(10, b * 10)).ok());
  }
  Result<SampleBlock> r = (*sub)->Next(5s);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->seq, 0u);
  ASSERT_TRUE((*sub)->Next(5s).ok());
  r = (*sub)->Next(5s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("seq 2..3"), std::string::npos) << r.status();
  r = (*sub)->Next(5s);  // the block that revealed the gap
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->seq, 4u);
  r = (*sub)->Next(5s);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->seq, 5u);
}

TEST(DdsSamplesTest, AStalledStreamTimesOut) {
  const std::string st = Station("stall");
  auto sub = DdsAcquisition::Create(st);
  ASSERT_TRUE(sub.ok()) << sub.status();
  Result<SampleBlock> r = (*sub)->Next(100ms);
  EXPECT_EQ(r.status().code(), StatusCode::kDeadlineExceeded) << r.status();
  EXPECT_NE(r.status().message().find("no sample block for 100 ms"), std::string::npos);
  EXPECT_EQ((*sub)->WaitForPublisher(50ms).code(), StatusCode::kDeadlineExceeded);
}

// A ManualClock that counts the readings of its steady time, so that the test sees when the
// reader has taken its deadline and when it looks at the clock again.
class CountingClock final : public Clock {
 public:
  std::int64_t NowUs() override { return manual.NowUs(); }
  std::int64_t SteadyNowUs() override {
    ++reads;
    return manual.SteadyNowUs();
  }
  bool SleepFor(std::chrono::microseconds d, std::stop_token stop) override {
    return manual.SleepFor(d, std::move(stop));
  }
  bool WaitUntil(const std::function<bool()>& done, std::int64_t deadline_us, std::stop_token stop,
                 std::chrono::microseconds poll) override {
    return manual.WaitUntil(done, deadline_us, std::move(stop), poll);
  }
  ManualClock manual{0};
  std::atomic<int> reads{0};
};

bool Eventually(const std::function<bool()>& done) {
  return SystemClock::Instance().WaitFor(done, 30s, {}, 1ms);
}

TEST(DdsSamplesTest, AStallIsTimedOnTheAcquisitionsClock) {
  const std::string st = Station("clock");
  CountingClock clock;
  auto sub = DdsAcquisition::Create(st, 0, clock);
  ASSERT_TRUE(sub.ok()) << sub.status();
  std::atomic<bool> done{false};
  Status status;
  std::int64_t returned_at = -1;
  std::thread reader([&] {
    status = (*sub)->Next(5s).status();
    returned_at = clock.manual.NowUs();
    done = true;
  });
  EXPECT_TRUE(Eventually([&] { return clock.reads.load() >= 1; }));  // its deadline: 5 s
  clock.manual.Advance(4999ms);
  const int seen = clock.reads.load();
  EXPECT_TRUE(Eventually([&] { return clock.reads.load() > seen || done.load(); }));
  EXPECT_FALSE(done.load());  // it saw 4.999 s and waits on
  clock.manual.Advance(1ms);
  reader.join();
  EXPECT_EQ(status.code(), StatusCode::kDeadlineExceeded) << status;
  EXPECT_NE(status.message().find("no sample block for 5000 ms"), std::string::npos) << status;
  EXPECT_EQ(returned_at, 5'000'000);

  // WaitForPublisher waits on the clock too: it ends when the clock passes its timeout.
  Status waited;
  std::thread matcher([&] { waited = (*sub)->WaitForPublisher(2s); });
  EXPECT_TRUE(Eventually([&] { return clock.manual.waiters() == 1; }));
  clock.manual.Advance(2s);
  matcher.join();
  EXPECT_EQ(waited.code(), StatusCode::kDeadlineExceeded) << waited;
}

TEST(DdsSamplesTest, RejectsBadStationIdsAndRaggedBlocks) {
  EXPECT_EQ(SampleTopicName("a b").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(SampleTopicName("rate-table").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(*SampleTopicName("rate_table_1"), "gyrocal_samples_rate_table_1");
  auto pub = DdsSamplePublisher::Create(Station("ragged"), {{"a", "1"}, {"b", "1"}});
  ASSERT_TRUE(pub.ok()) << pub.status();
  const std::vector<double> three = {1, 2, 3};
  EXPECT_EQ((*pub)->Publish(0, 1, three).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace gyrocal::hardware
