// gyrocal synth: records from the simulated lab's gyro models (hardware/sim), with their
// true parameters, so that the offline analyses can be tried and checked end to end.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string_view>

#include "cli/commands.h"
#include "cli/version.h"
#include "gyrocal/common/huge_buffer.h"
#include "gyrocal/io/writers.h"
#include "gyrocal/sim/gyro_model.h"
#include "gyrocal/sim/presets.h"

namespace gyrocal::cli {

namespace {

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

Result<sim::GyroErrorParams> PresetAt(const std::string& name, double rate_hz) {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) {
    return InvalidArgumentError(fmt::format("--rate must be > 0 Hz, got {}", rate_hz));
  }
  GYROCAL_ASSIGN_OR_RETURN(sim::GyroErrorParams p, sim::GyroPreset(name));
  p.sample_rate_hz = rate_hz;
  // The bias-instability band cannot start below two sample periods.
  p.bias_instability_tau_min_s = std::max(p.bias_instability_tau_min_s, 2.0 / rate_hz);
  p.bias_instability_tau_max_s =
      std::max(p.bias_instability_tau_max_s, 10.0 * p.bias_instability_tau_min_s);
  GYROCAL_RETURN_IF_ERROR(p.Validate());
  return p;
}

nlohmann::json TruthJson(const char* kind, const std::string& preset, std::uint64_t seed,
                         const sim::RateSensor& model) {
  nlohmann::json params = nlohmann::json::object();
  for (const sim::TruthEntry& e : model.Truth()) {
    params[e.key] = {{"value", e.value}, {"unit", e.unit}};
  }
  return {{"kind", kind},
          {"preset", preset},
          {"seed", seed},
          {"sample_rate_hz", model.sample_rate_hz()},
          {"output_unit", model.output_unit()},
          {"parameters", params},
          {"software", {{"name", "gyrocal"}, {"version", kVersion}}}};
}

Status WriteColumns(const std::string& path, const std::vector<std::string>& names,
                    const std::vector<std::span<const double>>& cols) {
  if (EndsWith(path, ".npy")) {
    if (cols.size() == 1) return io::WriteNpy(path, cols[0]);
    std::vector<double> m(cols[0].size() * cols.size());
    for (std::size_t r = 0; r < cols[0].size(); ++r) {
      for (std::size_t c = 0; c < cols.size(); ++c) m[r * cols.size() + c] = cols[c][r];
    }
    return io::WriteNpy(path, m, cols[0].size(), cols.size());
  }
  if (EndsWith(path, ".csv")) return io::WriteCsv(path, names, cols);
  return InvalidArgumentError(fmt::format("--output {}: use a .npy or .csv file name", path));
}

Result<std::vector<double>> ParseRates(std::string_view text) {
  std::vector<double> rates;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    std::string_view item = text.substr(0, comma);
    double v = 0;
    auto [p, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc() || p != item.data() + item.size() || !std::isfinite(v) ||
        v <= 0) {
      return InvalidArgumentError(fmt::format(
          "--rates: '{}' is not a rate > 0 deg/s (give magnitudes; both signs are applied)", item));
    }
    rates.push_back(v);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  if (rates.empty()) return InvalidArgumentError("--rates: no rates given");
  return rates;
}

Status SynthStatic(const SynthStaticArgs& a) {
  GYROCAL_ASSIGN_OR_RETURN(sim::GyroErrorParams p, PresetAt(a.preset, a.rate_hz));
  if (!(a.duration_s > 0) || !std::isfinite(a.duration_s)) {
    return InvalidArgumentError(fmt::format("--duration must be > 0 s, got {}", a.duration_s));
  }
  const auto n = static_cast<std::size_t>(std::llround(a.duration_s * a.rate_hz));
  if (n < 2) return InvalidArgumentError("--duration × --rate gives fewer than 2 samples");
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<sim::GyroModel> model,
                           sim::GyroModel::Create(p, a.seed));
  GYROCAL_ASSIGN_OR_RETURN(HugeBuffer<double> y, HugeBuffer<double>::Allocate(n));
  model->GenerateConstantRate(a.input_rate_dps, y.span());
  // The record is the rate in deg/s: output divided by the nominal scale factor, as a
  // lab does before an Allan analysis of an analog sensor.
  if (p.scale_factor != 1.0) {
    for (double& v : y) v /= p.scale_factor;
  }
  GYROCAL_RETURN_IF_ERROR(WriteColumns(a.output, {"rate_dps"}, {y.span()}));
  spdlog::info("synth static preset={} samples={} output={}", a.preset, n, a.output);
  if (!a.truth.empty()) {
    nlohmann::json t = TruthJson("synth_static", a.preset, a.seed, *model);
    t["duration_s"] = a.duration_s;
    t["input_rate_dps"] = a.input_rate_dps;
    t["record_unit"] = "deg/s";
    // The IEEE 952 terms the record was made with, in the units analyze allan reports.
    t["noise"] = {
        {"quantization", {{"value", p.angle_quantum_deg / std::sqrt(12.0)}, {"unit", "deg"}}},
        {"angle_random_walk", {{"value", p.arw_deg_per_sqrt_h}, {"unit", "deg/sqrt(h)"}}},
        {"bias_instability", {{"value", p.bias_instability_deg_per_h}, {"unit", "deg/h"}}},
        {"rate_random_walk", {{"value", p.rrw_deg_per_h_per_sqrt_h}, {"unit", "deg/h/sqrt(h)"}}},
        {"rate_ramp", {{"value", p.rate_ramp_deg_per_h2}, {"unit", "deg/h^2"}}}};
    GYROCAL_RETURN_IF_ERROR(io::WriteTextFile(a.truth, t.dump(2) + "\n"));
  }
  return Status();
}

