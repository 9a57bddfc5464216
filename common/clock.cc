#include "gyrocal/common/clock.h"

#include <algorithm>
#include <limits>

namespace gyrocal {

namespace {

using std::chrono::microseconds;

// Waits on real time are cut into slices no longer than this, so that a far deadline never
// overflows steady_clock's arithmetic.
constexpr microseconds kMaxSlice = std::chrono::hours(1);

// Blocks the calling thread for `d` of real time or until `stop` is requested.
void WaitReal(microseconds d, const std::stop_token& stop) {
  std::mutex m;
  std::condition_variable_any cv;
  std::unique_lock l(m);
  cv.wait_for(l, stop, d, [] { return false; });
}

}  // namespace

bool Clock::WaitFor(const std::function<bool()>& done, microseconds timeout, std::stop_token stop,
                    microseconds poll) {
  const std::int64_t now = SteadyNowUs();
  constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
  const std::int64_t deadline = timeout.count() > kNever - now ? kNever : now + timeout.count();
  return WaitUntil(done, deadline, std::move(stop), poll);
}

SystemClock& SystemClock::Instance() {
  static SystemClock clock;
  return clock;
}

std::int64_t SystemClock::NowUs() {
  return std::chrono::duration_cast<microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::int64_t SystemClock::SteadyNowUs() {
  return std::chrono::duration_cast<microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool SystemClock::SleepFor(microseconds d, std::stop_token stop) {
  const std::int64_t end = SteadyNowUs() + std::max<std::int64_t>(0, d.count());
  while (!stop.stop_requested()) {
    const std::int64_t left = end - SteadyNowUs();
    if (left <= 0) return true;
    WaitReal(std::min(microseconds(left), kMaxSlice), stop);
  }
  return false;
}

bool SystemClock::WaitUntil(const std::function<bool()>& done, std::int64_t deadline_us,
                            std::stop_token stop, microseconds poll) {
  while (true) {
    if (done && done()) return true;
    if (stop.stop_requested()) return false;
    const std::int64_t left = deadline_us - SteadyNowUs();
    if (left <= 0) return false;
    microseconds slice = std::min(microseconds(left), kMaxSlice);
    if (done) slice = std::min(slice, std::max(poll, microseconds(1)));
    WaitReal(slice, stop);
  }
}

bool ManualClock::SleepFor(microseconds d, std::stop_token stop) {
  if (stop.stop_requested()) return false;
  if (d.count() > 0) {
    slept_us_ += d.count();
    Advance(d);
  }
  return true;
}

void ManualClock::Advance(microseconds d) {
  if (d.count() <= 0) return;
  {
    std::lock_guard l(mu_);
    now_us_ += d.count();
    ++generation_;
    parked_ = 0;  // every parked waiter is woken: none waits on the new time yet
  }
  moved_.notify_all();
}

bool ManualClock::WaitUntil(const std::function<bool()>& done, std::int64_t deadline_us,
                            std::stop_token stop, microseconds poll) {
  std::unique_lock l(mu_);
  while (true) {
    const std::uint64_t seen = generation_;
    // `done` may read state guarded by locks of its own, or move this clock: never under mu_.
    l.unlock();
    const bool ok = done && done();
    l.lock();
    if (ok) return true;
    if (now_us_.load() >= deadline_us || stop.stop_requested()) return false;
    if (generation_ != seen) continue;  // moved while `done` ran
    const auto moved = [&] { return generation_ != seen; };
    ++parked_;
    if (done) {
      moved_.wait_for(l, stop, std::max(poll, microseconds(1)), moved);
    } else {
      moved_.wait(l, stop, moved);
    }
    if (generation_ == seen) --parked_;  // a poll or the stop woke it: Advance did not count it
  }
}

int ManualClock::waiters() const {
  std::lock_guard l(mu_);
  return parked_;
}

}  // namespace gyrocal
