// Helpers for the CLI integration tests: running the gyrocal binary, the bad-input
// contract as a matcher, fixture writers, and a fixture with a scratch directory per test
// (gyrocal/testing/files.h).
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/io/writers.h"
#include "gyrocal/testing/files.h"
#include "tests/run_process.h"

namespace gyrocal::clitest {

using testing::ProcessResult;
using testing::ReadBytes;
using testing::ScratchDir;
using testing::WriteBytes;

// Longest a single gyrocal run may take. The largest run here (a 60000-sample synth and
// its analysis) takes ~30 ms on a laptop; 60 s leaves three orders of magnitude for a
// loaded CI machine or a sanitizer build and still turns a hang into a failure.
inline constexpr std::chrono::seconds kRunTimeout{60};

inline ProcessResult RunGyrocal(const std::vector<std::string>& args) {
  return testing::RunProcess(GYROCAL_BINARY, args, kRunTimeout);
}

// Address-space limit for runs that probe allocation bugs: an argument that makes the
// binary try to allocate tens of GB then fails within seconds (bad_alloc) instead of
// exhausting the test machine. 2 GiB is > 20x what a single-threaded run here maps
// (pass --threads 1: each extra thread maps a stack and a malloc arena).
inline constexpr long kLimitedAddressSpaceKiB = 2L * 1024 * 1024;

// RunGyrocal under `ulimit -v kLimitedAddressSpaceKiB` (via /bin/sh, which then execs the
// binary, so the result is the binary's own).
inline ProcessResult RunGyrocalLimited(const std::vector<std::string>& args) {
  std::vector<std::string> sh = {
      "-c", "ulimit -v " + std::to_string(kLimitedAddressSpaceKiB) + " && exec \"$0\" \"$@\"",
      GYROCAL_BINARY};
  sh.insert(sh.end(), args.begin(), args.end());
  return testing::RunProcess("/bin/sh", sh, kRunTimeout);
}

// The bad-input contract (README.md, docs/cli.md): exit status exactly 2, nothing on stdout, and
// exactly one line on stderr that starts with "gyrocal: error:" and whose text (without
// the '\n') matches `message`.
MATCHER_P(IsBadInput, message,
          "exits 2 with empty stdout and one stderr line 'gyrocal: error: ...' that " +
              ::testing::DescribeMatcher<std::string>(message)) {
  if (!arg.ExitedWith(2)) {
    *result_listener << "did not exit with status 2";
    return false;
  }
  if (!arg.out.empty()) {
    *result_listener << "wrote to stdout";
    return false;
  }
  if (std::count(arg.err.begin(), arg.err.end(), '\n') != 1 || arg.err.back() != '\n') {
    *result_listener << "stderr is not exactly one line";
    return false;
  }
  if (!arg.err.starts_with("gyrocal: error:")) {
    *result_listener << "stderr does not start with 'gyrocal: error:'";
    return false;
  }
  const std::string line = arg.err.substr(0, arg.err.size() - 1);
  return ::testing::ExplainMatchResult(message, line, result_listener);
}

// Exit 0; stdout parses as exactly one JSON object. Returns it (null after a failure).
inline nlohmann::json JsonOutput(const ProcessResult& r) {
  EXPECT_TRUE(r.ExitedWith(0)) << ::testing::PrintToString(r);
  nlohmann::json j = nlohmann::json::parse(r.out, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(j.is_discarded()) << "stdout is not one JSON value:\n" << r.out;
  EXPECT_TRUE(j.is_object()) << "stdout is not a JSON object:\n" << r.out;
  return j.is_object() ? j : nlohmann::json();
}

// The numbers of a JSON array (empty, with a failure, when it is not all numbers).
inline std::vector<double> Numbers(const nlohmann::json& a) {
  std::vector<double> v;
  if (!a.is_array()) {
    ADD_FAILURE() << "not an array: " << a.dump();
    return v;
  }
  for (const nlohmann::json& x : a) {
    if (!x.is_number()) {
      ADD_FAILURE() << "not a number: " << x.dump();
      return {};
    }
    v.push_back(x.get<double>());
  }
  return v;
}

// A .npy version 1.0 file with any `descr` (e.g. "<i4", ">f8") and shape literal (e.g.
// "(4,)"), laid out as numpy writes it: header padded with spaces to a multiple of 64
// bytes including the 10-byte preamble, ending in '\n'; then `data` verbatim.
inline std::string NpyBytes(std::string_view descr, std::string_view shape, std::string_view data) {
  std::string header = "{'descr': '" + std::string(descr) +
                       "', 'fortran_order': False, 'shape': " + std::string(shape) + ", }";
  const std::size_t total = (10 + header.size() + 1 + 63) / 64 * 64;
  header.append(total - 10 - header.size() - 1, ' ');
  header += '\n';
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  return out + header + std::string(data);
}

// Fails the test (fatally for the caller's ASSERT_NO_FATAL_FAILURE) when a writer fails.
inline void ExpectOk(const Status& s) { ASSERT_TRUE(s.ok()) << s.ToString(); }

class CliTest : public ::testing::Test {
 protected:
  std::string File(std::string_view name) const { return dir_.File(name); }

  // Writes `text` verbatim to File(name) and returns the path.
  std::string Text(std::string_view name, std::string_view text) {
    const std::string path = File(name);
    WriteBytes(path, text);
    return path;
  }

 private:
  ScratchDir dir_;
};

}  // namespace gyrocal::clitest
