#include "gyrocal/common/clock.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace gyrocal {
namespace {

using namespace std::chrono_literals;

// Bounds every real-time wait of these tests: generous, it only turns a hang into a failure.
constexpr auto kPatience = 30s;

bool Eventually(const std::function<bool()>& done) {
  return SystemClock::Instance().WaitFor(done, kPatience, {}, 1ms);
}

TEST(ManualClockTest, SleepForAdvancesAtOnceAndCountsTheSleep) {
  ManualClock c(1'000);
  EXPECT_TRUE(c.SleepFor(250ms, {}));
  EXPECT_EQ(c.NowUs(), 1'000 + 250'000);
  EXPECT_EQ(c.SteadyNowUs(), c.NowUs());
  EXPECT_EQ(c.slept_us(), 250'000);
  c.Advance(1s);  // not a sleep
  EXPECT_EQ(c.slept_us(), 250'000);
  EXPECT_EQ(c.NowUs(), 1'000 + 1'250'000);
  std::stop_source stop;
  stop.request_stop();
  EXPECT_FALSE(c.SleepFor(1s, stop.get_token()));
  EXPECT_EQ(c.NowUs(), 1'000 + 1'250'000);  // a stopped sleep does not move time
}

TEST(ManualClockTest, AWaitEndsOnlyWhenAnotherThreadMovesTheClockToItsDeadline) {
  ManualClock c(0);
  std::atomic<bool> returned{false};
  std::int64_t ended_at = -1;
  bool result = true;
  std::thread waiter([&] {
    result = c.WaitFor(nullptr, 100ms);
    ended_at = c.NowUs();
    returned = true;
  });
  ASSERT_TRUE(Eventually([&] { return c.waiters() == 1; }));
  c.Advance(99ms);  // wakes the waiter, which goes back to waiting
  ASSERT_TRUE(Eventually([&] { return c.waiters() == 1 || returned; }));
  EXPECT_FALSE(returned.load());
  c.Advance(1ms);
  waiter.join();
  EXPECT_FALSE(result);  // the deadline, not a condition
  EXPECT_EQ(ended_at, 100'000);
  EXPECT_EQ(c.waiters(), 0);
}

TEST(ManualClockTest, AConditionIsSeenWithoutTimeMoving) {
  ManualClock c(0);
  std::atomic<bool> flag{false};
  bool result = false;
  std::thread waiter([&] { result = c.WaitFor([&] { return flag.load(); }, 1h, {}, 1ms); });
  flag = true;
  waiter.join();
  EXPECT_TRUE(result);
  EXPECT_EQ(c.NowUs(), 0);
}

TEST(ManualClockTest, MovingTheClockReevaluatesTheCondition) {
  ManualClock c(0);
  bool result = false;
  // A poll of an hour of real time: only the clock's move can wake the waiter in time.
  std::thread waiter([&] { result = c.WaitFor([&] { return c.NowUs() >= 5'000; }, 1h, {}, 1h); });
  ASSERT_TRUE(Eventually([&] { return c.waiters() == 1; }));
  c.Advance(5ms);
  waiter.join();
  EXPECT_TRUE(result);
}

TEST(ManualClockTest, AnotherThreadsSleepMovesTheClockForWaiters) {
  ManualClock c(0);
  bool result = true;
  std::thread waiter([&] { result = c.WaitFor(nullptr, 2s); });
  ASSERT_TRUE(Eventually([&] { return c.waiters() == 1; }));
  EXPECT_TRUE(c.SleepFor(2s, {}));
  waiter.join();
  EXPECT_FALSE(result);
  EXPECT_EQ(c.NowUs(), 2'000'000);
}

TEST(ManualClockTest, StopEndsAWait) {
  ManualClock c(0);
  std::stop_source stop;
  bool result = true;
  std::thread waiter([&] { result = c.WaitFor(nullptr, 1h, stop.get_token()); });
  ASSERT_TRUE(Eventually([&] { return c.waiters() == 1; }));
  stop.request_stop();
  waiter.join();
  EXPECT_FALSE(result);
  EXPECT_EQ(c.NowUs(), 0);
}

TEST(SystemClockTest, WaitsForAConditionOrItsDeadline) {
  SystemClock& c = SystemClock::Instance();
  EXPECT_GT(c.NowUs(), 1'500'000'000'000'000);  // after 2017: wall time, in µs
  std::atomic<bool> flag{false};
  std::thread setter([&] { flag = true; });
  EXPECT_TRUE(c.WaitFor([&] { return flag.load(); }, kPatience, {}, 1ms));
  setter.join();
  EXPECT_FALSE(c.WaitFor([] { return false; }, 5ms, {}, 1ms));
  EXPECT_FALSE(c.WaitFor(nullptr, 5ms));
  std::stop_source stop;
  stop.request_stop();
  EXPECT_FALSE(c.WaitFor(nullptr, 1h, stop.get_token()));
  EXPECT_FALSE(c.SleepFor(1h, stop.get_token()));
  EXPECT_TRUE(c.SleepFor(0us, {}));
}

}  // namespace
}  // namespace gyrocal
