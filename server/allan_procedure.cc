// allan_variance: one static record of the given duration with the table at rest, then the
// Allan analysis (docs/methods.md §1–§4).
#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "gyrocal/analysis/allan.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/common/check.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/v1/jobs.pb.h"
#include "metric_values.h"
#include "procedure_params.h"

namespace gyrocal::server {

namespace {

constexpr std::string_view kType = "allan_variance";

// IEEE 952 terms → docs/api.md metric keys, in NoiseTerm order.
constexpr const char* kMetricKeys[] = {"allan.quantization_deg", "allan.arw_deg_per_sqrt_h",
                                       "allan.bias_instability_dph", "allan.rrw_dph_per_sqrt_h",
                                       "allan.rate_ramp_dph2"};

// The decimation factor k = station rate / requested rate when that is a whole number
// (1 when no rate is requested); FAILED_PRECONDITION otherwise.
Result<std::size_t> DecimationFactor(double station_hz, double requested_hz) {
  if (requested_hz <= 0) return std::size_t{1};
  const double k = station_hz / requested_hz;
  const double kr = std::round(k);
  if (kr < 1 || std::abs(k - kr) > 1e-9 * kr) {
    return FailedPreconditionError(fmt::format(
        "allan_variance: sample_rate_hz {:g} is not the station's {:g} Hz divided by a whole "
        "number (e.g. {:g}, {:g}, {:g} Hz)",
        requested_hz, station_hz, station_hz, station_hz / 2, station_hz / 10));
  }
  return static_cast<std::size_t>(kr);
}

class AllanVarianceProcedure final : public Procedure {
 public:
  AllanVarianceProcedure(double duration_s, analysis::TauSpec taus, std::string channel,
                         double sample_rate_hz, std::int64_t max_record_samples)
      : duration_s_(duration_s),
        taus_(std::move(taus)),
        channel_(std::move(channel)),
        sample_rate_hz_(sample_rate_hz),
        max_record_samples_(static_cast<std::size_t>(max_record_samples)) {
    plan_.push_back({fmt::format("static record, {:g} s", duration_s), duration_s + 2, duration_s});
  }
  std::string_view type() const override { return kType; }
  const std::vector<StepPlan>& steps() const override { return plan_; }

  Result<StepData> RunStep(int index, ProcedureContext& ctx) override {
    if (sample_rate_hz_ > 0) {
      // Check the requested rate against the stream before recording, not after. This read
      // comes before AcquireWindow drops the backlog, so it drops it itself: after an idle
      // spell the reader's history has overflowed, which is no loss of this record's data
      // (Acquisition::DiscardBacklog), but the first block read would report it as one.
      ctx.acquisition().DiscardBacklog();
      GYROCAL_ASSIGN_OR_RETURN(hardware::SampleBlock b,
                               ctx.acquisition().Next(std::chrono::milliseconds(5000)));
      GYROCAL_RETURN_IF_ERROR(DecimationFactor(1.0 / b.dt_s, sample_rate_hz_).status());
    }
    hardware::WindowRequest req;
    req.duration_s = duration_s_;
    req.channels = {"dut." + channel_};
    req.max_record_samples = max_record_samples_;
    // Stop brings the table to rest; the window starts once it reports settled. Hours of
    // samples: they stream to the step's blob, never into memory.
    return RunCommandedStep(
        ctx, index, plan_[0].description, std::move(req), [&] { return ctx.table().Stop(); },
        {{"duration_s", duration_s_}},
        /*stream=*/true);
  }

