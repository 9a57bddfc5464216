// The Store conformance suite: every back end instantiates it with its factory
// (INSTANTIATE_TEST_SUITE_P(Sqlite, StoreTest, ...)), so all implementations are held to
// the same contract. Time is injected (fixed microsecond values), never read.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <ostream>
#include <string>

#include "gyrocal/storage/store.h"
#include "gyrocal/testing/files.h"

namespace gyrocal::storage::testing {

struct StoreFactory {
  std::string name;
  // Opens (creating on first use) the store whose state lives under `dir`.
  std::function<Result<std::unique_ptr<Store>>(const std::string& dir)> open;
};

// gtest names the parameter by this instead of dumping its bytes.
inline void PrintTo(const StoreFactory& f, std::ostream* os) { *os << f.name; }

inline constexpr TimeUs kT0 = 1'700'000'000'000'000;  // 2023-11-14, a fixed "now"
inline constexpr TimeUs kDay = 86'400'000'000;
inline constexpr std::int64_t kLease = 30'000'000;  // 30 s

inline Context Ctx(TimeUs now, std::string actor = "test") {
  return Context{std::move(actor), "unit test", now};
}

class StoreTest : public ::testing::TestWithParam<StoreFactory> {
 protected:
  void SetUp() override { Reopen(); }
  void TearDown() override { store_.reset(); }
  void Reopen() {
    store_.reset();
    auto s = GetParam().open(dir_.path());
    ASSERT_TRUE(s.ok()) << s.status();
    store_ = std::move(s).value();
  }
  Store& store() { return *store_; }
  const std::string& dir() const { return dir_.path(); }

  // A model with one spec limit and one DUT of it.
  std::int64_t MakeDut(const std::string& serial = "SN1");
  // A station running `types`, certified from kT0 - 100 days to kT0 + 100 days.
  void MakeStation(const std::string& id, std::vector<std::string> types,
                   TimeUs cert_due = kT0 + 100 * kDay);
  std::int64_t Submit(std::int64_t dut, const std::string& request, const std::string& type,
                      int priority, TimeUs at);

 private:
  gyrocal::testing::ScratchDir dir_;  // declared first: outlives the store
  std::unique_ptr<Store> store_;
};

}  // namespace gyrocal::storage::testing
