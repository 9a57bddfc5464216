// Test-only: a scratch directory per test, whole-file byte I/O and checks that need file
// permissions to apply, for the tests of every layer. Failures are gtest failures of the
// calling test.
//
// Thread-safety: a ScratchDir belongs to one test; the functions are safe on distinct paths.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <system_error>

namespace gyrocal::testing {

// A fresh directory (mode 0700) under the gtest temporary directory, removed with its
// contents on destruction.
class ScratchDir {
 public:
  ScratchDir() {
    std::string tmpl = ::testing::TempDir() + "gyrocal_test_XXXXXX";
    if (::mkdtemp(tmpl.data()) == nullptr) ADD_FAILURE() << "mkdtemp failed for " << tmpl;
    path_ = tmpl;
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::string& path() const { return path_; }
  // path()/name
  std::string File(std::string_view name) const { return path_ + "/" + std::string(name); }

 private:
  std::string path_;
};

// Writes `bytes` to `path` (created or truncated).
inline void WriteBytes(const std::string& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

// The whole file ("" when it cannot be read).
inline std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Expects `check()` (-> bool, printing its own diagnostics to stderr) to return true where
// permission bits apply: in this process, or when it runs as root (which bypasses them) in
// a child process (a death test) as user and group "nobody", 65534. Whatever `check` opens
// must then be reachable by "nobody" (a ScratchDir is 0700: chmod it 0755 first).
template <typename Check>
void ExpectTrueWithoutRoot(Check check) {
  if (::geteuid() != 0) {
    EXPECT_TRUE(check());
    return;
  }
  EXPECT_EXIT(
      {
        if (::setgid(65534) != 0 || ::setuid(65534) != 0) std::_Exit(2);
        std::_Exit(check() ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
}

// ExpectTrueWithoutRoot for a call that must fail: `call()` returns a Status (anything with
// code(), message() and ToString()) with `code` and exactly `message`.
template <typename Call, typename Code>
void ExpectErrorWithoutRoot(Call call, Code code, const std::string& message) {
  ExpectTrueWithoutRoot([&] {
    const auto s = call();
    const bool as_expected = s.code() == code && s.message() == message;
    if (!as_expected) std::fprintf(stderr, "got %s\n", s.ToString().c_str());
    return as_expected;
  });
}

// Creates the directory `name` in `dir` with mode 0555 (whatever the umask: no one but
// root may create files in it) and opens `dir` to others (0755), for the checks above.
// Returns its path.
inline std::string ReadOnlyDirectory(const ScratchDir& dir, std::string_view name) {
  const std::string path = dir.File(name);
  EXPECT_EQ(::mkdir(path.c_str(), 0555), 0) << path;
  EXPECT_EQ(::chmod(path.c_str(), 0555), 0) << path;
  EXPECT_EQ(::chmod(dir.path().c_str(), 0755), 0) << dir.path();
  return path;
}

}  // namespace gyrocal::testing
