#include "gyrocal/hardware/window.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>

namespace gyrocal::hardware {

namespace {

std::string ChannelList(const std::vector<ChannelInfo>& channels) {
  std::string s;
  for (const ChannelInfo& c : channels) s += (s.empty() ? "" : ", ") + c.name;
  return s;
}

}  // namespace

Result<std::size_t> Window::Find(std::string_view name) const {
  for (std::size_t i = 0; i < channels.size(); ++i) {
    if (channels[i].name == name) return i;
  }
  return InvalidArgumentError(
      fmt::format("no channel '{}' in the window (it has: {})", name, ChannelList(channels)));
}

Result<Window> AcquireWindow(Acquisition& acq, const WindowRequest& req, std::stop_token stop) {
  if (req.samples == 0 && !(req.duration_s > 0)) {
    return InvalidArgumentError("a window needs samples >= 1 or duration_s > 0");
  }
  if (req.pre_s < 0 || (req.pre_s > 0 && req.wait_settled)) {
    return InvalidArgumentError("pre_s must be >= 0, and 0 when waiting for settled");
  }
  // Only the window's own samples must be contiguous: what queued up since the last window
  // (possibly with gaps, or from a source that restarted) is dropped, and the sequence check
  // starts again at the first block from here on.
  acq.DiscardBacklog();
  Window w;
  std::vector<std::size_t> picks;
  std::size_t c_settled = 0, c_mode = 0;
  std::optional<TableMode> held;
  double t_first = 0, t_ack = 0;
  bool have_layout = false, commanded = !req.command, started = false;
  std::size_t remaining = req.samples;
  // Rows before the acknowledgement kept for the pre window (wait_settled = false), with
  // their times and stream numbers.
  struct PreRow {
    double t;
    std::uint64_t sample;
    std::vector<double> values;
  };
  std::deque<PreRow> pre;
  std::size_t pre_rows = 0;
  std::vector<double> row;
  int reported_tenth = 0;
  // With a sink: the rows of the current block, handed over at the block's end.
  const bool to_sink = req.sink.begin && req.sink.rows;
  std::vector<double> chunk;
  std::vector<double>& out = to_sink ? chunk : w.data;
  const auto hand_over = [&]() -> Status {
    if (!to_sink || chunk.empty()) return Status::Ok();
    Status s = req.sink.rows(chunk);
    chunk.clear();
    return s;
  };
  // A sink gets the stream number of the last row with the layout, before the rows: the
  // one a window without a gap ends at; the window checks that it does.
  std::uint64_t predicted_last = 0;
  while (true) {
    if (stop.stop_requested()) return Status(StatusCode::kCancelled, "acquisition cancelled");
    Result<SampleBlock> b = acq.Next(req.block_timeout);
    if (!b.ok()) return b.status();
    const std::size_t nc = b->channels.size();
    if (!have_layout) {
      have_layout = true;
      w.session = b->session;
      t_first = b->t0_s;
      w.dt_s = b->dt_s;
      pre_rows = static_cast<std::size_t>(std::llround(req.pre_s / b->dt_s));
      if (remaining == 0) {
        remaining = static_cast<std::size_t>(std::max(1LL, std::llround(req.duration_s / b->dt_s)));
      }
      if (req.max_record_samples > 0 && pre_rows + remaining > req.max_record_samples) {
        return InvalidArgumentError(
            fmt::format("the window needs {} samples ({:g} s at station {}'s {:g} Hz), more than "
                        "max_record_samples {}",
                        pre_rows + remaining, static_cast<double>(pre_rows + remaining) * b->dt_s,
                        b->station, 1 / b->dt_s, req.max_record_samples));
      }
      if (req.channels.empty()) {
        for (std::size_t c = 0; c < nc; ++c) picks.push_back(c);
      } else {
        for (const std::string& name : req.channels) {
          const std::optional<std::size_t> c = b->FindChannel(name);
          if (!c) {
            return InvalidArgumentError(fmt::format("station {} has no channel '{}' (it has: {})",
                                                    b->station, name, ChannelList(b->channels)));
          }
          picks.push_back(*c);
        }
      }
      for (std::size_t c : picks) w.channels.push_back(b->channels[c]);
      const std::optional<std::size_t> s = b->FindChannel("table.settled");
      if (req.wait_settled && !s) {
        return InvalidArgumentError(
            fmt::format("station {} publishes no table.settled channel", b->station));
      }
      c_settled = s.value_or(0);
      const std::optional<std::size_t> m = b->FindChannel("table.mode");
      if (req.held_mode && !m) {
        return InvalidArgumentError(
            fmt::format("station {} publishes no table.mode channel", b->station));
      }
      c_mode = m.value_or(0);
    }
    for (std::size_t i = 0; i < b->n_samples; ++i) {
      const double t = b->t0_s + static_cast<double>(i) * b->dt_s;
      const std::uint64_t sample = b->first_sample + i;
      const double* src = b->data.data() + i * nc;
      if (!commanded && t >= t_first + req.pre_s) {
        Result<double> ack = req.command();
        if (!ack.ok()) return ack.status();
        t_ack = *ack;
        commanded = true;
        if (req.held_mode) held = req.held_mode();
      }
      // A sample stamped at the acknowledgement shows the state before the command; half a
      // period absorbs the rounding between t0 + i·dt and the station clock.
      const bool after = commanded && (!req.command || t > t_ack + 0.5 * b->dt_s);
      if (!started) {
        if (req.wait_settled) {
          if (!(after && src[c_settled] == 1)) continue;
        } else if (!after) {
          row.assign(picks.size(), 0);
          for (std::size_t k = 0; k < picks.size(); ++k) row[k] = src[picks[k]];
          pre.push_back({t, sample, row});
          while (pre.size() > pre_rows) pre.pop_front();
          continue;
        }
        started = true;
        w.t0_s = pre.empty() ? t : pre.front().t;
        w.first_sample = pre.empty() ? sample : pre.front().sample;
        if (to_sink) {
          // Every row the window will hold: the pre rows and `remaining` from here on.
          w.rows = pre.size() + remaining;
          predicted_last = *w.first_sample + w.rows - 1;
          w.last_sample = predicted_last;
          GYROCAL_RETURN_IF_ERROR(req.sink.begin(w));
        }
        for (const PreRow& p : pre) out.insert(out.end(), p.values.begin(), p.values.end());
        w.rows = pre.size();
        pre.clear();
      } else if (req.wait_settled && src[c_settled] != 1) {
        return Status(StatusCode::kAborted,
                      fmt::format("the table left its settled state at t = {:.6f} s, {} samples "
                                  "into the window",
                                  t, w.rows));
      }
      if (held && after && src[c_mode] != static_cast<double>(*held)) {
        const double m = src[c_mode];
        const bool known =
            m >= 0 && m <= static_cast<double>(TableMode::kFault) && m == std::floor(m);
        return Status(StatusCode::kAborted,
                      fmt::format("the table left {} mode at t = {:.6f} s, {} samples into the "
                                  "window (now {})",
                                  TableModeName(*held), t, w.rows,
                                  known ? std::string(TableModeName(static_cast<TableMode>(m)))
                                        : fmt::format("mode {:g}", m)));
      }
      for (std::size_t k = 0; k < picks.size(); ++k) out.push_back(src[picks[k]]);
      ++w.rows;
      w.last_sample = sample;
      if (--remaining == 0) {
        if (to_sink && sample != predicted_last) {
          return DataLossError(fmt::format(
              "the window ended at stream sample {}, not at the {} its {} rows from sample {} "
              "end at",
              sample, predicted_last, w.rows, *w.first_sample));
        }
        GYROCAL_RETURN_IF_ERROR(hand_over());
        return w;
      }
    }
    GYROCAL_RETURN_IF_ERROR(hand_over());
    if (started && req.on_progress) {
      const double total_s = static_cast<double>(w.rows + remaining) * w.dt_s;
      const int tenth = static_cast<int>(10 * w.rows / (w.rows + remaining));
      if (total_s >= 60 && tenth > reported_tenth) {
        reported_tenth = tenth;
        req.on_progress(static_cast<double>(w.rows) * w.dt_s, total_s);
      }
    }
  }
}

}  // namespace gyrocal::hardware
