// Clock: the one source of time and of waits for the code whose timing tests control — the
// job engine (leases, heartbeats, retry backoff, monitor and worker polls, the times written
// to the store), the Modbus client (heartbeat period, reconnect backoff, first-connection
// retry), the DDS reader's block deadline and the simulated station (station time, heartbeat
// watchdog, injected delays). Production code uses SystemClock::Instance(); a test passes a
// ManualClock and moves time itself (docs/testing.md, "Time and waits").
//
// Time, in microseconds: NowUs() is wall time since the Unix epoch (UTC), for timestamps;
// SteadyNowUs() is monotonic from an arbitrary origin, for deadlines and periods.
//
// Two kinds of wait:
//   - SleepFor(d): the caller's own pause, during which it waits for nothing in particular
//     (a retry's backoff). A ManualClock advances itself by d and returns at once, so such a
//     pause costs a test no real time.
//   - WaitUntil / WaitFor: waits for a deadline, or for a condition that other threads make
//     true, to come (a periodic loop's period, a bounded wait). On a ManualClock the deadline
//     comes only when another thread moves the clock (Advance or SleepFor), so a test paces
//     such loops step by step.
//
// Thread-safety: every method of Clock, SystemClock and ManualClock is safe from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <stop_token>

namespace gyrocal {

class Clock {
 public:
  // How often WaitFor re-evaluates its condition when the caller names no period.
  static constexpr std::chrono::microseconds kDefaultPoll{10'000};

  virtual ~Clock() = default;
  // Wall time: microseconds since the Unix epoch (UTC): the store's TimeUs.
  virtual std::int64_t NowUs() = 0;
  // Monotonic time, microseconds from an arbitrary origin: deadlines and periods.
  virtual std::int64_t SteadyNowUs() = 0;
  // The caller's own pause of `d` (see above); false when `stop` is requested first (or
  // already). A negative `d` is no pause.
  virtual bool SleepFor(std::chrono::microseconds d, std::stop_token stop) = 0;
  // Blocks until `done()` returns true (returns true), SteadyNowUs() reaches `deadline_us`
  // or `stop` is requested (returns false). An empty `done` is no condition: the wait ends
  // at the deadline or the stop. `done` runs on the calling thread, holding no lock of the
  // clock: at once, then at least every `poll` of real time and whenever this clock moves.
  virtual bool WaitUntil(const std::function<bool()>& done, std::int64_t deadline_us,
                         std::stop_token stop, std::chrono::microseconds poll) = 0;

  // WaitUntil(done, SteadyNowUs() + timeout, stop, poll).
  bool WaitFor(const std::function<bool()>& done, std::chrono::microseconds timeout,
               std::stop_token stop = {}, std::chrono::microseconds poll = kDefaultPoll);
};

// Real time: system_clock for NowUs, steady_clock for SteadyNowUs and every wait.
class SystemClock final : public Clock {
 public:
  // The process-wide instance, the default of every component that takes a Clock.
  static SystemClock& Instance();

  std::int64_t NowUs() override;
  std::int64_t SteadyNowUs() override;
  bool SleepFor(std::chrono::microseconds d, std::stop_token stop) override;
  bool WaitUntil(const std::function<bool()>& done, std::int64_t deadline_us, std::stop_token stop,
                 std::chrono::microseconds poll) override;
};

// Test clock: one time line (NowUs() == SteadyNowUs()) that moves only forward, by Advance()
// and by SleepFor (which advances it by `d` and returns at once unless `stop` is already
// requested). Waiters in WaitUntil wake whenever it moves.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(std::int64_t start_us) : now_us_(start_us) {}

  std::int64_t NowUs() override { return now_us_.load(); }
  std::int64_t SteadyNowUs() override { return now_us_.load(); }
  bool SleepFor(std::chrono::microseconds d, std::stop_token stop) override;
  bool WaitUntil(const std::function<bool()>& done, std::int64_t deadline_us, std::stop_token stop,
                 std::chrono::microseconds poll) override;

  // Moves time forward by `d` (a negative `d` is ignored) and wakes every waiter.
  void Advance(std::chrono::microseconds d);
  // Total of the SleepFor calls, µs.
  std::int64_t slept_us() const { return slept_us_.load(); }
  // Threads blocked in WaitUntil since the clock last moved (Advance or SleepFor drops the
  // count to 0; a woken waiter that waits on counts again). A test waits for a loop to park
  // here before it moves the clock, so that the loop has seen every earlier move.
  int waiters() const;

 private:
  std::atomic<std::int64_t> now_us_;
  std::atomic<std::int64_t> slept_us_{0};
  mutable std::mutex mu_;
  std::condition_variable_any moved_;
  std::uint64_t generation_ = 0;  // guarded by mu_: +1 per move
  int parked_ = 0;                // guarded by mu_: see waiters()
};

}  // namespace gyrocal
