// Step data blobs: one StepData (a step's raw window plus what was commanded) as one
// self-describing byte string, the content the job engine checkpoints (docs/storage.md,
// "Step data blobs").
//
// Layout (all integers and floats little-endian):
//   bytes 0..7    magic "GYCSTEP\0"
//   bytes 8..11   uint32 format version (1)
//   bytes 12..15  uint32 N: length of the JSON header
//   N bytes       JSON (UTF-8): {"index", "meta", "channels": [{"name","unit"}...],
//                 "t0_s", "dt_s", "rows", "first_sample", "last_sample"}, followed by
//                 spaces up to the next multiple of kStepBlobAlignment bytes of the blob
//                 (JSON's own whitespace: every version-1 reader parses it)
//   rows × channels float64, row-major (Window::data)
// first_sample and last_sample (the stream's numbers of the first and last row,
// Window::first_sample) are added in version 1 and left out when the window does not know
// them (a blob written before they were recorded); a gapless window has last_sample -
// first_sample + 1 == rows.
// t0_s and dt_s are JSON numbers written with round-trip precision (so they are exact);
// decoding checks that the data size equals rows × channels × 8. The samples start aligned,
// so a blob mapped into memory is read in place as doubles (ViewStepData). Blobs written
// before the padding have none and are read all the same.
//
// Everything the header holds is known when a window starts (hardware::WindowSink::begin:
// its layout and row count), so a step's blob is written as its rows arrive:
// EncodeStepHeader, then AppendStepSamples per piece, gives EncodeStepData's bytes.
//
// Encode(Decode(x)) == x byte for byte for every blob this version writes, and
// Decode(Encode(d)) reproduces d exactly (NaN payloads in the samples included; meta must be
// valid JSON without NaN).
//
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "gyrocal/common/status.h"
#include "gyrocal/server/procedure.h"

namespace gyrocal::server {

inline constexpr std::string_view kStepBlobMagic{"GYCSTEP\0", 8};
inline constexpr std::uint32_t kStepBlobVersion = 1;
// The samples start at a multiple of this many bytes (a cache line).
inline constexpr std::size_t kStepBlobAlignment = 64;

std::string EncodeStepData(const StepData& step);

// The bytes before the samples (magic, version, the padded header) of the blob of `step`,
// whose window gives the layout and the number of rows; its data are not read.
std::string EncodeStepHeader(const StepData& step);
// Appends the samples `values` (whole rows, row-major) as the blob stores them.
void AppendStepSamples(std::span<const double> values, std::string& out);

// DATA_LOSS for a truncated or malformed blob (bad magic, sizes that do not add up,
// unparsable header); FAILED_PRECONDITION for a version newer than this binary reads.
Result<StepData> DecodeStepData(std::string_view bytes);

// DecodeStepData without the copy: the window views the samples where they lie (Window::view,
// kept valid by `owner`, e.g. a storage::MappedBlob's). A blob whose samples are not aligned
// for doubles in memory (one written before the padding) is decoded into Window::data instead.
// Errors as DecodeStepData.
Result<StepData> ViewStepData(std::span<const std::byte> bytes, std::shared_ptr<const void> owner);

}  // namespace gyrocal::server
