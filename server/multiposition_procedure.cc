// multiposition: the 8- or 16-position scheme of docs/methods.md §9.1 on a three-axis position
// table — one static dwell per position, the means of the IMU's six channels, then the
// multi-position fit with Earth rate and gravity as the references (docs/methods.md §9).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "gyrocal/analysis/multiposition.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/common/check.h"
#include "gyrocal/hardware/orientation.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/v1/jobs.pb.h"
#include "metric_values.h"
#include "procedure_params.h"

namespace gyrocal::server {

namespace {

constexpr std::string_view kType = "multiposition";
// The one chain the table angles are solved for (hardware/orientation.h): inner z,
// middle x, outer z, DUT mounted with its body axes along the inner axis frame.
const std::vector<hardware::Vec3> kChain = {{0, 0, 1}, {1, 0, 0}, {0, 0, 1}};
constexpr const char* kAxisLetter[] = {"x", "y", "z"};

struct PositionSpec {
  int position = 0;
  std::vector<double> angles_deg;  // per table axis, innermost first
};

class MultipositionProcedure final : public Procedure {
 public:
  MultipositionProcedure(analysis::MultipositionScheme scheme, std::vector<PositionSpec> specs,
                         double dwell_s, double settle_s, std::vector<std::string> channels,
                         const StationContext& st)
      : scheme_(scheme),
        specs_(std::move(specs)),
        dwell_s_(dwell_s),
        settle_s_(settle_s),
        channels_(std::move(channels)),
        station_(st) {
    for (const PositionSpec& s : specs_) {
      // A move of up to 180° per axis at the axis limits, then settle + dwell.
      double move_s = 0;
      for (const hardware::AxisLimits& a : st.capabilities.axes) {
        move_s = std::max(move_s, 180 / a.max_rate_dps + a.max_rate_dps / a.max_accel_dps2);
      }
      plan_.push_back({fmt::format("position {} ({}), dwell {:g} s", s.position,
                                   analysis::PositionDescription(s.position), dwell_s_),
                       move_s + settle_s_ + dwell_s_ + 1, settle_s_ + dwell_s_});
    }
  }
  std::string_view type() const override { return kType; }
  const std::vector<StepPlan>& steps() const override { return plan_; }

  Result<StepData> RunStep(int index, ProcedureContext& ctx) override {
    const PositionSpec& s = specs_.at(static_cast<std::size_t>(index));
    hardware::WindowRequest req;
    // The first settle_s after the table reports settled is recorded but not averaged
    // (Analyze drops it): the DUT's thermal and mechanical transients of the move.
    req.duration_s = settle_s_ + dwell_s_;
    for (const std::string& c : channels_) req.channels.push_back("dut." + c);
    req.max_record_samples = static_cast<std::size_t>(station_.limits.max_record_samples);
    return RunCommandedStep(
        ctx, index, plan_[static_cast<std::size_t>(index)].description, std::move(req),
        [&]() -> Status {
          for (int k = 0; k < 3; ++k) {
            GYROCAL_RETURN_IF_ERROR(
                ctx.table().MoveTo({k, s.angles_deg[static_cast<std::size_t>(k)], 0, 0}));
          }
          return Status();
        },
        {{"position", s.position},
         {"angles_deg", s.angles_deg},
         {"settle_s", settle_s_},
         {"dwell_s", dwell_s_}});
  }

  Result<ProcedureOutput> Analyze(const std::vector<StepData>& steps) const override {
    return AnalyzeWithDut(steps, {});
  }
  bool uses_dut_noise() const override { return true; }