Status SynthRate(const SynthRateArgs& a) {
  GYROCAL_ASSIGN_OR_RETURN(sim::GyroErrorParams p, PresetAt(a.preset, a.rate_hz));
  GYROCAL_ASSIGN_OR_RETURN(std::vector<double> mags, ParseRates(a.rates_dps));
  std::sort(mags.begin(), mags.end());
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<sim::GyroModel> model,
                           sim::GyroModel::Create(p, a.seed));
  std::vector<double> rates, outputs, truth_mean;
  // +r then −r back to back, so slow drift does not alias into the asymmetry.
  for (double r : mags) {
    for (double s : {r, -r}) {
      GYROCAL_ASSIGN_OR_RETURN(sim::DwellAverage d, model->AverageOverDwell(s, a.dwell_s));
      rates.push_back(s);
      outputs.push_back(d.mean_output);
      truth_mean.push_back(model->MeanOutput(s));
    }
  }
  GYROCAL_RETURN_IF_ERROR(WriteColumns(a.output, {"rate_dps", "output"}, {rates, outputs}));
  spdlog::info("synth rate preset={} steps={} output={}", a.preset, rates.size(), a.output);
  if (!a.truth.empty()) {
    nlohmann::json t = TruthJson("synth_rate", a.preset, a.seed, *model);
    t["dwell_s"] = a.dwell_s;
    nlohmann::json steps = nlohmann::json::array();
    for (std::size_t i = 0; i < rates.size(); ++i) {
      steps.push_back({{"rate_dps", rates[i]}, {"noise_free_output", truth_mean[i]}});
    }
    t["steps"] = steps;
    GYROCAL_RETURN_IF_ERROR(io::WriteTextFile(a.truth, t.dump(2) + "\n"));
  }
  return Status();
}

}  // namespace

int RunSynthStatic(const GlobalArgs&, const SynthStaticArgs& a) { return ExitCode(SynthStatic(a)); }

int RunSynthRate(const GlobalArgs&, const SynthRateArgs& a) { return ExitCode(SynthRate(a)); }

}  // namespace gyrocal::cli
