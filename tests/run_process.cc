#include "tests/run_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

extern char** environ;

namespace gyrocal::testing {

namespace {

std::string Errno(const char* what, int err) {
  return std::string(what) + ": " + std::strerror(err);
}

// Owns one file descriptor.
class Fd {
 public:
  Fd() = default;
  ~Fd() { Close(); }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  void Reset(int fd) {
    Close();
    fd_ = fd;
  }
  void Close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

bool MakePipe(Fd& read_end, Fd& write_end, std::string* error) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    *error = Errno("pipe2", errno);
    return false;
  }
  read_end.Reset(fds[0]);
  write_end.Reset(fds[1]);
  return true;
}

// Reads both pipes until EOF on both or until the deadline. Returns false on timeout.
bool Drain(Fd& out_fd, Fd& err_fd, std::chrono::steady_clock::time_point deadline,
           ProcessResult* r) {
  char buf[65536];
  while (out_fd.get() >= 0 || err_fd.get() >= 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p[2] = {{out_fd.get(), POLLIN, 0}, {err_fd.get(), POLLIN, 0}};  // fd -1: ignored
    const int n = ::poll(p, 2, static_cast<int>(left.count()));
    if (n < 0) {
      if (errno == EINTR) continue;
      r->error = Errno("poll", errno);
      return false;
    }
    if (n == 0) continue;  // the loop head sees the deadline
    Fd* fds[2] = {&out_fd, &err_fd};
    std::string* sinks[2] = {&r->out, &r->err};
    for (int i = 0; i < 2; ++i) {
      if (p[i].fd < 0 || p[i].revents == 0) continue;
      const ssize_t got = ::read(p[i].fd, buf, sizeof buf);
      if (got > 0) {
        sinks[i]->append(buf, static_cast<std::size_t>(got));
      } else if (got == 0 || errno != EINTR) {
        fds[i]->Close();  // EOF (or an error: nothing more will come)
      }
    }
  }
  return true;
}

}  // namespace

void PrintTo(const ProcessResult& r, std::ostream* os) {
  *os << "{started=" << r.started << " timed_out=" << r.timed_out << " exit_code=" << r.exit_code
      << " signal=" << r.term_signal;
  if (!r.error.empty()) *os << " error=\"" << r.error << "\"";
  *os << "\n--- stdout (" << r.out.size() << " bytes) ---\n"
      << r.out.substr(0, 4000) << "\n--- stderr (" << r.err.size() << " bytes) ---\n"
      << r.err.substr(0, 4000) << "\n}";
}

int SpawnChild(const std::string& program, const std::vector<std::string>& args, int stdout_fd,
               int stderr_fd, std::string* error) {
  std::vector<std::string> argv_storage;
  argv_storage.reserve(args.size() + 1);
  argv_storage.push_back(program);
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_storage) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  // dup2 clears O_CLOEXEC on the target; every other pipe end closes at exec.
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, stdout_fd, STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, stderr_fd, STDERR_FILENO);
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    *error = Errno(("posix_spawn " + program).c_str(), rc);
    return -1;
  }
  return pid;
}

ProcessResult RunProcess(const std::string& program, const std::vector<std::string>& args,
                         std::chrono::milliseconds timeout) {
  ProcessResult r;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  Fd out_read, out_write, err_read, err_write;
  if (!MakePipe(out_read, out_write, &r.error) || !MakePipe(err_read, err_write, &r.error)) {
    return r;
  }

  const int pid = SpawnChild(program, args, out_write.get(), err_write.get(), &r.error);
  out_write.Close();  // the child holds its own copies; EOF comes when it exits
  err_write.Close();
  if (pid < 0) return r;
  r.started = true;

  if (!Drain(out_read, err_read, deadline, &r)) {
    r.timed_out = r.error.empty();
    ::kill(pid, SIGKILL);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      r.error = Errno("waitpid", errno);
      return r;
    }
  }
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.term_signal = WTERMSIG(status);
  }
  return r;
}

}  // namespace gyrocal::testing
