// Procedures run step by step on a simulated station, as the job engine will run them.
#include "gyrocal/server/procedure.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <limits>

#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/sim/presets.h"
#include "server/test_rig.h"

namespace gyrocal::server {
namespace {

using testing::FindMetric;
using testing::RunAll;
using testing::SimContext;

constexpr double kInf = std::numeric_limits<double>::infinity();

// The rate table of testing::RateTableConfig with a gyro of `preset` at `rate_hz`; `dut` is
// the gyro's truth. `paced`: the station's clock moves only as its stream is read
// (testing::StartPacedRig), for records thousands of times faster than real time.
struct Rig : testing::SimRig {
  sim::GyroErrorParams dut;
};

Rig Start(const char* tag, const char* preset, double rate_hz, double speed, bool paced = false) {
  Rig r;
  r.dut = *sim::GyroPreset(preset);
  r.dut.sample_rate_hz = rate_hz;
  auto config = testing::RateTableConfig(testing::StationId(tag), rate_hz, speed);
  auto dut = sim::MakeSingleAxisGyroDut(r.dut, {}, 2, 17);
  static_cast<testing::SimRig&>(r) = paced
                                         ? testing::StartPacedRig(std::move(config), std::move(dut))
                                         : testing::StartRig(std::move(config), std::move(dut));
  return r;
}

TEST(ProcedureTest, RateScaleFactorRecoversTheGyrosPolynomialTerms) {
  Rig r = Start("proc_rate", "fog-analog", 200, 400);
  r.station.reference_relative_uncertainty = 5e-6;  // the rate table's certificate, k = 1
  r.station.certificate = "RT-CERT-1";
  auto p = MakeProcedure(
      "rate_scale_factor",
      {{"rates_dps", {10, 20, 50, 100, 200, 450}}, {"min_dwell_s", 36}, {"polynomial", true}},
      r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  ASSERT_EQ((*p)->steps().size(), 12u);  // ± each rate
  SimContext ctx(*r.table, *r.acq);
  Result<ProcedureOutput> out = RunAll(**p, ctx);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(ctx.activities.size(), 12u);
  const MetricValue* k = FindMetric(*out, "rate.scale_factor");
  ASSERT_NE(k, nullptr);
  EXPECT_EQ(k->unit, "mV/(deg/s)");
  // The reported uncertainty is the budget's: never below the certificate's relative 5e-6.
  EXPECT_GE(k->standard_uncertainty / std::abs(k->value), 5e-6);
  const auto& budget = out->analysis.at("uncertainty").at("scale_factor");
  EXPECT_EQ(budget.at("components").size(), 2u);
  EXPECT_EQ(budget.at("components")[1].at("name"),
            "reference standard (rate, certificate RT-CERT-1)");
  EXPECT_DOUBLE_EQ(budget.at("combined_standard_uncertainty").get<double>(),
                   k->standard_uncertainty);
  // The polynomial model's k1 is the gyro's own K(1 + ε₀) (see
  // tests/sim_lab_integration_test.cc for the derivation of the 5σ bound).
  const auto& terms = out->analysis.at("polynomial").at("terms");
  double k1 = 0, u1 = 0;
  for (const auto& t : terms) {
    if (t.at("name") == "k1") {
      k1 = t.at("value").get<double>();
      u1 = t.at("uncertainty").get<double>();
    }
  }
  EXPECT_NEAR(k1, r.dut.scale_factor * (1 + r.dut.scale_factor_error_ppm * 1e-6), 5 * u1);
  // K's dof and k are its budget's: ν_eff of the steps' noise (N − 1 per step) and the certificate
  // (type B), and the 95 % factor k(ν_eff), above the normal 1.96 (docs/methods.md §10).
  EXPECT_DOUBLE_EQ(budget.at("effective_dof").get<double>(), k->dof);
  EXPECT_GE(k->dof, 10);
  EXPECT_EQ(budget.at("coverage_factor").get<double>(), k->coverage_factor);
  EXPECT_EQ(k->coverage_factor, analysis::CoverageFactor(k->dof));
  EXPECT_GT(k->coverage_factor, analysis::CoverageFactor(kInf));
  // The nonlinearity's uncertainty: the steps' noise in its largest residual (methods.md §5),
  // its budget's.
  const MetricValue* nl = FindMetric(*out, "rate.nonlinearity_ppm");
  ASSERT_NE(nl, nullptr);
  EXPECT_DOUBLE_EQ(
      out->analysis.at("uncertainty").at("nonlinearity_ppm").at("combined_standard_uncertainty"),
      nl->standard_uncertainty);
  EXPECT_GT(nl->standard_uncertainty, 0);
  // The asymmetry's uncertainty is the steps' noise propagated through the joint fit
  // (docs/methods.md §5): its dof are the steps' (thousands of samples each, N − 1 per step,
  // by Welch–Satterthwaite), not the fit's 12 − 3 = 9, and k that of its budget's ν_eff.
  const MetricValue* a = FindMetric(*out, "rate.asymmetry_ppm");
  ASSERT_NE(a, nullptr);
  const auto& a_budget = out->analysis.at("uncertainty").at("asymmetry_ppm");
  EXPECT_DOUBLE_EQ(a_budget.at("effective_dof").get<double>(), a->dof);
  EXPECT_GT(a->dof, 1000);
  EXPECT_EQ(a->coverage_factor, analysis::CoverageFactor(a->dof));
  EXPECT_GT(a->standard_uncertainty, 0);
}

// Two steps leave the fit no residual dof, but each states the noise of its mean: K's and B's
// uncertainties are that noise propagated and the certificate (docs/methods.md §5); the
// nonlinearity of two steps is 0 whatever the noise (the line passes through both), its
// uncertainty not evaluated.
TEST(ProcedureTest, RateScaleFactorWithTwoStepsEvaluatesTheStepNoise) {
  Rig r = Start("proc_rate2", "fog-analog", 200, 400);
  r.station.reference_relative_uncertainty = 5e-6;
  auto p = MakeProcedure("rate_scale_factor", {{"rates_dps", {100}}}, r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  SimContext ctx(*r.table, *r.acq);
  Result<ProcedureOutput> out = RunAll(**p, ctx);
  ASSERT_TRUE(out.ok()) << out.status();
  for (const char* key : {"rate.scale_factor", "rate.bias"}) {
    const MetricValue* m = FindMetric(*out, key);
    ASSERT_NE(m, nullptr) << key;
    EXPECT_TRUE(std::isfinite(m->value)) << key;
    EXPECT_GT(m->standard_uncertainty, 0) << key;
  }
  const MetricValue* k = FindMetric(*out, "rate.scale_factor");
  EXPECT_GE(k->standard_uncertainty / std::abs(k->value), 5e-6);  // the certificate
  const MetricValue* nl = FindMetric(*out, "rate.nonlinearity_ppm");
  ASSERT_NE(nl, nullptr);
  // 0 up to the rounding of the two-point line: residuals of ~1e-13 mV on outputs of 660 mV
  // are ~1e-10 ppm of the full-scale output; 1e-6 ppm bounds that with margin.
  EXPECT_NEAR(nl->value, 0, 1e-6);
  EXPECT_TRUE(std::isnan(nl->standard_uncertainty));
  EXPECT_EQ(FindMetric(*out, "rate.asymmetry_ppm"), nullptr);  // not identifiable
}

TEST(ProcedureTest, AllanVarianceRecoversTheAngleRandomWalk) {
  Rig r = Start("proc_allan", "tactical", 200, 5000, /*paced=*/true);
  auto p = MakeProcedure("allan_variance", {{"duration_s", 3600}}, r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  SimContext ctx(*r.table, r.stream());
  Result<ProcedureOutput> out = RunAll(**p, ctx);
  ASSERT_TRUE(out.ok()) << out.status();
  const MetricValue* n = FindMetric(*out, "allan.arw_deg_per_sqrt_h");
  ASSERT_NE(n, nullptr);
  EXPECT_EQ(n->unit, "deg/sqrt(h)");
  // Pull bound calibrated in tests/allan_recovery_test.cc (|mean| + 3 SD = 5.0), plus the
  // 1e-3 model tolerance of the target under the Gauss–Markov sum.
  EXPECT_NEAR(n->value, r.dut.arw_deg_per_sqrt_h,
              5.0 * n->standard_uncertainty + 1e-3 * r.dut.arw_deg_per_sqrt_h);
  EXPECT_EQ(out->analysis.at("kind"), "allan");
}

// Decimated to a quarter of the station's rate (means of 4): white rate noise keeps its
// angle random walk (sigma/sqrt(4) per sample at a 4x longer period), so the same bound
// as at the full rate applies. A rate that does not divide the station's is refused before
// anything is recorded.
TEST(ProcedureTest, AllanVarianceAtALowerSampleRate) {
  Rig r = Start("proc_allan_dec", "tactical", 200, 5000, /*paced=*/true);
  auto p =
      MakeProcedure("allan_variance", {{"duration_s", 3600}, {"sample_rate_hz", 50}}, r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  SimContext ctx(*r.table, r.stream());
  Result<ProcedureOutput> out = RunAll(**p, ctx);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(out->analysis.at("decimation").at("factor"), 4);
  EXPECT_EQ(out->analysis.at("decimation").at("station_rate_hz"), 200.0);
  const MetricValue* n = FindMetric(*out, "allan.arw_deg_per_sqrt_h");
  ASSERT_NE(n, nullptr);
  EXPECT_NEAR(n->value, r.dut.arw_deg_per_sqrt_h,
              5.0 * n->standard_uncertainty + 1e-3 * r.dut.arw_deg_per_sqrt_h);
  auto bad =
      MakeProcedure("allan_variance", {{"duration_s", 3600}, {"sample_rate_hz", 70}}, r.station);
  ASSERT_TRUE(bad.ok()) << bad.status();  // the station's rate is known only from the stream
  Result<StepData> step = (*bad)->RunStep(0, ctx);
  ASSERT_EQ(step.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(step.status().message().find("70 is not the station's 200 Hz divided by a whole"),
            std::string::npos)
      << step.status();
}

// A decimated Allan job on a station whose stream nobody read for a while (the station was
// idle between jobs): the reader's history (256 blocks) overflowed, which is no loss of the
// record's data, so the first attempt must succeed (docs/architecture.md §5, "sample loss is
// never silent": a window starts a new continuity run).
TEST(ProcedureTest, DecimatedAllanAfterAnIdleStationLosesNoAttempt) {
  Rig r = Start("proc_allan_idle", "tactical", 200, 5000, /*paced=*/true);
  ASSERT_NE(r.paced, nullptr);
  SimContext ctx(*r.table, r.stream());
  // An earlier job read the stream: its continuity run has started.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(r.stream().Next(std::chrono::seconds(5)).ok());
  // Idle: the station publishes 400 blocks that nobody reads.
  const std::uint64_t idle_until = r.sim->blocks_published() + 400;
  const auto block_us = std::chrono::microseconds(1'000'000 * 200 / 200 / 5000);
  while (r.sim->blocks_published() < idle_until) {
    ASSERT_TRUE(SystemClock::Instance().WaitFor([&] { return r.clock->waiters() >= 1; },
                                                std::chrono::seconds(30), {},
                                                std::chrono::microseconds(100)));
    r.clock->Advance(block_us * 8);
  }
  auto p =
      MakeProcedure("allan_variance", {{"duration_s", 600}, {"sample_rate_hz", 50}}, r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  Result<StepData> step = (*p)->RunStep(0, ctx);
  ASSERT_TRUE(step.ok()) << step.status();
  EXPECT_EQ(step->window.rows, 600u * 200u);
}

TEST(ProcedureTest, ParametersAndStationsAreValidated) {
  StationContext st;
  st.station_id = "s1";
  st.capabilities.mode_support = hardware::kSupportsRate;
  hardware::AxisLimits a;
  a.max_rate_dps = 100;
  a.max_accel_dps2 = 100;
  st.capabilities.axes = {a};
  auto bad = MakeProcedure("rate_scale_factor", {{"rates_dps", {10, 200}}}, st);
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("rates_dps"), std::string::npos) << bad.status();
  EXPECT_NE(MakeProcedure("rate_scale_factor", {{"rates_dps", {10}}, {"ratez", 1}}, st)
                .status()
                .message()
                .find("unknown parameter 'ratez'"),
            std::string::npos);
  EXPECT_EQ(MakeProcedure("allan_variance", nlohmann::json::object(), st).status().code(),
            StatusCode::kInvalidArgument);  // duration_s is required
  EXPECT_EQ(
      MakeProcedure("allan_variance", {{"duration_s", 10}, {"taus", "log:x"}}, st).status().code(),
      StatusCode::kInvalidArgument);
  st.capabilities.axes[0].continuous = false;
  EXPECT_EQ(MakeProcedure("rate_scale_factor", {{"rates_dps", {10}}}, st).status().code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(MakeProcedure("warp_drive", {}, st).status().code(), StatusCode::kInvalidArgument);
}

// The engine builds procedures from stored parameters too: the procedures refuse a plan
// beyond the job limits themselves (docs/server.md, [limits]), counting steps before they
// expand them.
TEST(ProcedureTest, PlansBeyondTheJobLimitsAreRefused) {
  StationContext st;
  st.station_id = "s1";
  st.capabilities.mode_support = hardware::kSupportsRate | hardware::kSupportsShock;
  hardware::AxisLimits a = hardware::testing::ExciterAxis({500, 500, 180, 0, 0.15});
  a.continuous = true;  // rate mode
  st.capabilities.axes = {a};
  nlohmann::json pulses = nlohmann::json::array();
  for (int i = 0; i < 700; ++i) pulses.push_back({{"width_s", 0.01}, {"peak_dps2", 1000}});
  auto shock = MakeProcedure("shock_delay", {{"pulses", pulses}}, st);
  EXPECT_EQ(shock.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(
      shock.status().message(),
      "shock_delay: 700 pulses × 3 repeats make 2100 steps, more than max_steps_per_job 2000");
  auto rates =
      MakeProcedure("rate_scale_factor", {{"rates_dps", std::vector<double>(1001, 1)}}, st);
  EXPECT_EQ(rates.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(rates.status().message().find("max_steps_per_job 2000"), std::string::npos);

  auto allan = MakeProcedure("allan_variance", {{"duration_s", 3 * 86400}}, st);
  EXPECT_EQ(allan.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(allan.status().message(),
            "allan_variance: the plan takes 259202 s of station time, more than "
            "max_job_duration_s 172800");
  st.limits.max_job_duration_s = 4 * 86400;
  EXPECT_TRUE(MakeProcedure("allan_variance", {{"duration_s", 3 * 86400}}, st).ok());

  // With the station's rate known, a step's samples too.
  st.sample_rate_hz = 1000;
  allan = MakeProcedure("allan_variance", {{"duration_s", 3 * 86400}}, st);
  EXPECT_EQ(allan.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(allan.status().message(),
            "allan_variance: step 1 (static record, 259200 s) records 259200000 samples (259200 s "
            "at station s1's 1000 Hz), more than max_record_samples 200000000");
  auto decimated =
      MakeProcedure("allan_variance", {{"duration_s", 60}, {"sample_rate_hz", 300}}, st);
  EXPECT_EQ(decimated.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(
      decimated.status().message().find("300 is not the station's 1000 Hz divided by a whole"),
      std::string::npos)
      << decimated.status();
  EXPECT_TRUE(
      MakeProcedure("allan_variance", {{"duration_s", 60}, {"sample_rate_hz", 250}}, st).ok());
}

// A station whose rate was unknown when the job was built: its window stops at
// max_record_samples before recording anything.
TEST(ProcedureTest, AWindowBeyondMaxRecordSamplesIsRefusedBeforeRecording) {
  Rig r = Start("proc_allan_limit", "tactical", 200, 5000, /*paced=*/true);
  r.station.limits.max_record_samples = 1000;
  ASSERT_EQ(r.station.sample_rate_hz, 0);
  auto p = MakeProcedure("allan_variance", {{"duration_s", 60}}, r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  SimContext ctx(*r.table, r.stream());
  Result<StepData> step = (*p)->RunStep(0, ctx);
  ASSERT_EQ(step.status().code(), StatusCode::kInvalidArgument) << step.status();
  EXPECT_NE(step.status().message().find("the window needs 12000 samples (60 s at station "),
            std::string::npos)
      << step.status();
  EXPECT_NE(step.status().message().find("more than max_record_samples 1000"), std::string::npos);
}

// A table in fault accepts the stop of a static record and stays in fault (register map
// §5.1): the step fails at once, naming the fault, rather than record a window the check
// after it can only refuse (it did, attempt after attempt, each the whole record long).
TEST(ProcedureTest, AStaticRecordOnATableInFaultFailsAtOnceNamingTheFault) {
  Rig r = Start("proc_allan_fault", "tactical", 200, 5000, /*paced=*/true);
  r.sim->table().WithController([](sim::TableController& c) {
    c.InjectFault(hardware::FaultCode::kEncoderError, "reference encoder signal lost");
  });
  auto p = MakeProcedure("allan_variance", {{"duration_s", 3600}}, r.station);
  ASSERT_TRUE(p.ok()) << p.status();
  SimContext ctx(*r.table, r.stream());
  Result<StepData> step = (*p)->RunStep(0, ctx);
  // Not retried by the engine (job_engine.h): only an operator's reset brings the table back.
  ASSERT_EQ(step.status().code(), StatusCode::kFailedPrecondition) << step.status();
  EXPECT_NE(step.status().message().find("encoder_error"), std::string::npos) << step.status();
}

}  // namespace
}  // namespace gyrocal::server
