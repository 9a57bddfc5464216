// Acquisition: synchronized sample blocks from a station (docs/dds.md).
//
// A block is n_samples rows of every channel at the times t0_s + i·dt_s on the station's
// clock (simulated time in the simulator). Channels are named with their unit; the names a
// station publishes are listed in docs/dds.md (reference channels such as
// "table.axis0.angle" [deg], "table.axis0.rate" [deg/s], raw quadrature "encoder.ux" /
// "encoder.uy" [V], the table state "table.mode" [1] and "table.settled" [1], and the DUT
// channels "dut.<name>" in the DUT's output unit).
//
// Loss is never silent. A source numbers its blocks (session, seq); a consumer that sees a
// gap, a reordering, a duplicate or a restarted session gets DATA_LOSS naming the samples and
// the station-time span affected, and the stream then continues from the block received.
// No block within the timeout is DEADLINE_EXCEEDED (a stalled stream).
//
// Thread-safety: one consumer thread per Acquisition object.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/common/sample_view.h"
#include "gyrocal/common/status.h"

namespace gyrocal::hardware {

struct ChannelInfo {
  std::string name;  // e.g. "table.axis0.rate"
  std::string unit;  // e.g. "deg/s"
  friend bool operator==(const ChannelInfo&, const ChannelInfo&) = default;
};

struct SampleBlock {
  std::string station;
  std::uint64_t session = 0;       // source incarnation
  std::uint64_t seq = 0;           // block number within the session, from 0
  std::uint64_t first_sample = 0;  // index of row 0 within the session
  double t0_s = 0;                 // station time of row 0, s
  double dt_s = 0;                 // sample period, s
  std::vector<ChannelInfo> channels;
  std::size_t n_samples = 0;
  std::vector<double> data;  // n_samples × channels.size(), row-major

  // Index of the channel with this name, if present.
  std::optional<std::size_t> FindChannel(std::string_view name) const;
  // Column c (strided view into `data`; valid while the block lives).
  SampleView column(std::size_t c) const;
  double t_end_s() const { return t0_s + static_cast<double>(n_samples) * dt_s; }
};

class Acquisition {
 public:
  virtual ~Acquisition() = default;
  // The next block in order. DATA_LOSS: blocks were lost or reordered before the block that
  // arrived (the message says which samples and times); the next call returns that block.
  // DEADLINE_EXCEEDED: no block within `timeout`. OUT_OF_RANGE: a finite source (file replay) is
  // exhausted.
  virtual Result<SampleBlock> Next(std::chrono::milliseconds timeout) = 0;
  // Drops the blocks received and not yet returned, and starts a new continuity run: the
  // next block is accepted whatever its session and seq. A consumer starting a window calls
  // it, since only the window's own samples must be contiguous: a backlog that overflowed
  // while nobody read (between jobs, during a retry's backoff) or a source restarted since
  // the last window is no loss of the window's data. Sources without a backlog (a file
  // replay) do nothing.
  virtual void DiscardBacklog() {}
};

// The continuity rule shared by every source's consumer side: feed each block's header in
// arrival order; OK when it directly follows the previous one.
class BlockSequenceChecker {
 public:
  Status Accept(const SampleBlock& block);
  // The next block starts a new run (accepted as a first block); the counts are kept.
  void Restart() { started_ = false; }
  std::uint64_t blocks_seen() const { return blocks_; }
  std::uint64_t losses() const { return losses_; }

 private:
  bool started_ = false;
  std::uint64_t session_ = 0, next_seq_ = 0, next_sample_ = 0;
  double next_t_s_ = 0, dt_s_ = 0;
  std::uint64_t blocks_ = 0, losses_ = 0;
};

}  // namespace gyrocal::hardware
