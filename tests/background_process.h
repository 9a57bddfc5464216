// BackgroundProcess: a child process that runs while the test talks to it, for the
// service-level tests that start `gyrocal sim` and `gyrocal serve` and crash them.
//
// Like RunProcess (run_process.h) the child is started with posix_spawn, inherits the
// environment (the loopback CYCLONEDDS_URI set by ctest), reads /dev/null on stdin and writes
// into two pipes; a reader thread drains both into memory so the child never blocks on a full
// pipe. The test can wait for a line matching a pattern, send signals and wait for the exit,
// each with a deadline. A child still running when the object is destroyed is killed with
// SIGKILL and reaped: a failing test never leaves a process behind.
//
// Thread-safety: one controlling thread; out()/err() may be called from any thread.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <regex>
#include <string>
#include <thread>
#include <vector>

namespace gyrocal::testing {

// How a background child ended.
struct ExitInfo {
  int exit_code = -1;   // exit status when the child exited normally, else -1
  int term_signal = 0;  // signal that ended the child, 0 when it exited normally
  bool ExitedWith(int code) const { return term_signal == 0 && exit_code == code; }
};

class BackgroundProcess {
 public:
  // Starts `program` (an absolute path) with `args` (argv[1..]). Check started() / error().
  BackgroundProcess(const std::string& program, const std::vector<std::string>& args);
  ~BackgroundProcess();  // SIGKILL and reap when still running
  BackgroundProcess(const BackgroundProcess&) = delete;
  BackgroundProcess& operator=(const BackgroundProcess&) = delete;

  bool started() const { return pid_ > 0; }
  const std::string& error() const { return error_; }
  pid_t pid() const { return pid_; }

  // Waits until a complete line of stdout or stderr matches `pattern` (std::regex_search)
  // and returns that line's match groups ([0] = the whole match). nullopt when the deadline
  // passes or both streams end (the child exited) without such a line.
  std::optional<std::vector<std::string>> WaitForLine(const std::string& pattern,
                                                      std::chrono::milliseconds timeout);

  // Sends `sig` to the child. False when it was already reaped or kill() failed.
  bool Signal(int sig);

  // Waits at most `timeout` for the child to exit; nullopt when it is still running.
  std::optional<ExitInfo> WaitExit(std::chrono::milliseconds timeout);

  // Everything captured so far.
  std::string out() const;
  std::string err() const;

 private:
  void ReadLoop(int out_fd, int err_fd);

  pid_t pid_ = -1;
  std::optional<ExitInfo> exit_;
  std::string error_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::string out_, err_;  // guarded by mu_
  bool eof_ = false;       // guarded by mu_: both pipes closed
  std::thread reader_;
};

// Prints the captured streams (for failure messages).
void PrintTo(const BackgroundProcess& p, std::ostream* os);

}  // namespace gyrocal::testing
