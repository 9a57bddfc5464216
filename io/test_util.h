// Test helpers for gyrocal::io, beside the scratch directory and byte I/O of
// gyrocal/testing/files.h: resident bytes of a mapping, raw bytes of values.
#pragma once

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>

#include "gyrocal/testing/files.h"

namespace gyrocal::testing {

// Resident bytes of the memory mapping that contains `address`, from /proc/self/smaps
// (0 when there is no such mapping). Unlike the process RSS, allocations elsewhere do not
// disturb it.
inline std::size_t MappingResidentBytes(const void* address) {
  const auto a = reinterpret_cast<std::uintptr_t>(address);
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t begin = 0, end = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> begin >> dash >> end && dash == '-') {
      inside = begin <= a && a < end;
      continue;
    }
    if (inside && line.rfind("Rss:", 0) == 0) {
      std::istringstream rss(line.substr(4));
      std::size_t kib = 0;
      rss >> kib;
      return kib * 1024;
    }
  }
  return 0;
}

// The raw little-endian bytes of a span of trivially copyable values.
template <typename T>
std::string RawBytes(const T* data, std::size_t n) {
  return std::string(reinterpret_cast<const char*>(data), n * sizeof(T));
}

}  // namespace gyrocal::testing
