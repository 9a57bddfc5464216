// gyrocal record: drive one station over Modbus and record its DDS sample stream to a file
// (CSV with a header row, or .npy), for offline analysis with `gyrocal analyze`.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/io/writers.h"

namespace gyrocal::cli {

namespace {

using namespace std::chrono_literals;

bool EndsWith(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// "a=b,c=d" → pairs; "b" alone keeps its name.
Result<std::vector<std::pair<std::string, std::string>>> ParseSelect(std::string_view text) {
  std::vector<std::pair<std::string, std::string>> out;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    const std::string_view item = text.substr(0, comma);
    const std::size_t eq = item.find('=');
    const std::string name(item.substr(0, eq));
    const std::string channel(eq == std::string_view::npos ? item : item.substr(eq + 1));
    if (name.empty() || channel.empty()) {
      return InvalidArgumentError(
          fmt::format("--select: '{}' is not NAME=CHANNEL or CHANNEL", item));
    }
    out.emplace_back(name, channel);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  return out;
}

Result<std::pair<double, double>> ParsePair(std::string_view text, std::string_view flag) {
  const std::size_t colon = text.find(':');
  double a = 0, b = 0;
  if (colon == std::string_view::npos ||
      std::sscanf(std::string(text).c_str(), "%lf:%lf", &a, &b) != 2) {
    return InvalidArgumentError(fmt::format("{} needs two numbers A:B, got '{}'", flag, text));
  }
  return std::make_pair(a, b);
}

Status Run(const RecordArgs& a) {
  if (!(a.duration_s > 0) || a.pre_s < 0) {
    return InvalidArgumentError("--duration must be > 0 s and --pre >= 0 s (simulated seconds)");
  }
  if (!EndsWith(a.output, ".csv") && !EndsWith(a.output, ".npy")) {
    return InvalidArgumentError(fmt::format("--output {}: use a .csv or .npy file name", a.output));
  }
  const int commands =
      (a.move_deg ? 1 : 0) + (a.hold_rate_dps ? 1 : 0) + !a.sine.empty() + !a.shock.empty();
  if (commands > 1) {
    return InvalidArgumentError("give at most one of --move-deg, --hold-rate-dps, --sine, --shock");
  }
  std::vector<std::pair<std::string, std::string>> select;
  if (!a.select.empty()) {
    GYROCAL_ASSIGN_OR_RETURN(select, ParseSelect(a.select));
  }

  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<hardware::DdsAcquisition> acq,
                           hardware::DdsAcquisition::Create(a.station, a.domain));
  hardware::ModbusTurntableOptions mo;
  mo.host = a.host;
  mo.port = a.port;
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<hardware::ModbusTurntable> table,
                           hardware::ModbusTurntable::Connect(mo));
  GYROCAL_RETURN_IF_ERROR(acq->WaitForPublisher(10s));

