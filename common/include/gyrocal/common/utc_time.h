// Microseconds since the Unix epoch (the store's TimeUs) as UTC text for people:
// "2026-12-14T04:10:01Z" (whole seconds, truncated toward the past).
#pragma once

#include <cstdint>
#include <string>

namespace gyrocal {

std::string FormatUtcUs(std::int64_t us);

}  // namespace gyrocal
