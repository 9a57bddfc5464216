// FileReplayAcquisition: an Acquisition that replays a recorded file (CSV with a header row
// or .npy, the formats `gyrocal analyze` reads) as sample blocks, for offline use and tests.
//
// Time base: from a time column (default "t", seconds; it must be uniform to within 1e-6 of
// the period, else INVALID_ARGUMENT) or, without one, from sample_rate_hz with t0 = 0. Every
// other column is a channel; CSV columns keep their names, .npy columns are "c0", "c1", ...
// Units are "" unless given. The replay is one session with contiguous blocks; after the
// last block Next() returns OUT_OF_RANGE.
//
// Thread-safety: one consumer thread (the Acquisition contract).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "gyrocal/hardware/acquisition.h"

namespace gyrocal::hardware {

struct FileReplayOptions {
  std::string path;
  std::string station = "replay";
  std::string time_column = "t";  // used when the file has a column of that name
  double sample_rate_hz = 0;      // needed when there is no time column
  std::size_t block_samples = 1000;
  std::vector<std::string> units;  // per channel (in file order, time column excluded)

  Status Validate() const;
};

class FileReplayAcquisition final : public Acquisition {
 public:
  static Result<std::unique_ptr<FileReplayAcquisition>> Open(FileReplayOptions options);
  ~FileReplayAcquisition() override;
  Result<SampleBlock> Next(std::chrono::milliseconds timeout) override;
  std::size_t total_samples() const;

 private:
  class Impl;
  explicit FileReplayAcquisition(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace gyrocal::hardware