  std::vector<hardware::ChannelInfo> channels;
  std::vector<std::size_t> picks;  // block column of each output column
  std::vector<double> t;
  std::vector<std::vector<double>> cols;
  double t_begin = -1;
  long long remaining = 0;  // samples still to record once recording
  bool commanded = commands == 0;
  bool recording = false;
  double t_command = 0;  // station time at which the command was acknowledged
  auto command = [&]() -> Status {
    if (a.move_deg) return table->MoveTo({a.axis, *a.move_deg, 0, 0});
    if (a.hold_rate_dps) return table->HoldRate({a.axis, *a.hold_rate_dps, 0});
    if (!a.sine.empty()) {
      GYROCAL_ASSIGN_OR_RETURN(auto fa, ParsePair(a.sine, "--sine"));
      return table->Sine({a.axis, fa.first, fa.second});
    }
    GYROCAL_ASSIGN_OR_RETURN(auto pw, ParsePair(a.shock, "--shock"));
    return table->Shock({a.axis, pw.first, pw.second});
  };
  while (true) {
    Result<hardware::SampleBlock> b = acq->Next(10s);
    if (!b.ok()) return b.status().WithContext("station " + a.station);
    if (channels.empty()) {
      if (select.empty()) {
        for (std::size_t c = 0; c < b->channels.size(); ++c) {
          channels.push_back(b->channels[c]);
          picks.push_back(c);
        }
      } else {
        for (const auto& [name, ch] : select) {
          const std::optional<std::size_t> c = b->FindChannel(ch);
          if (!c) {
            std::string have;
            for (const auto& x : b->channels) have += (have.empty() ? "" : ", ") + x.name;
            return InvalidArgumentError(fmt::format(
                "--select: station {} has no channel '{}' (it has: {})", a.station, ch, have));
          }
          channels.push_back({name, b->channels[*c].unit});
          picks.push_back(*c);
        }
      }
      cols.resize(picks.size());
      t_begin = b->t0_s;  // the pre-command window starts here
    }
    const std::size_t settled_col = b->FindChannel("table.settled").value_or(0);
    for (std::size_t i = 0; i < b->n_samples; ++i) {
      const double ti = b->t0_s + static_cast<double>(i) * b->dt_s;
      if (!commanded && ti >= t_begin + a.pre_s) {
        GYROCAL_RETURN_IF_ERROR(command());
        commanded = true;
        // Blocks already in flight were sampled before the command took effect: the
        // station time of the acknowledgement separates them from the new motion.
        GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus ack, table->ReadStatus());
        t_command = ack.time_s;
        if (!a.wait_settled) {
          recording = true;
          remaining = std::llround(a.duration_s / b->dt_s);
        }
        // Samples already in flight precede the command; the window keeps them (pre).
      }
      if (!recording && commanded && a.wait_settled) {
        // The command clears "settled": a settled sample after it is the new steady state.
        // (A sample stamped at the command's own time is the state before it; half a
        // period absorbs the rounding between the block's t0 + i·dt and the clock.)
        if (ti > t_command + 0.5 * b->dt_s && b->data[i * b->channels.size() + settled_col] == 1) {
          recording = true;
          t.clear();
          for (auto& c : cols) c.clear();
          remaining = std::llround(a.duration_s / b->dt_s);
        }
      }
      if (!recording && !a.wait_settled && commands == 0) {
        recording = true;
        remaining = std::llround(a.duration_s / b->dt_s);
      }
      if (recording && remaining-- <= 0) break;
      t.push_back(ti);
      for (std::size_t k = 0; k < picks.size(); ++k) {
        cols[k].push_back(b->data[i * b->channels.size() + picks[k]]);
      }
    }
    if (recording && remaining <= 0) break;
  }
  if (commands > 0) static_cast<void>(table->Stop());
  std::vector<std::string> names = {"t"};
  for (const auto& c : channels) names.push_back(c.name);
  std::vector<std::span<const double>> spans = {t};
  for (const auto& c : cols) spans.emplace_back(c);
  Status s;
  if (EndsWith(a.output, ".csv")) {
    s = io::WriteCsv(a.output, names, spans);
  } else {
    std::vector<double> m(t.size() * names.size());
    for (std::size_t r = 0; r < t.size(); ++r) {
      for (std::size_t c = 0; c < spans.size(); ++c) m[r * spans.size() + c] = spans[c][r];
    }
    s = io::WriteNpy(a.output, m, t.size(), spans.size());
  }
  GYROCAL_RETURN_IF_ERROR(s);
  std::fprintf(stderr, "recorded %zu samples (%.3f s of station time) of %zu channels to %s\n",
               t.size(), t.empty() ? 0.0 : t.back() - t.front(), channels.size(), a.output.c_str());
  for (const auto& c : channels) spdlog::info("record: column {} [{}]", c.name, c.unit);
  return Status();
}

}  // namespace

int RunRecord(const GlobalArgs&, const RecordArgs& a) { return ExitCode(Run(a)); }

}  // namespace gyrocal::cli
