// rate_scale_factor: steps at ±each rate, each averaged over whole revolutions, then the
// rate-table analysis (docs/methods.md §5).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "gyrocal/analysis/rate_scale_factor.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/common/check.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/v1/jobs.pb.h"
#include "metric_values.h"
#include "procedure_params.h"

namespace gyrocal::server {

namespace {

constexpr std::string_view kType = "rate_scale_factor";

std::string RatesTimesDirections(std::uint64_t rates) {
  return fmt::format("{} rates × 2 directions", rates);
}

struct RateStepSpec {
  double rate_dps = 0;
  int revolutions = 0;
};

class RateScaleFactorProcedure final : public Procedure {
 public:
  RateScaleFactorProcedure(std::vector<RateStepSpec> specs, std::string channel, bool polynomial,
                           double max_accel, std::int64_t max_record_samples,
                           double reference_rel_u, std::string certificate)
      : specs_(std::move(specs)),
        channel_(std::move(channel)),
        polynomial_(polynomial),
        max_record_samples_(static_cast<std::size_t>(max_record_samples)),
        reference_rel_u_(reference_rel_u),
        certificate_(std::move(certificate)) {
    for (const RateStepSpec& s : specs_) {
      const double dwell = 360.0 * s.revolutions / std::abs(s.rate_dps);
      plan_.push_back(
          {fmt::format("hold {:+g} deg/s for {} revolution(s)", s.rate_dps, s.revolutions),
           dwell + 2 * std::abs(s.rate_dps) / max_accel + 1.0, dwell});
    }
  }
  std::string_view type() const override { return kType; }
  const std::vector<StepPlan>& steps() const override { return plan_; }

  Result<StepData> RunStep(int index, ProcedureContext& ctx) override {
    const RateStepSpec& s = specs_.at(static_cast<std::size_t>(index));
    hardware::WindowRequest req;
    // Whole revolutions: the Earth-rate components normal to the axis and the table's
    // once-per-rev errors average out (docs/methods.md §5).
    req.duration_s = 360.0 * s.revolutions / std::abs(s.rate_dps);
    req.channels = {"table.axis0.rate", "dut." + channel_};
    req.max_record_samples = max_record_samples_;
    return RunCommandedStep(ctx, index, plan_[static_cast<std::size_t>(index)].description,
                            std::move(req),
                            [&] {
                              return ctx.table().HoldRate({0, s.rate_dps, 0});
                            },
                            {{"rate_dps", s.rate_dps}, {"revolutions", s.revolutions}});
  }

  Result<ProcedureOutput> Analyze(const std::vector<StepData>& steps) const override {
    std::vector<analysis::RateStep> means;
    std::string unit_out;
    for (const StepData& d : steps) {
      GYROCAL_ASSIGN_OR_RETURN(std::size_t c, d.window.Find("dut." + channel_));
      const SampleView v = d.window.column(c);
      unit_out = d.window.channels[c].unit;
      double sum = 0, sum_d2 = 0;
      for (std::size_t i = 0; i < v.size(); ++i) {
        sum += v[i];
        if (i > 0) sum_d2 += (v[i] - v[i - 1]) * (v[i] - v[i - 1]);
      }
      // The noise of the step's mean (docs/methods.md §5): the sample σ from successive
      // differences, σ² = Σ(Δv)²/(2(N − 1)) — blind to the once-per-revolution Earth rate
      // and table errors that whole revolutions cancel in the mean — over √N.
      const auto n = static_cast<double>(v.size());
      analysis::RateStep step{d.meta.at("rate_dps").get<double>(), sum / n};
      if (v.size() >= 3) {
        step.standard_error = std::sqrt(sum_d2 / (2 * (n - 1)) / n);
        step.standard_error_dof = n - 1;
      }
      means.push_back(step);
    }
    analysis::RateScaleFactorOptions opt;
    opt.fit_polynomial = polynomial_;
    opt.reference_rate_rel_uncertainty = reference_rel_u_;
    opt.reference_name = certificate_.empty() ? "" : "certificate " + certificate_;
    GYROCAL_ASSIGN_OR_RETURN(analysis::RateScaleFactorResult r,
                             analysis::AnalyzeRateScaleFactor(means, opt));
    ProcedureOutput out;
    out.analysis = analysis::RateScaleFactorResultToJson(r);
    // The budgets' combined standard uncertainties with their ν_eff and k (the steps' noise
    // or the fit, and the reference standard, docs/methods.md §5, §10). Two steps without
    // stated noise leave the fit no residual dof: its part of K's and B's uncertainty, and so
    // theirs, is not evaluated.
    const bool step_noise = std::ranges::all_of(
        means, [](const analysis::RateStep& s) { return std::isfinite(s.standard_error); });
    const auto fitted = [&](MetricValue m) {
      if (r.dof <= 0 && !step_noise) m.standard_uncertainty = std::nan("");
      return m;
    };
    out.metrics.push_back(fitted(
        MetricFromBudget("rate.scale_factor", unit_out + "/(deg/s)", r.scale_factor_budget)));
    out.metrics.push_back(fitted(MetricFromBudget("rate.bias", unit_out, r.bias_budget)));
    // The nonlinearity: the noise in its largest residual; none with two steps (both
    // residuals are 0): not evaluated.
    out.metrics.push_back(MetricFromBudget("rate.nonlinearity_ppm", "ppm", r.nonlinearity_budget));
    if (r.asymmetry_ppm && r.asymmetry_budget) {
      // Without residual dof of the joint fit (and no stated noise) its budget is empty: not
      // evaluated.
      out.metrics.push_back(MetricFromBudget("rate.asymmetry_ppm", "ppm", *r.asymmetry_budget));
    }
    return out;
  }

