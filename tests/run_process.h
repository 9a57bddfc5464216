// RunProcess: runs a program as a child process and captures what it did, for the
// integration tests that drive the gyrocal binary from the outside.
//
// The child is started with posix_spawn, inherits the environment (so the loopback
// CYCLONEDDS_URI set by ctest reaches it), reads /dev/null on stdin, and writes into two
// pipes that are drained concurrently (so a child writing much to both streams cannot
// deadlock against the parent). A child still running at the deadline is killed with
// SIGKILL and reported as timed out: a hang fails the test instead of blocking the suite.
//
// Thread-safety: independent calls are safe.
#pragma once

#include <chrono>
#include <ostream>
#include <string>
#include <vector>

namespace gyrocal::testing {

struct ProcessResult {
  bool started = false;    // false: the program could not be spawned (see `error`)
  bool timed_out = false;  // killed at the deadline
  int exit_code = -1;      // exit status when the child exited normally, else -1
  int term_signal = 0;     // signal that ended the child, 0 when it exited normally
  std::string out;         // everything the child wrote to stdout
  std::string err;         // everything the child wrote to stderr
  std::string error;       // why spawning or waiting failed, empty on success

  // True when the child ran and exited by itself with this status.
  bool ExitedWith(int code) const {
    return started && !timed_out && term_signal == 0 && exit_code == code;
  }
};

// Prints the whole result (gtest uses it in failure messages).
void PrintTo(const ProcessResult& r, std::ostream* os);

// Starts `program` (an absolute path) with `args` (argv[1..]), the environment inherited,
// stdin from /dev/null and stdout/stderr on `stdout_fd`/`stderr_fd` (the caller closes its
// own copies afterwards). Returns the pid, or -1 with `*error` saying why.
int SpawnChild(const std::string& program, const std::vector<std::string>& args, int stdout_fd,
               int stderr_fd, std::string* error);

// Runs `program` (an absolute path) with `args` (argv[1..]) and waits at most `timeout`.
ProcessResult RunProcess(const std::string& program, const std::vector<std::string>& args,
                         std::chrono::milliseconds timeout);

}  // namespace gyrocal::testing