  // The stop means, their averaging intervals (station time) and, for each channel with a
  // noise model (the DUT's, as the engine found it), the covariance of the means follows
  // it (docs/methods.md §9.5).
  Result<ProcedureOutput> AnalyzeWithDut(const std::vector<StepData>& steps,
                                         const DutContext& dut) const override {
    std::vector<analysis::PositionMeans> means;
    std::vector<std::string> units(6);  // of the six channels, as the stream gives them
    for (const StepData& d : steps) {
      analysis::PositionMeans m;
      m.position = d.meta.at("position").get<int>();
      const hardware::Window& w = d.window;
      const auto skip =
          static_cast<std::size_t>(std::llround(d.meta.at("settle_s").get<double>() / w.dt_s));
      if (skip >= w.rows) {
        return InvalidArgumentError(
            fmt::format("multiposition: position {} has no samples after settling", m.position));
      }
      m.start_s = w.t0_s + static_cast<double>(skip) * w.dt_s;
      m.duration_s = static_cast<double>(w.rows - skip) * w.dt_s;
      for (std::size_t j = 0; j < 6; ++j) {
        GYROCAL_ASSIGN_OR_RETURN(std::size_t c, w.Find("dut." + channels_[j]));
        const std::string& unit = w.channels[c].unit;
        units[j] = unit;
        double scale = 1;  // to m/s² (accelerometers) or deg/h (gyros)
        if (j < 3 && unit != "m/s^2") {
          return FailedPreconditionError(
              fmt::format("multiposition needs accelerometer channels in m/s^2; dut.{} is in {}",
                          channels_[j], unit));
        }
        if (j >= 3) {
          if (unit == "deg/s") {
            scale = 3600;
          } else if (unit != "deg/h") {
            return FailedPreconditionError(
                fmt::format("multiposition needs gyro channels in deg/s or deg/h; dut.{} is in {}",
                            channels_[j], unit));
          }
        }
        const SampleView v = w.column(c);
        double sum = 0;
        for (std::size_t i = skip; i < v.size(); ++i) sum += v[i];
        const double mean = scale * sum / static_cast<double>(v.size() - skip);
        (j < 3 ? m.f_mps2[j] : m.omega_dph[j - 3]) = mean;
      }
      means.push_back(m);
    }
    analysis::MultipositionOptions o;
    o.scheme = scheme_;
    o.latitude_deg = station_.latitude_deg;
    o.height_m = station_.height_m;
    o.heading_deg = station_.heading_deg;
    o.gravity_mps2 = station_.gravity_mps2;
    if (std::isfinite(station_.latitude_uncertainty_deg)) {
      o.latitude_uncertainty_deg = station_.latitude_uncertainty_deg;
    }
    if (std::isfinite(station_.heading_uncertainty_deg)) {
      o.heading_uncertainty_deg = station_.heading_uncertainty_deg;
    }
    std::vector<std::string> noise_warnings;
    for (std::size_t j = 0; j < 6; ++j) {
      for (const ResolvedNoise& rn : dut.noise) {
        if (rn.noise.channel != channels_[j]) continue;
        Result<FitNoise> f = NoiseInFitUnits(rn.noise, units[j]);
        if (!f.ok()) {
          // A noise model that does not fit the stream's channel is not used; the
          // independence warning then names the axis.
          noise_warnings.push_back(fmt::format("the noise model of dut.{} ({}) is not used: {}",
                                               channels_[j], rn.source, f.status().message()));
          continue;
        }
        analysis::StopNoiseModel& m = j < 3 ? o.accel_noise[j] : o.gyro_noise[j - 3];
        m = {f->white, f->bias_instability, f->correlation_time_s, f->rate_random_walk, rn.source};
      }
    }
    GYROCAL_ASSIGN_OR_RETURN(analysis::MultipositionResult r,
                             analysis::AnalyzeMultiposition(means, o));
    r.warnings.insert(r.warnings.end(), noise_warnings.begin(), noise_warnings.end());
    ProcedureOutput out;
    out.analysis = analysis::MultipositionResultToJson(r);
    // Every metric is its parameter's budget (fit — from the noise model or the residuals —,
    // gravity reference, table angle, latitude, heading: docs/methods.md §9.6): its combined
    // standard uncertainty, ν_eff and k.
    const auto metric = [&](std::string key, std::string unit, const std::string& parameter) {
      const analysis::UncertaintyBudget* b = r.FindBudget(parameter);
      GYROCAL_CHECK(b != nullptr, "multiposition: no budget for " + parameter);
      return MetricFromBudget(std::move(key), std::move(unit), *b);
    };
    for (std::size_t i = 0; i < 3; ++i) {
      out.metrics.push_back(metric("accel.bias_" + std::string(kAxisLetter[i]) + "_mps2", "m/s^2",
                                   fmt::format("accelerometer.bias_mps2[{}]", i)));
    }
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t j = 0; j < 3; ++j) {
        out.metrics.push_back(
            metric(fmt::format("accel.scale_misalignment_{}{}", kAxisLetter[i], kAxisLetter[j]),
                   "1", fmt::format("accelerometer.scale_misalignment[{}][{}]", i, j)));
      }
    }
    for (std::size_t i = 0; i < 3; ++i) {
      out.metrics.push_back(metric(fmt::format("accel.k2_{}_per_mps2", kAxisLetter[i]), "1/(m/s^2)",
                                   fmt::format("accelerometer.k2_per_mps2[{}]", i)));
    }
    for (std::size_t i = 0; i < 3; ++i) {
      out.metrics.push_back(metric(fmt::format("gyro.bias_{}_dph", kAxisLetter[i]), "deg/h",
                                   fmt::format("gyro.bias_dph[{}]", i)));
    }
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t j = 0; j < 3; ++j) {
        out.metrics.push_back(
            metric(fmt::format("gyro.g_sensitivity_{}{}_dph_per_g", kAxisLetter[i], kAxisLetter[j]),
                   "deg/h/g", fmt::format("gyro.g_sensitivity_dph_per_g[{}][{}]", i, j)));
      }
    }
    if (r.gyro.scale_misalignment_estimated) {
      for (std::size_t i = 0; i < 3; ++i) {
        for (std::size_t j = 0; j < 3; ++j) {
          out.metrics.push_back(
              metric(fmt::format("gyro.scale_misalignment_{}{}", kAxisLetter[i], kAxisLetter[j]),
                     "1", fmt::format("gyro.scale_misalignment[{}][{}]", i, j)));
        }
      }
    }
    return out;
  }

 private:
  analysis::MultipositionScheme scheme_;
  std::vector<PositionSpec> specs_;
  double dwell_s_, settle_s_;
  std::vector<std::string> channels_;
  StationContext station_;
  std::vector<StepPlan> plan_;
};

}  // namespace

