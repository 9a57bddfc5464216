// Failpoints: an armed name kills the process with SIGKILL on its N-th pass; others pass.
#include "gyrocal/common/failpoint.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>
#include <unistd.h>

namespace gyrocal {
namespace {

TEST(FailpointTest, UnarmedFailpointsPass) {
  // This process was started without GYROCAL_FAILPOINTS (ctest's environment has none).
  ASSERT_EQ(std::getenv("GYROCAL_FAILPOINTS"), nullptr);
  Failpoint("test.anything");
  SUCCEED();
}

TEST(FailpointTest, AnArmedNameKillsTheProcessOnItsNthPass) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");  // a fresh process: the variable is read
  EXPECT_EXIT(
      {
        ::setenv("GYROCAL_FAILPOINTS", "test.other=5,test.crash=2", 1);
        Failpoint("test.crash");  // first pass: goes on
        Failpoint("test.other");
        Failpoint("test.unknown");
        Failpoint("test.crash");  // second pass: SIGKILL
        std::_Exit(0);
      },
      ::testing::KilledBySignal(SIGKILL), "failpoint test.crash");
}

}  // namespace
}  // namespace gyrocal
