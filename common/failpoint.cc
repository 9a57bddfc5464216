// Failpoints (failpoint.h): GYROCAL_FAILPOINTS parsed once, a hit counter per armed name.
#include "gyrocal/common/failpoint.h"

#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>

namespace gyrocal {
namespace {

struct Armed {
  std::mutex mu;
  std::map<std::string, long, std::less<>> remaining;  // hits left before the kill
};

// Null when GYROCAL_FAILPOINTS arms nothing (the production case).
Armed* Parse() {
  const char* env = std::getenv("GYROCAL_FAILPOINTS");
  if (env == nullptr || *env == '\0') return nullptr;
  auto* a = new Armed();  // lives as long as the process
  std::string_view rest(env);
  while (!rest.empty()) {
    const std::size_t comma = rest.find(',');
    const std::string_view item = rest.substr(0, comma);
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) continue;
    const long n = std::strtol(std::string(item.substr(eq + 1)).c_str(), nullptr, 10);
    if (n >= 1) a->remaining[std::string(item.substr(0, eq))] = n;
  }
  return a;
}

}  // namespace

void Failpoint(std::string_view name) {
  static Armed* const a = Parse();
  if (a == nullptr) return;
  std::lock_guard l(a->mu);
  auto it = a->remaining.find(name);
  if (it == a->remaining.end() || --it->second > 0) return;
  // Said on stderr first (unbuffered) so that the test can tell which kill this was.
  std::fprintf(stderr, "gyrocal: failpoint %.*s: killing the process\n",
               static_cast<int>(name.size()), name.data());
  ::kill(::getpid(), SIGKILL);
}

}  // namespace gyrocal
