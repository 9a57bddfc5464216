// AcquireWindow: the measurement window of one step, selected from the stream's own
// timestamps and state channels: the server never waits on wall-clock time for data
// (docs/architecture.md §4). Used by `gyrocal record` and the job procedures.
//
// Sequence: the Acquisition's backlog is discarded (Acquisition::DiscardBacklog: only the
// window's own samples must be contiguous), then blocks are read; once `pre_s` of station
// time has been seen
// (0: at the first block) the optional `command` runs and returns the station time at which
// the table acknowledged it (e.g. ReadStatus().time_s after the command). Samples stamped at
// or before that time show the state before the command. The window is then
//   - with wait_settled: the `samples` rows starting at the first later sample whose
//     "table.settled" channel is 1 (the command clears "settled", so this is the new steady
//     state), and the table must stay settled through the window (else ABORTED: retry);
//   - without: the pre_s rows before the acknowledgement plus `samples` rows after it.
// The rows go to Window::data, or, with a `sink`, to the sink as they arrive (a long record
// is never held in memory: the job engine streams it to the step's blob).
// With `held_mode`, every row of the window after the acknowledgement must show that mode in
// its "table.mode" channel (else ABORTED: the table was stopped or faulted under the window,
// by a lost link, the watchdog or a fault, and the rows are not of the commanded motion).
// Errors: DATA_LOSS / DEADLINE_EXCEEDED from the stream (the window is unusable: retry),
// ABORTED when the table leaves its settled state or `held_mode` (retry), CANCELLED when
// `stop` is requested, INVALID_ARGUMENT for a missing channel or a window
// beyond max_record_samples, and whatever `command` or the sink returns.
//
// Thread-safety: uses `acquisition` from the calling thread only.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stop_token>
#include <string>
#include <vector>

#include "gyrocal/hardware/acquisition.h"
#include "gyrocal/hardware/turntable.h"

namespace gyrocal::hardware {

struct Window;

// Where a window's rows go instead of Window::data (WindowRequest::sink).
struct WindowSink {
  // Once, when the window starts and before its first row: the window's layout (session,
  // channels, t0_s, dt_s, first_sample) with `rows` the number of rows it will hold (pre_s
  // rows included), last_sample the stream number those rows end at without a gap, and no
  // data. The window then holds exactly that many rows ending there, unless it fails
  // (DATA_LOSS when it would end elsewhere).
  std::function<Status(const Window& layout)> begin;
  // The rows in order, whole rows (row-major, the layout's channels), as they arrive: a
  // block of the stream at a time. The span is valid during the call only.
  std::function<Status(std::span<const double> values)> rows;
};

struct WindowRequest {
  std::size_t samples = 0;  // rows after the command (or after settling)
  double duration_s = 0;    // or, when samples is 0: round(duration_s / dt) rows
  bool wait_settled = true;
  double pre_s = 0;  // station seconds recorded before the command (wait_settled = false)
  // Runs the step's command; returns the station time of its acknowledgement. Empty: no
  // command (the window starts at the first block, or at the first settled sample).
  std::function<Result<double>()> command;
  // Called once, right after `command`: the mode the command put the table in and that it
  // must hold through the window (position, rate, sine; shock, which lasts through the
  // pulse and its plateau; idle for a stop), or nullopt: no check.
  std::function<std::optional<TableMode>()> held_mode;
  std::vector<std::string> channels;  // columns to keep (empty: all), in this order
  // > 0: the most rows (pre_s rows included) the window may hold. A window that would need
  // more, at the rate of the stream's first block, is INVALID_ARGUMENT before anything is
  // recorded (the server's max_record_samples, docs/server.md).
  std::size_t max_record_samples = 0;
  // Longest wait for each block: Acquisition::Next's timeout, measured on the acquisition's
  // clock (DdsAcquisition: the Clock it was created with).
  std::chrono::milliseconds block_timeout{5000};
  // Called from AcquireWindow's thread as the window fills, for windows of 60 station
  // seconds or more: after each tenth of the window, with the station seconds recorded and
  // the window's length.
  std::function<void(double recorded_s, double window_s)> on_progress;
  // Set (both functions): the rows go to the sink as they arrive, and the Window returned
  // holds the layout and `rows` but no data. An error of the sink ends the window with it.
  WindowSink sink;
};

struct Window {
  std::uint64_t session = 0;  // the stream's session (SampleBlock::session) it came from
  // The stream's numbers (SampleBlock::first_sample + i, within `session`) of row 0 and of
  // the last row, each taken from the block that carried it: a window without a gap has
  // last_sample - first_sample + 1 == rows, which a reader of the stored step can check.
  // Unset in a window decoded from a step blob written before they were recorded.
  std::optional<std::uint64_t> first_sample, last_sample;
  std::vector<ChannelInfo> channels;
  double t0_s = 0;  // station time of row 0
  double dt_s = 0;
  std::size_t rows = 0;
  std::vector<double> data;  // rows × channels, row-major
  // The rows when they live elsewhere rather than in `data` (then empty): rows × channels
  // float64, row-major, at `view`, valid while `keep` lives (a step's blob mapped from the
  // store, read in place). A window recorded into a sink has neither until it is read back.
  const double* view = nullptr;
  std::shared_ptr<const void> keep;

  const double* values() const { return view != nullptr ? view : data.data(); }
  SampleView column(std::size_t c) const {
    return SampleView(values() + c, rows, static_cast<std::ptrdiff_t>(channels.size()));
  }
  // Index of a channel by name, or INVALID_ARGUMENT listing the channels.
  Result<std::size_t> Find(std::string_view name) const;
};

Result<Window> AcquireWindow(Acquisition& acquisition, const WindowRequest& request,
                             std::stop_token stop = {});

}  // namespace gyrocal::hardware