 private:
  std::vector<RateStepSpec> specs_;
  std::string channel_;
  bool polynomial_;
  std::size_t max_record_samples_;
  double reference_rel_u_;  // the rate table's certificate, relative, k = 1
  std::string certificate_;
  std::vector<StepPlan> plan_;
};

}  // namespace

Result<std::unique_ptr<Procedure>> MakeRateScaleFactor(const nlohmann::json& p,
                                                       const StationContext& st) {
  GYROCAL_RETURN_IF_ERROR(params::OnlyKeys(
      p, kType, {"rates_dps", "min_revolutions", "min_dwell_s", "polynomial", "channel"}));
  if (!st.capabilities.Supports(hardware::kSupportsRate) || st.capabilities.axes.empty() ||
      !st.capabilities.axes[0].continuous) {
    return FailedPreconditionError(
        fmt::format("station {} cannot run {}: it needs a continuous axis with rate mode",
                    st.station_id, kType));
  }
  const hardware::AxisLimits& ax = st.capabilities.axes[0];
  if (p.contains("rates_dps") && p.at("rates_dps").is_array()) {
    const std::size_t n = p.at("rates_dps").size();
    GYROCAL_RETURN_IF_ERROR(CheckStepCount(kType, 2 * n, RatesTimesDirections(n), st.limits));
  }
  GYROCAL_ASSIGN_OR_RETURN(std::vector<double> rates,
                           params::Numbers(p, kType, "rates_dps", 0, ax.max_rate_dps));
  GYROCAL_ASSIGN_OR_RETURN(double min_revs,
                           params::Number(p, kType, "min_revolutions", 1, 1, 1000));
  GYROCAL_ASSIGN_OR_RETURN(double min_dwell, params::Number(p, kType, "min_dwell_s", 0, 0, 86400));
  GYROCAL_ASSIGN_OR_RETURN(bool poly, params::Bool(p, kType, "polynomial", false));
  GYROCAL_ASSIGN_OR_RETURN(std::string channel, params::String(p, kType, "channel", "out"));
  std::vector<RateStepSpec> specs;
  for (double r : rates) {
    // Enough whole revolutions for the minimum dwell; +r then −r so slow drift does not
    // alias into asymmetry (docs/methods.md §5).
    const int revs =
        static_cast<int>(std::max(std::ceil(min_revs), std::ceil(min_dwell * r / 360)));
    specs.push_back({r, revs});
    specs.push_back({-r, revs});
  }
  return std::unique_ptr<Procedure>(new RateScaleFactorProcedure(
      std::move(specs), channel, poly, ax.max_accel_dps2, st.limits.max_record_samples,
      st.reference_relative_uncertainty, st.certificate));
}

PlannedSteps RateScaleFactorSteps(const google::protobuf::Message& params) {
  const auto* p = google::protobuf::DynamicCastToGenerated<v1::RateScaleFactorParams>(&params);
  GYROCAL_CHECK(p != nullptr, "rate_scale_factor: not a RateScaleFactorParams message");
  const auto n = static_cast<std::uint64_t>(p->rates_dps_size());
  return {2 * n, RatesTimesDirections(n)};
}

}  // namespace gyrocal::server
