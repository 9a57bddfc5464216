#include "gyrocal/common/utc_time.h"

#include <gtest/gtest.h>

namespace gyrocal {
namespace {

TEST(UtcTimeTest, FormatsWholeSecondsUtc) {
  EXPECT_EQ(FormatUtcUs(0), "1970-01-01T00:00:00Z");
  // 2026-12-14T04:10:01Z = 1797221401 s; the microseconds are truncated.
  EXPECT_EQ(FormatUtcUs(std::int64_t{1797221401} * 1000000 + 999999), "2026-12-14T04:10:01Z");
  EXPECT_EQ(FormatUtcUs(-1), "1969-12-31T23:59:59Z");  // toward the past
}

}  // namespace
}  // namespace gyrocal