  Result<ProcedureOutput> Analyze(const std::vector<StepData>& steps) const override {
    if (steps.size() != 1) return InvalidArgumentError("allan_variance has one step");
    const hardware::Window& w = steps[0].window;
    GYROCAL_ASSIGN_OR_RETURN(std::size_t c, w.Find("dut." + channel_));
    if (w.channels[c].unit != "deg/s") {
      return FailedPreconditionError(
          fmt::format("allan_variance needs a DUT channel in deg/s; dut.{} is in {}", channel_,
                      w.channels[c].unit));
    }
    const double station_hz = 1.0 / w.dt_s;
    GYROCAL_ASSIGN_OR_RETURN(const std::size_t k, DecimationFactor(station_hz, sample_rate_hz_));
    analysis::AllanOptions o;
    o.sample_rate_hz = station_hz / static_cast<double>(k);
    o.taus = taus_;
    // Decimation by k: means of consecutive, non-overlapping groups of k samples (the record
    // an instrument sampling at station rate / k with a k-sample averaging filter gives).
    std::vector<double> means;
    const SampleView raw = w.column(c);
    if (k > 1) {
      means.reserve(raw.size() / k);
      for (std::size_t i = 0; i + k <= raw.size(); i += k) {
        double s = 0;
        for (std::size_t j = 0; j < k; ++j) s += raw[i + j];
        means.push_back(s / static_cast<double>(k));
      }
    }
    const SampleView x = k > 1 ? SampleView(means.data(), means.size()) : raw;
    GYROCAL_ASSIGN_OR_RETURN(analysis::AllanResult r, analysis::AnalyzeAllan(x, o));
    ProcedureOutput out;
    out.analysis = analysis::AllanResultToJson(r);
    out.analysis["decimation"] = {{"station_rate_hz", station_hz},
                                  {"factor", k},
                                  {"sample_rate_hz", o.sample_rate_hz},
                                  {"method", "means of non-overlapping groups of factor samples"}};
    // Every term the fit determines, resolved or not: selecting the significant ones would
    // bias what is reported (docs/methods.md §4, "What is reported"); each with the dof of its
    // uncertainty (the fit's when scaled by the reduced χ², else infinite) and k(dof).
    for (std::size_t i = 0; i < r.noise.size() && i < 5; ++i) {
      const analysis::NoiseTermReport& t = r.noise[i];
      if (std::isfinite(t.estimate)) {
        out.metrics.push_back(
            MetricWithDof(kMetricKeys[i], t.estimate, t.unit, t.estimate_uncertainty,
                          t.dof > 0 ? t.dof : std::numeric_limits<double>::infinity()));
      }
    }
    return out;
  }

 private:
  double duration_s_;
  analysis::TauSpec taus_;
  std::string channel_;
  double sample_rate_hz_;  // 0: the station's rate
  std::size_t max_record_samples_;
  std::vector<StepPlan> plan_;
};

}  // namespace

Result<std::unique_ptr<Procedure>> MakeAllanVariance(const nlohmann::json& p,
                                                     const StationContext& st) {
  GYROCAL_RETURN_IF_ERROR(
      params::OnlyKeys(p, kType, {"duration_s", "taus", "channel", "sample_rate_hz"}));
  if (st.capabilities.axes.empty()) {
    return FailedPreconditionError(fmt::format("station {} has no table axis", st.station_id));
  }
  GYROCAL_ASSIGN_OR_RETURN(double duration,
                           params::Number(p, kType, "duration_s", std::nan(""), 1, 7 * 86400.0));
  if (std::isnan(duration)) return InvalidArgumentError("allan_variance: duration_s is required");
  GYROCAL_ASSIGN_OR_RETURN(std::string taus_text, params::String(p, kType, "taus", "octave"));
  Result<analysis::TauSpec> taus = analysis::TauSpec::Parse(taus_text);
  if (!taus.ok()) return taus.status().WithContext("allan_variance: taus");
  GYROCAL_ASSIGN_OR_RETURN(std::string channel, params::String(p, kType, "channel", "out"));
  GYROCAL_ASSIGN_OR_RETURN(double rate, params::Number(p, kType, "sample_rate_hz", 0, 0, 1e7));
  if (st.sample_rate_hz > 0) {
    // The station's rate is known (docs/server.md "Startup"): a rate that does not divide it
    // is a bad request now, not a failure when the job runs.
    Result<std::size_t> k = DecimationFactor(st.sample_rate_hz, rate);
    if (!k.ok()) return InvalidArgumentError(k.status().message());
  }
  return std::unique_ptr<Procedure>(
      new AllanVarianceProcedure(duration, *taus, channel, rate, st.limits.max_record_samples));
}

PlannedSteps AllanVarianceSteps(const google::protobuf::Message& params) {
  GYROCAL_CHECK(google::protobuf::DynamicCastToGenerated<v1::AllanVarianceParams>(&params),
                "allan_variance: not an AllanVarianceParams message");
  return {1, "one record"};
}

}  // namespace gyrocal::server