Result<std::unique_ptr<Procedure>> MakeMultiposition(const nlohmann::json& p,
                                                     const StationContext& st) {
  GYROCAL_RETURN_IF_ERROR(
      params::OnlyKeys(p, kType, {"positions", "dwell_s", "settle_s", "channels"}));
  if (!st.capabilities.Supports(hardware::kSupportsPosition) || st.capabilities.axes.size() != 3) {
    return FailedPreconditionError(fmt::format(
        "station {} cannot run {}: it needs a three-axis position table (inner z, middle x, "
        "outer z)",
        st.station_id, kType));
  }
  for (const hardware::AxisLimits& a : st.capabilities.axes) {
    if (!(a.max_rate_dps > 0) || !(a.max_accel_dps2 > 0)) {
      return FailedPreconditionError(
          fmt::format("station {}: a table axis has no rate or acceleration limit", st.station_id));
    }
  }
  GYROCAL_ASSIGN_OR_RETURN(double n, params::Number(p, kType, "positions", 16, 8, 16));
  Result<analysis::MultipositionScheme> scheme =
      analysis::SchemeFromPositionCount(static_cast<int>(n));
  if (n != std::floor(n) || !scheme.ok()) {
    return InvalidArgumentError(fmt::format("{}: positions must be 8 or 16, got {}", kType, n));
  }
  const int n_positions = analysis::PositionCount(*scheme);
  GYROCAL_RETURN_IF_ERROR(
      CheckStepCount(kType, n_positions, fmt::format("{} positions", n_positions), st.limits));
  GYROCAL_ASSIGN_OR_RETURN(double dwell,
                           params::Number(p, kType, "dwell_s", std::nan(""), 1, 86400));
  if (std::isnan(dwell)) return InvalidArgumentError("multiposition: dwell_s is required");
  GYROCAL_ASSIGN_OR_RETURN(double settle, params::Number(p, kType, "settle_s", 0, 0, 86400));
  std::vector<std::string> channels = {"ax", "ay", "az", "gx", "gy", "gz"};
  if (p.contains("channels")) {
    const nlohmann::json& c = p.at("channels");
    if (!c.is_array() || c.size() != 6 ||
        !std::all_of(c.begin(), c.end(), [](const nlohmann::json& e) { return e.is_string(); })) {
      return InvalidArgumentError(
          "multiposition: channels must be 6 DUT channel names (accelerometers x, y, z, then "
          "gyros x, y, z)");
    }
    channels = c.get<std::vector<std::string>>();
  }
  std::vector<PositionSpec> specs;
  for (int pos = 1; pos <= n_positions; ++pos) {
    GYROCAL_ASSIGN_OR_RETURN(
        std::vector<double> angles,
        hardware::ZxzTableAngles(kChain, st.heading_deg,
                                 analysis::RotationEnuFromBody(pos, st.heading_deg)));
    for (std::size_t k = 0; k < 3; ++k) {
      const Status ok = hardware::CheckCommand(
          st.capabilities, hardware::MoveToCommand{static_cast<int>(k), angles[k], 0, 0});
      if (!ok.ok()) {
        return FailedPreconditionError(fmt::format("station {} cannot reach position {}: {}",
                                                   st.station_id, pos, ok.message()));
      }
    }
    specs.push_back({pos, std::move(angles)});
  }
  return std::unique_ptr<Procedure>(new MultipositionProcedure(*scheme, std::move(specs), dwell,
                                                               settle, std::move(channels), st));
}

PlannedSteps MultipositionSteps(const google::protobuf::Message& params) {
  const auto* p = google::protobuf::DynamicCastToGenerated<v1::MultipositionParams>(&params);
  GYROCAL_CHECK(p != nullptr, "multiposition: not a MultipositionParams message");
  // 8 or 16 (0: 16); another count is the procedure's to refuse.
  const std::uint64_t n = p->positions() == 8 ? 8 : 16;
  return {n, fmt::format("{} positions", n)};
}

}  // namespace gyrocal::server
