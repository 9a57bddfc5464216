// Clock: the job engine's only source of time (lease expiry, heartbeats, backoff, the
// times written to the store). Injected so tests control time.
//
// Thread-safety: implementations are safe from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <stop_token>

namespace gyrocal::server {

class Clock {
 public:
  virtual ~Clock() = default;
  // Microseconds since the Unix epoch (UTC): the store's TimeUs.
  virtual std::int64_t NowUs() = 0;
  // Waits `d` on this clock; returns false early when `stop` is requested.
  virtual bool SleepFor(std::chrono::microseconds d, std::stop_token stop) = 0;
};

// Wall time (system_clock) and real sleeps.
class SystemClock final : public Clock {
 public:
  std::int64_t NowUs() override;
  bool SleepFor(std::chrono::microseconds d, std::stop_token stop) override;
};

// Test clock: time moves only by Advance() and by SleepFor (which returns at once, having
// advanced the clock by `d`, unless `stop` is already requested).
class ManualClock final : public Clock {
 public:
  explicit ManualClock(std::int64_t start_us) : now_us_(start_us) {}
  std::int64_t NowUs() override { return now_us_.load(); }
  bool SleepFor(std::chrono::microseconds d, std::stop_token stop) override {
    if (stop.stop_requested()) return false;
    now_us_ += d.count();
    slept_us_ += d.count();
    return true;
  }
  void Advance(std::chrono::microseconds d) { now_us_ += d.count(); }
  std::int64_t slept_us() const { return slept_us_.load(); }  // total of SleepFor calls

 private:
  std::atomic<std::int64_t> now_us_;
  std::atomic<std::int64_t> slept_us_{0};
};

}  // namespace gyrocal::server
