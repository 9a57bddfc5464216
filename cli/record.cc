// gyrocal record: drive one station over Modbus and record its DDS sample stream to a file
// (CSV with a header row, or .npy), for offline analysis with `gyrocal analyze`.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/hardware/window.h"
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
  if (!(a.connect_timeout_s >= 0 && a.connect_timeout_s <= 3600)) {
    return InvalidArgumentError("--connect-timeout must be 0 to 3600 s (wall seconds)");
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
  // A station started just before this command may not listen yet: retried until then.
  mo.connect_timeout = std::chrono::milliseconds(std::llround(1000 * a.connect_timeout_s));
  // One owner per table (docs/modbus-register-map.md §9): claimed for this run, released at
  // the end; a table another owner holds is refused, naming it (docs/simulator.md).
  mo.owner_id = hardware::RandomOwnerId();
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<hardware::ModbusTurntable> table,
                           hardware::ModbusTurntable::Connect(mo));
  spdlog::info("record: claimed the table at {} as owner {}", table->endpoint(),
               hardware::FormatOwnerId(mo.owner_id));
  GYROCAL_RETURN_IF_ERROR(
      acq->WaitForPublisher(std::max<std::chrono::milliseconds>(10s, mo.connect_timeout)));

  hardware::WindowRequest req;
  req.duration_s = a.duration_s;
  req.wait_settled = a.wait_settled;
  req.pre_s = a.pre_s;
  std::vector<std::string> renamed;
  for (const auto& [name, channel] : select) {
    req.channels.push_back(channel);
    renamed.push_back(name);
  }
  if (commands > 0) {
    req.command = [&]() -> Result<double> {
      Status s;
      if (a.move_deg) {
        s = table->MoveTo({a.axis, *a.move_deg, 0, 0});
      } else if (a.hold_rate_dps) {
        s = table->HoldRate({a.axis, *a.hold_rate_dps, 0});
      } else if (!a.sine.empty()) {
        GYROCAL_ASSIGN_OR_RETURN(auto fa, ParsePair(a.sine, "--sine"));
        s = table->Sine({a.axis, fa.first, fa.second});
      } else {
        GYROCAL_ASSIGN_OR_RETURN(auto pw, ParsePair(a.shock, "--shock"));
        s = table->Shock({a.axis, pw.first, pw.second});
      }
      GYROCAL_RETURN_IF_ERROR(s);
      // The acknowledgement's station time separates samples in flight from the new motion.
      GYROCAL_ASSIGN_OR_RETURN(const hardware::TableStatus ack, table->ReadStatus());
      return ack.command_started_s();
    };
  }
  Result<hardware::Window> w = hardware::AcquireWindow(*acq, req);
  if (commands > 0) static_cast<void>(table->Stop());
  if (!w.ok()) return w.status().WithContext("station " + a.station);
  std::vector<double> t(w->rows);
  for (std::size_t i = 0; i < w->rows; ++i) t[i] = w->t0_s + static_cast<double>(i) * w->dt_s;
  std::vector<hardware::ChannelInfo> channels = w->channels;
  for (std::size_t k = 0; k < renamed.size(); ++k) channels[k].name = renamed[k];
  std::vector<std::vector<double>> cols(channels.size());
  for (std::size_t k = 0; k < channels.size(); ++k) {
    const SampleView v = w->column(k);
    cols[k].resize(w->rows);
    for (std::size_t i = 0; i < w->rows; ++i) cols[k][i] = v[i];
  }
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
