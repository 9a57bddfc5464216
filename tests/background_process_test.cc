#include "tests/background_process.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <cerrno>

namespace gyrocal::testing {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

TEST(BackgroundProcessTest, WaitsForALineThenStopsWithASignal) {
  BackgroundProcess p("/bin/sh", {"-c", "echo starting; echo 'ready on port 4242'; exec sleep 30"});
  ASSERT_TRUE(p.started()) << p.error();
  auto m = p.WaitForLine(R"(ready on port (\d+))", seconds(10));
  ASSERT_TRUE(m.has_value()) << ::testing::PrintToString(p);
  ASSERT_EQ(m->size(), 2u);
  EXPECT_EQ((*m)[1], "4242");
  EXPECT_FALSE(p.WaitExit(milliseconds(50)).has_value());  // still running
  ASSERT_TRUE(p.Signal(SIGTERM));
  auto e = p.WaitExit(seconds(10));
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->term_signal, SIGTERM);
  EXPECT_FALSE(p.Signal(SIGTERM));  // reaped: nothing to signal
}

TEST(BackgroundProcessTest, StderrLinesExitCodeAndAnEndedStream) {
  BackgroundProcess p("/bin/sh", {"-c", "echo 'boom: disk full' >&2; exit 3"});
  ASSERT_TRUE(p.started()) << p.error();
  EXPECT_TRUE(p.WaitForLine("disk full", seconds(10)).has_value());
  // The streams end with the child: waiting for a line that never comes returns at EOF.
  EXPECT_FALSE(p.WaitForLine("never printed", seconds(30)).has_value());
  auto e = p.WaitExit(seconds(10));
  ASSERT_TRUE(e.has_value());
  EXPECT_TRUE(e->ExitedWith(3));
  EXPECT_EQ(p.err(), "boom: disk full\n");
  EXPECT_EQ(p.out(), "");
}

TEST(BackgroundProcessTest, AnIncompleteLineDoesNotMatchAndTheDeadlineHolds) {
  BackgroundProcess p("/bin/sh", {"-c", "printf 'partial'; exec sleep 30"});
  ASSERT_TRUE(p.started()) << p.error();
  EXPECT_FALSE(p.WaitForLine("partial", milliseconds(300)).has_value());
}

TEST(BackgroundProcessTest, TheDestructorKillsARunningChild) {
  pid_t pid = -1;
  {
    BackgroundProcess p("/bin/sleep", {"30"});
    ASSERT_TRUE(p.started()) << p.error();
    pid = p.pid();
    ASSERT_EQ(::kill(pid, 0), 0);
  }
  errno = 0;
  EXPECT_EQ(::kill(pid, 0), -1);  // killed and reaped (no zombie left)
  EXPECT_EQ(errno, ESRCH);
}

TEST(BackgroundProcessTest, AMissingProgramIsReported) {
  BackgroundProcess p("/nonexistent/gyrocal", {});
  EXPECT_FALSE(p.started());
  EXPECT_NE(p.error().find("/nonexistent/gyrocal"), std::string::npos) << p.error();
}

}  // namespace
}  // namespace gyrocal::testing
