#include "gyrocal/common/utc_time.h"

#include <time.h>

#include <cstdio>

namespace gyrocal {

std::string FormatUtcUs(std::int64_t us) {
  // Floor division, so times before 1970 also round toward the past.
  std::int64_t s = us / 1000000;
  if (us % 1000000 < 0) --s;
  const time_t t = static_cast<time_t>(s);
  struct tm tm {};
  if (gmtime_r(&t, &tm) == nullptr) return std::to_string(us) + " us";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02dZ", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec);
  return buf;
}

}  // namespace gyrocal
