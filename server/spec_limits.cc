// Spec limits against the registry's metrics (spec_limits.h).
#include "gyrocal/server/spec_limits.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <regex>

#include "gyrocal/server/job_types.h"

namespace gyrocal::server {
namespace {

void ReplaceAll(std::string& s, std::string_view from, std::string_view to) {
  for (std::size_t i = s.find(from); i != std::string::npos; i = s.find(from, i + to.size())) {
    s.replace(i, from.size(), to);
  }
}

// "a|b|c" → {"a", "b", "c"}.
std::vector<std::string_view> Alternatives(std::string_view units) {
  std::vector<std::string_view> out;
  while (true) {
    const std::size_t bar = units.find('|');
    out.push_back(units.substr(0, bar));
    if (bar == std::string_view::npos) return out;
    units.remove_prefix(bar + 1);
  }
}

}  // namespace

std::string NormalizeUnit(std::string_view unit) {
  std::string s;
  for (char c : unit) {
    if (c != ' ' && c != '\t') s += c;
  }
  ReplaceAll(s, "\u00b0", "deg");   // °
  ReplaceAll(s, "\u00b2", "^2");    // ²
  ReplaceAll(s, "\u221a", "sqrt");  // √
  // Whole words only: letters on neither side.
  static const std::vector<std::pair<std::regex, std::string>> kWords = [] {
    std::vector<std::pair<std::regex, std::string>> w;
    const auto word = [](const char* x) {
      return std::regex(std::string("(^|[^A-Za-z])") + x + "(?![A-Za-z])");
    };
    w.emplace_back(word("(degrees|degree)"), "$1deg");
    w.emplace_back(word("(hours|hour|hr)"), "$1h");
    w.emplace_back(word("(seconds|second|sec)"), "$1s");
    w.emplace_back(word("dph"), "$1deg/h");
    w.emplace_back(word("(HZ|hz)"), "$1Hz");
    w.emplace_back(word("PPM"), "$1ppm");
    // rt-h, rt(h), rth, sqrt-h, sqrth, sqrt(h) → sqrt(h)
    w.emplace_back(word("(sqrt|rt)(-h|\\(h\\)|h)"), "$1sqrt(h)");
    // s2, h2 as a power after a slash: m/s2 → m/s^2
    w.emplace_back(std::regex("/(s|h)2(?![0-9])"), "/$1^2");
    return w;
  }();
  for (const auto& [re, to] : kWords) s = std::regex_replace(s, re, to);
  return s;
}

std::vector<std::string> MetricUnits(std::string_view key,
                                     const std::vector<std::string>& channel_units) {
  std::vector<std::string> out;
  for (const JobTypeInfo& t : JobTypes()) {
    for (std::size_t i = 0; i < t.metric_keys.size() && i < t.metric_units.size(); ++i) {
      if (!MetricKeyMatches(t.metric_keys[i], key)) continue;
      for (std::string_view alt : Alternatives(t.metric_units[i])) {
        std::vector<std::string> expanded;
        if (alt.find("{U}") == std::string_view::npos) {
          expanded.emplace_back(alt);
        } else {
          for (const std::string& u : channel_units) {
            std::string x(alt);
            ReplaceAll(x, "{U}", u);
            expanded.push_back(std::move(x));
          }
        }
        for (std::string& x : expanded) {
          if (std::find(out.begin(), out.end(), x) == out.end()) out.push_back(std::move(x));
        }
      }
    }
  }
  return out;
}

Result<storage::SpecLimit> CheckSpecLimit(storage::SpecLimit limit,
                                          const std::vector<std::string>& channel_units,
                                          std::string_view where) {
  const std::vector<std::string> units = MetricUnits(limit.metric, channel_units);
  if (units.empty()) {
    std::vector<std::string_view> keys;
    for (const JobTypeInfo& t : JobTypes()) {
      keys.insert(keys.end(), t.metric_keys.begin(), t.metric_keys.end());
    }
    return InvalidArgumentError(
        fmt::format("{}.metric: '{}' is not a metric any job type reports; the metric keys are: {} "
                    "(docs/api.md \"Metric keys\")",
                    where, limit.metric, fmt::join(keys, ", ")));
  }
  if (limit.rule == storage::DecisionRule::kGuardBand) {
    if (limit.guard_band_multiple == 0) limit.guard_band_multiple = 1;  // w = U by default
    if (!(std::isfinite(limit.guard_band_multiple) && limit.guard_band_multiple > 0)) {
      return InvalidArgumentError(
          fmt::format("{}.guard_band_multiple: must be a finite number > 0 (0: 1), got {}", where,
                      limit.guard_band_multiple));
    }
  } else if (limit.guard_band_multiple != 0) {
    return InvalidArgumentError(fmt::format(
        "{}.guard_band_multiple: {} needs decision_rule guard_band (simple acceptance uses no "
        "guard band)",
        where, limit.guard_band_multiple));
  }
  const std::string want = NormalizeUnit(limit.unit);
  for (const std::string& u : units) {
    if (!want.empty() && NormalizeUnit(u) == want) {
      limit.unit = u;
      return limit;
    }
  }
  return InvalidArgumentError(fmt::format(
      "{}.unit: {} is reported in {}{}; a limit in {} cannot be checked against it", where,
      limit.metric, fmt::join(units, " or "),
      channel_units.empty()
          ? ""
          : fmt::format(" for this model's channels ({})", fmt::join(channel_units, ", ")),
      limit.unit.empty() ? "no unit" : "'" + limit.unit + "'"));
}

}  // namespace gyrocal::server
