// A DUT's channel noise: checks, units, and where a job finds it (noise_models.h).
#include "gyrocal/server/noise_models.h"

#include <fmt/format.h>

#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "gyrocal/server/spec_limits.h"

namespace gyrocal::server {

namespace {

enum class Quantity { kRate, kAcceleration };

// A unit and its factor to the fit's unit (noise_models.h FitNoise).
struct UnitFactor {
  std::string_view unit;
  double factor;
};

// The accepted units of each term, spelt as stored (docs/api.md "Noise model").
// Rate, to deg/h: 1 deg/√h = (1/60) deg/√s = 60 (deg/h)·√s; 1 deg/h/√h = (1/60) (deg/h)/√s.
// Acceleration, to m/s²: 1 m/s/√h = (1/60) m/s²·√s; 1 m/s²/√Hz = 1 m/s²·√s.
struct TermUnits {
  std::vector<UnitFactor> white, bias_instability, rate_random_walk;
};
const TermUnits& UnitsOf(Quantity q) {
  static const TermUnits kRate{
      {{"deg/sqrt(h)", 60}, {"deg/s/sqrt(Hz)", 3600}, {"deg/h/sqrt(Hz)", 1}},
      {{"deg/h", 1}, {"deg/s", 3600}},
      {{"deg/h/sqrt(h)", 1.0 / 60}, {"deg/s/sqrt(s)", 3600}}};
  static const TermUnits kAcceleration{{{"m/s/sqrt(h)", 1.0 / 60}, {"m/s^2/sqrt(Hz)", 1}},
                                       {{"m/s^2", 1}},
                                       {{"m/s^2/sqrt(h)", 1.0 / 60}, {"m/s^2/sqrt(s)", 1}}};
  return q == Quantity::kRate ? kRate : kAcceleration;
}

std::optional<Quantity> QuantityOf(std::string_view channel_unit) {
  const std::string u = NormalizeUnit(channel_unit);
  if (u == "deg/s" || u == "deg/h") return Quantity::kRate;
  if (u == "m/s^2") return Quantity::kAcceleration;
  return std::nullopt;
}

std::string List(const std::vector<UnitFactor>& units) {
  std::string s;
  for (const UnitFactor& u : units) s += (s.empty() ? "" : ", ") + std::string(u.unit);
  return s;
}

// The factor of `unit` among `units` (its spelling in that list into *stored), or
// INVALID_ARGUMENT naming `field` and the accepted units.
Result<double> Factor(const std::string& unit, const std::vector<UnitFactor>& units,
                      const std::string& field, std::string* stored = nullptr) {
  const std::string n = NormalizeUnit(unit);
  for (const UnitFactor& u : units) {
    if (NormalizeUnit(u.unit) == n) {
      if (stored) *stored = std::string(u.unit);
      return u.factor;
    }
  }
  return InvalidArgumentError(
      fmt::format("{}.unit: '{}' is not one of {}", field, unit, List(units)));
}

// The allan_variance job's metrics that make a noise model (docs/api.md "Metric keys").
constexpr std::string_view kAllanType = "allan_variance";
constexpr std::string_view kArwKey = "allan.arw_deg_per_sqrt_h";
constexpr std::string_view kBiasInstabilityKey = "allan.bias_instability_dph";
constexpr std::string_view kRrwKey = "allan.rrw_dph_per_sqrt_h";

}  // namespace

Result<std::vector<storage::ChannelNoise>> CheckNoiseModel(
    std::vector<storage::ChannelNoise> noise, const std::vector<storage::DutChannel>& channels,
    std::string_view where) {
  for (std::size_t i = 0; i < noise.size(); ++i) {
    storage::ChannelNoise& n = noise[i];
    const std::string field = fmt::format("{}[{}]", where, i);
    const storage::DutChannel* ch = nullptr;
    for (const storage::DutChannel& c : channels) {
      if (c.name == n.channel) ch = &c;
    }
    if (ch == nullptr) {
      return InvalidArgumentError(
          fmt::format("{}.channel: '{}' is not a channel of the model", field, n.channel));
    }
    const std::optional<Quantity> q = QuantityOf(ch->unit);
    if (!q) {
      return InvalidArgumentError(fmt::format(
          "{}.channel: '{}' is in {}; a noise model needs a rate (deg/s, deg/h) or acceleration "
          "(m/s^2) channel",
          field, n.channel, ch->unit));
    }
    const TermUnits& units = UnitsOf(*q);
    const std::tuple<double, std::string*, const std::vector<UnitFactor>*, const char*> terms[] = {
        {n.white, &n.white_unit, &units.white, "white"},
        {n.bias_instability, &n.bias_instability_unit, &units.bias_instability, "bias_instability"},
        {n.rate_random_walk, &n.rate_random_walk_unit, &units.rate_random_walk,
         "rate_random_walk"}};
    for (const auto& [value, unit, accepted, name] : terms) {
      if (value == 0 && unit->empty()) continue;  // not stated
      std::string stored;
      GYROCAL_RETURN_IF_ERROR(Factor(*unit, *accepted, field + "." + name, &stored).status());
      *unit = stored;
    }
  }
  return noise;
}

Result<FitNoise> NoiseInFitUnits(const storage::ChannelNoise& n, std::string_view channel_unit) {
  const std::optional<Quantity> q = QuantityOf(channel_unit);
  if (!q) {
    return InvalidArgumentError(
        fmt::format("channel {} is in {}, not a rate (deg/s, deg/h) or acceleration (m/s^2)",
                    n.channel, channel_unit));
  }
  const TermUnits& units = UnitsOf(*q);
  FitNoise out;
  out.correlation_time_s = n.correlation_time_s;
  const std::tuple<double, const std::string*, const std::vector<UnitFactor>*, double*, const char*>
      terms[] = {{n.white, &n.white_unit, &units.white, &out.white, "white"},
                 {n.bias_instability, &n.bias_instability_unit, &units.bias_instability,
                  &out.bias_instability, "bias_instability"},
                 {n.rate_random_walk, &n.rate_random_walk_unit, &units.rate_random_walk,
                  &out.rate_random_walk, "rate_random_walk"}};
  for (const auto& [value, unit, accepted, to, name] : terms) {
    if (value == 0) continue;
    GYROCAL_ASSIGN_OR_RETURN(const double f, Factor(*unit, *accepted, n.channel + "." + name));
    *to = value * f;
  }
  return out;
}

Result<std::vector<ResolvedNoise>> ResolveDutNoise(storage::Store& store, const storage::Dut& dut,
                                                   const storage::DutModel& model) {
  // The newest Allan noise terms per channel: results come in ascending id, so a later one
  // replaces an earlier one.
  std::map<std::string, ResolvedNoise> allan;
  storage::ResultFilter f;
  f.dut_id = dut.id;
  f.job_type = std::string(kAllanType);
  f.limit = 1000;
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::StoredResult> page, store.ListResults(f));
    for (const storage::StoredResult& r : page) {
      if (r.r.job_id == 0) continue;  // a correction without a job: its channel is unknown
      GYROCAL_ASSIGN_OR_RETURN(storage::Job job, store.GetJob(r.r.job_id));
      const nlohmann::json p = nlohmann::json::parse(job.parameters_json, nullptr, false);
      // The procedure's default channel (allan_procedure.cc) when the parameters name none.
      const std::string channel =
          p.is_object() && p.contains("channel") && p.at("channel").is_string()
              ? p.at("channel").get<std::string>()
              : "out";
      storage::ChannelNoise n;
      n.channel = channel;
      bool any = false;
      for (const storage::Metric& m : r.r.metrics) {
        if (m.metric == kArwKey) {
          n.white = m.value;
          n.white_unit = m.unit;
        } else if (m.metric == kBiasInstabilityKey) {
          n.bias_instability = m.value;  // a flicker floor: correlation_time_s 0
          n.bias_instability_unit = m.unit;
        } else if (m.metric == kRrwKey) {
          n.rate_random_walk = m.value;
          n.rate_random_walk_unit = m.unit;
        } else {
          continue;
        }
        any = true;
      }
      if (!any) continue;
      allan[channel] = {n, fmt::format("Allan result {} (job {})", r.id, r.r.job_id)};
    }
    if (page.size() < static_cast<std::size_t>(f.limit)) break;
    f.after_id = page.back().id;
  }
  std::vector<ResolvedNoise> out;
  for (const storage::ChannelNoise& n : model.noise_model) {
    out.push_back({n, "DUT model " + model.name});
    allan.erase(n.channel);  // the model's own statement comes first
  }
  for (auto& [channel, found] : allan) out.push_back(std::move(found));
  return out;
}

}  // namespace gyrocal::server
