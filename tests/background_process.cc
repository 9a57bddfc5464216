#include "tests/background_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>

#include "tests/run_process.h"

namespace gyrocal::testing {

namespace {

std::string Errno(const std::string& what, int err) { return what + ": " + std::strerror(err); }

// Searches the complete lines of `text` for `re`.
std::optional<std::vector<std::string>> MatchLine(const std::string& text, const std::regex& re) {
  std::istringstream in(text);
  std::string line;
  std::size_t consumed = 0;
  while (std::getline(in, line)) {
    consumed += line.size() + 1;
    if (consumed > text.size()) break;  // the last line has no newline yet: incomplete
    std::smatch m;
    if (std::regex_search(line, m, re)) {
      std::vector<std::string> groups;
      for (const auto& g : m) groups.push_back(g.str());
      return groups;
    }
  }
  return std::nullopt;
}

}  // namespace

BackgroundProcess::BackgroundProcess(const std::string& program,
                                     const std::vector<std::string>& args) {
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) {
    error_ = Errno("pipe2", errno);
    return;
  }
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    error_ = Errno("pipe2", errno);
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    return;
  }
  const int pid = SpawnChild(program, args, out_pipe[1], err_pipe[1], &error_);
  ::close(out_pipe[1]);  // the child holds its own copies; EOF comes when it exits
  ::close(err_pipe[1]);
  if (pid < 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    return;
  }
  pid_ = pid;
  reader_ = std::thread([this, o = out_pipe[0], e = err_pipe[0]] { ReadLoop(o, e); });
}

BackgroundProcess::~BackgroundProcess() {
  if (pid_ > 0 && !exit_) {
    ::kill(pid_, SIGKILL);
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
  }
  if (reader_.joinable()) reader_.join();  // EOF once the child (and its copies) are gone
}

void BackgroundProcess::ReadLoop(int out_fd, int err_fd) {
  char buf[65536];
  int fds[2] = {out_fd, err_fd};
  std::string* sinks[2] = {&out_, &err_};
  while (fds[0] >= 0 || fds[1] >= 0) {
    pollfd p[2] = {{fds[0], POLLIN, 0}, {fds[1], POLLIN, 0}};  // fd -1: ignored
    if (::poll(p, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < 2; ++i) {
      if (p[i].fd < 0 || p[i].revents == 0) continue;
      const ssize_t got = ::read(p[i].fd, buf, sizeof buf);
      if (got > 0) {
        std::lock_guard l(mu_);
        sinks[i]->append(buf, static_cast<std::size_t>(got));
      } else if (got == 0 || errno != EINTR) {
        ::close(fds[i]);  // EOF (or an error: nothing more will come)
        fds[i] = -1;
      }
    }
    cv_.notify_all();
  }
  for (int fd : fds) {
    if (fd >= 0) ::close(fd);
  }
  std::lock_guard l(mu_);
  eof_ = true;
  cv_.notify_all();
}

std::optional<std::vector<std::string>> BackgroundProcess::WaitForLine(
    const std::string& pattern, std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return std::nullopt;
  const std::regex re(pattern);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::unique_lock l(mu_);
  while (true) {
    if (auto m = MatchLine(out_, re)) return m;
    if (auto m = MatchLine(err_, re)) return m;
    if (eof_) return std::nullopt;
    if (cv_.wait_until(l, deadline) == std::cv_status::timeout) {
      if (auto m = MatchLine(out_, re)) return m;
      if (auto m = MatchLine(err_, re)) return m;
      return std::nullopt;
    }
  }
}

bool BackgroundProcess::Signal(int sig) {
  if (pid_ <= 0 || exit_) return false;
  return ::kill(pid_, sig) == 0;
}

std::optional<ExitInfo> BackgroundProcess::WaitExit(std::chrono::milliseconds timeout) {
  if (exit_ || pid_ <= 0) return exit_;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      ExitInfo e;
      if (WIFEXITED(status)) e.exit_code = WEXITSTATUS(status);
      if (WIFSIGNALED(status)) e.term_signal = WTERMSIG(status);
      exit_ = e;
      return exit_;
    }
    if (r < 0 && errno != EINTR) {
      error_ = Errno("waitpid", errno);
      return std::nullopt;
    }
    if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

std::string BackgroundProcess::out() const {
  std::lock_guard l(mu_);
  return out_;
}

std::string BackgroundProcess::err() const {
  std::lock_guard l(mu_);
  return err_;
}

void PrintTo(const BackgroundProcess& p, std::ostream* os) {
  const std::string out = p.out(), err = p.err();
  *os << "{pid=" << p.pid();
  if (!p.error().empty()) *os << " error=\"" << p.error() << "\"";
  *os << "\n--- stdout (" << out.size() << " bytes) ---\n"
      << out.substr(out.size() > 4000 ? out.size() - 4000 : 0) << "\n--- stderr (" << err.size()
      << " bytes) ---\n"
      << err.substr(err.size() > 4000 ? err.size() - 4000 : 0) << "\n}";
}

}  // namespace gyrocal::testing
