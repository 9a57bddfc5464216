// Step data blobs: one StepData (a step's raw window plus what was commanded) as one
// self-describing byte string, the content the job engine checkpoints (docs/storage.md,
// "Step data blobs").
//
// Layout (all integers and floats little-endian):
//   bytes 0..7    magic "GYCSTEP\0"
//   bytes 8..11   uint32 format version (1)
//   bytes 12..15  uint32 N: length of the JSON header
//   N bytes       JSON (UTF-8): {"index", "meta", "channels": [{"name","unit"}...],
//                 "t0_s", "dt_s", "rows", "first_sample", "last_sample"}
//   rows × channels float64, row-major (Window::data)
// first_sample and last_sample (the stream's numbers of the first and last row,
// Window::first_sample) are added in version 1 and left out when the window does not know
// them (a blob written before they were recorded); a gapless window has last_sample -
// first_sample + 1 == rows.
// t0_s and dt_s are JSON numbers written with round-trip precision (so they are exact);
// decoding checks that the data size equals rows × channels × 8.
//
// Encode(Decode(x)) == x byte for byte, and Decode(Encode(d)) reproduces d exactly
// (NaN payloads in the samples included; meta must be valid JSON without NaN).
//
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <string_view>

#include "gyrocal/common/status.h"
#include "gyrocal/server/procedure.h"

namespace gyrocal::server {

inline constexpr std::string_view kStepBlobMagic{"GYCSTEP\0", 8};
inline constexpr std::uint32_t kStepBlobVersion = 1;

std::string EncodeStepData(const StepData& step);

// DATA_LOSS for a truncated or malformed blob (bad magic, sizes that do not add up,
// unparsable header); FAILED_PRECONDITION for a version newer than this binary reads.
Result<StepData> DecodeStepData(std::string_view bytes);

}  // namespace gyrocal::server
