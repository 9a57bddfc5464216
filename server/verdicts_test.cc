// Result and plan verdicts (verdicts.h), and the parameters a station supplies to a job
// (job_admission.h), without a store or a station.
#include "gyrocal/server/verdicts.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "gyrocal/server/job_admission.h"

namespace gyrocal::server {
namespace {

using storage::JobState;

PlanJob Job(int id, JobState s, Verdict v = Verdict::kUnspecified, std::string msg = "") {
  return {"job " + std::to_string(id) + " (rate_scale_factor)", s, v, std::move(msg), {}};
}

TEST(VerdictsTest, ResultVerdictIsNotEvaluatedWithoutLimits) {
  storage::NewResult r;
  r.pass = true;
  EXPECT_EQ(ResultVerdict(r), Verdict::kNotEvaluated);
  r.verdicts.push_back({});
  EXPECT_EQ(ResultVerdict(r), Verdict::kPass);
  r.pass = false;
  EXPECT_EQ(ResultVerdict(r), Verdict::kFail);
}

// A limit of the model for a metric this job did not report (its analysis JSON's
// "unchecked_limits"): the result is not PASS, and a failed limit still makes it FAIL.
TEST(VerdictsTest, AResultWithAnUncheckedLimitIsNotEvaluated) {
  storage::NewResult r;
  r.summary_json = R"({"kind":"allan","unchecked_limits":[{"metric":"allan.bias_instability_dph",)"
                   R"("unit":"deg/h","upper":1.0}]})";
  r.verdicts.push_back({"allan.arw_deg_per_sqrt_h", 0.05, "deg/sqrt(h)", std::nullopt, 0.1, true});
  r.pass = false;  // as the engine stores it
  const std::vector<storage::SpecLimit> u = UncheckedLimits(r);
  ASSERT_EQ(u.size(), 1u);
  EXPECT_EQ(u[0].metric, "allan.bias_instability_dph");
  EXPECT_EQ(u[0].unit, "deg/h");
  EXPECT_FALSE(u[0].lower.has_value());
  EXPECT_EQ(u[0].upper, 1.0);
  EXPECT_EQ(ResultVerdict(r), Verdict::kNotEvaluated);
  r.verdicts[0].pass = false;  // and the checked one failed
  EXPECT_EQ(ResultVerdict(r), Verdict::kFail);
  // Results stored before the key: none unchecked.
  r.summary_json = "{}";
  EXPECT_TRUE(UncheckedLimits(r).empty());
}

TEST(VerdictsTest, MetricsAreJudgedAgainstTheLimitsThatApplyToThem) {
  const JobTypeInfo* rate = FindJobType("rate_scale_factor");
  ASSERT_NE(rate, nullptr);
  const std::vector<storage::Metric> metrics = {{"rate.scale_factor", 6.6, "mV/(deg/s)", 1e-5, 0},
                                                {"rate.bias", 0.1, "mV", 1e-3, 0}};
  const storage::SpecLimit sf{"rate.scale_factor", "mV / (deg/s)", 6.5, 6.7};
  const storage::SpecLimit bias_in_v{"rate.bias", "V", std::nullopt, 1.0};
  const storage::SpecLimit asym{"rate.asymmetry_ppm", "ppm", -300, 300};  // not reported
  const storage::SpecLimit arw{"allan.arw_deg_per_sqrt_h", "deg/sqrt(h)", std::nullopt, 1};

  Judgement j = JudgeMetrics(rate, {sf, arw}, metrics);
  EXPECT_TRUE(j.pass);
  EXPECT_EQ(j.message,
            "PASS");  // the spellings of the unit are one; the Allan limit does not apply
  ASSERT_EQ(j.verdicts.size(), 1u);
  EXPECT_TRUE(j.unchecked.empty());

  j = JudgeMetrics(rate, {sf, bias_in_v}, metrics);
  EXPECT_FALSE(j.pass);
  EXPECT_EQ(j.message, "FAIL: outside the spec limits: rate.bias (limit in V, measured in mV)");

  j = JudgeMetrics(rate, {sf, asym}, metrics);
  EXPECT_FALSE(j.pass);
  EXPECT_EQ(j.message,
            "NOT_EVALUATED; spec limits not evaluated (this job did not report the metric): "
            "rate.asymmetry_ppm");
  ASSERT_EQ(j.unchecked.size(), 1u);
  storage::NewResult r;
  r.summary_json = nlohmann::json{{"unchecked_limits", UncheckedLimitsJson(j.unchecked)}}.dump();
  const std::vector<storage::SpecLimit> back = UncheckedLimits(r);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].metric, "rate.asymmetry_ppm");
  EXPECT_EQ(back[0].lower, -300);
  EXPECT_EQ(back[0].upper, 300);
}

// The decision rules (docs/api.md "Decision rules"). The values are binary fractions, so
// every x ± w below is exact and a boundary is tested on the boundary itself.
using storage::Decision;
using storage::DecisionRule;

storage::SpecLimit Guarded(std::optional<double> lower, std::optional<double> upper, double r = 1) {
  return {"rate.bias", "mV", lower, upper, DecisionRule::kGuardBand, r};
}

TEST(DecisionRulesTest, SimpleAcceptancePassesInsideTheLimitsWhateverTheUncertainty) {
  const storage::SpecLimit simple{"rate.bias", "mV", 1.0, 2.0};
  for (const double U : {0.0, 0.25, 100.0}) {
    EXPECT_EQ(Decide(simple, 1.0, U).decision, Decision::kPass) << U;  // bounds inclusive
    EXPECT_EQ(Decide(simple, 2.0, U).decision, Decision::kPass) << U;
    EXPECT_EQ(Decide(simple, 1.5, U).decision, Decision::kPass) << U;
    EXPECT_EQ(Decide(simple, 0.75, U).decision, Decision::kFail) << U;
    EXPECT_EQ(Decide(simple, 2.25, U).decision, Decision::kFail) << U;
    EXPECT_EQ(Decide(simple, 1.5, U).guard_band, 0);
  }
}

// Limits [1, 2], U = 0.25, r = 1: w = 0.25. At each limit, each of the four outcomes and
// the boundaries between them.
TEST(DecisionRulesTest, AGuardBandDecidesFourOutcomesAtEachLimit) {
  const storage::SpecLimit lim = Guarded(1.0, 2.0);
  const double U = 0.25;
  struct Case {
    double x;
    Decision want;
  };
  for (const Case& c :
       std::vector<Case>{// the lower limit
                         {0.5, Decision::kFail},
                         {0.75, Decision::kFail},  // outside by exactly w: FAIL
                         {0.875, Decision::kConditionalFail},
                         {1.0, Decision::kConditionalPass},  // on the limit: inside, within w
                         {1.125, Decision::kConditionalPass},
                         {1.25, Decision::kPass},  // inside by exactly w: PASS
                         {1.5, Decision::kPass},
                         // the upper limit
                         {1.75, Decision::kPass},
                         {1.875, Decision::kConditionalPass},
                         {2.0, Decision::kConditionalPass},
                         {2.125, Decision::kConditionalFail},
                         {2.25, Decision::kFail},
                         {3.0, Decision::kFail}}) {
    const Decided d = Decide(lim, c.x, U);
    EXPECT_EQ(d.decision, c.want) << "x = " << c.x;
    EXPECT_EQ(d.guard_band, 0.25) << "x = " << c.x;
    EXPECT_TRUE(d.reason.empty());
  }
}

TEST(DecisionRulesTest, OneSidedLimitsGuardTheirOneBound) {
  const double U = 0.5;
  const storage::SpecLimit upper = Guarded(std::nullopt, 10.0);
  EXPECT_EQ(Decide(upper, -1e9, U).decision, Decision::kPass);  // no lower bound to meet
  EXPECT_EQ(Decide(upper, 9.5, U).decision, Decision::kPass);
  EXPECT_EQ(Decide(upper, 9.75, U).decision, Decision::kConditionalPass);
  EXPECT_EQ(Decide(upper, 10.25, U).decision, Decision::kConditionalFail);
  EXPECT_EQ(Decide(upper, 10.5, U).decision, Decision::kFail);
  const storage::SpecLimit lower = Guarded(-10.0, std::nullopt);
  EXPECT_EQ(Decide(lower, 1e9, U).decision, Decision::kPass);
  EXPECT_EQ(Decide(lower, -9.5, U).decision, Decision::kPass);
  EXPECT_EQ(Decide(lower, -9.75, U).decision, Decision::kConditionalPass);
  EXPECT_EQ(Decide(lower, -10.25, U).decision, Decision::kConditionalFail);
  EXPECT_EQ(Decide(lower, -10.5, U).decision, Decision::kFail);
  // A limit without bounds has nothing to guard: PASS, even without an uncertainty.
  EXPECT_EQ(Decide(Guarded(std::nullopt, std::nullopt), 3, 0).decision, Decision::kPass);
}

// r = 3: w = 3·U. What r = 1 passes, r = 3 makes conditional; r = 0.5 narrows the band.
TEST(DecisionRulesTest, TheMultipleScalesTheGuardBand) {
  const double U = 0.125;
  const storage::SpecLimit wide = Guarded(1.0, 2.0, 3);
  EXPECT_EQ(Decide(wide, 1.25, U).guard_band, 0.375);
  EXPECT_EQ(Decide(Guarded(1.0, 2.0), 1.25, U).decision, Decision::kPass);  // r = 1: w = 0.125
  EXPECT_EQ(Decide(wide, 1.25, U).decision, Decision::kConditionalPass);
  EXPECT_EQ(Decide(wide, 1.375, U).decision, Decision::kPass);  // inside by exactly 3·U
  EXPECT_EQ(Decide(wide, 0.75, U).decision, Decision::kConditionalFail);
  EXPECT_EQ(Decide(wide, 0.625, U).decision, Decision::kFail);
  const storage::SpecLimit narrow = Guarded(1.0, 2.0, 0.5);
  EXPECT_EQ(Decide(narrow, 1.0625, U).decision, Decision::kPass);  // w = 0.0625
  EXPECT_EQ(Decide(narrow, 0.9375, U).decision, Decision::kFail);
  // A band wider than half the tolerance leaves no PASS: inside is conditional at best.
  const storage::SpecLimit tight = Guarded(1.0, 2.0, 5);  // w = 0.625 > 0.5
  EXPECT_EQ(Decide(tight, 1.5, U).decision, Decision::kConditionalPass);
  EXPECT_EQ(Decide(tight, 2.5, U).decision, Decision::kConditionalFail);
  EXPECT_EQ(Decide(tight, 2.625, U).decision, Decision::kFail);
}

// Under a guard band, a value without a stated uncertainty (the store keeps 0; NaN is no
// uncertainty either) is not judged, never PASS; simple acceptance still judges it.
TEST(DecisionRulesTest, AGuardBandWithoutAnUncertaintyIsNotEvaluated) {
  for (const double U : {0.0, std::nan(""), -1.0, double(INFINITY)}) {
    const Decided d = Decide(Guarded(1.0, 2.0), 1.5, U);
    EXPECT_EQ(d.decision, Decision::kNotEvaluated) << U;
    EXPECT_THAT(d.reason, ::testing::HasSubstr("uncertainty is not stated")) << U;
  }
  // A band that overflows is no band either.
  EXPECT_EQ(Decide(Guarded(1.0, 2.0, 1e300), 1.5, 1e300).decision, Decision::kNotEvaluated);
  const JobTypeInfo* rate = FindJobType("rate_scale_factor");
  const std::vector<storage::Metric> metrics = {{"rate.bias", 1.5, "mV", 0, 0},
                                                {"rate.scale_factor", 6.6, "mV/(deg/s)", 0, 0}};
  const storage::SpecLimit sf{"rate.scale_factor", "mV/(deg/s)", 6.5, 6.7};
  const Judgement j = JudgeMetrics(rate, {Guarded(1.0, 2.0), sf}, metrics);
  EXPECT_EQ(j.verdict, Verdict::kNotEvaluated);
  EXPECT_FALSE(j.pass);
  ASSERT_EQ(j.verdicts.size(), 2u);
  EXPECT_EQ(j.verdicts[0].decision, Decision::kNotEvaluated);
  EXPECT_FALSE(j.verdicts[0].pass);
  EXPECT_EQ(j.verdicts[1].decision, Decision::kPass);
  EXPECT_EQ(j.message,
            "NOT_EVALUATED: a guard band needs the uncertainty, which was not stated: "
            "rate.bias");
  storage::NewResult r;
  r.verdicts = j.verdicts;
  r.pass = j.pass;
  EXPECT_EQ(ResultVerdict(r), Verdict::kNotEvaluated);
  EXPECT_EQ(NotJudgedMetrics(r), std::vector<std::string>{"rate.bias"});
}

// The guard band is formed from the metric's own k (docs/methods.md §10: the 95 % factor of
// its effective dof), the U the API reports, not a fixed 2: rate.bias 1.8125 mV with
// u = 0.0625 against [1, 2] under r = 1, 0.1875 from the upper limit, is a PASS with k = 2
// (w = 0.125) but CONDITIONAL_PASS with k(3 dof) = 3.18 (w = 0.199). A metric whose
// uncertainty was not evaluated has no U: NOT_EVALUATED under a guard band, saying so;
// simple acceptance still judges it.
TEST(DecisionRulesTest, TheGuardBandUsesEachMetricsCoverageFactor) {
  const JobTypeInfo* rate = FindJobType("rate_scale_factor");
  constexpr double kT3 = 3.182446305284263;  // t_0.975(3), GUM Table G.2
  storage::Metric bias{"rate.bias", 1.8125, "mV", 0.0625, 0, 2, std::nullopt, true};
  Judgement j = JudgeMetrics(rate, {Guarded(1.0, 2.0)}, {bias});
  ASSERT_EQ(j.verdicts.size(), 1u);
  EXPECT_EQ(j.verdicts[0].decision, Decision::kPass);
  EXPECT_EQ(j.verdicts[0].expanded_uncertainty, 0.125);
  bias.coverage_factor = kT3;
  bias.dof = 3;
  EXPECT_EQ(CoverageFactor(bias), kT3);
  EXPECT_EQ(ExpandedUncertainty(bias), kT3 * 0.0625);
  j = JudgeMetrics(rate, {Guarded(1.0, 2.0)}, {bias});
  ASSERT_EQ(j.verdicts.size(), 1u);
  EXPECT_EQ(j.verdicts[0].decision, Decision::kConditionalPass);
  EXPECT_EQ(j.verdicts[0].expanded_uncertainty, kT3 * 0.0625);
  EXPECT_EQ(j.verdicts[0].guard_band, kT3 * 0.0625);

  const storage::Metric nonlin{"rate.nonlinearity_ppm", 40, "ppm", 0, 0, 2, std::nullopt, false};
  EXPECT_TRUE(std::isnan(ExpandedUncertainty(nonlin)));
  storage::SpecLimit guarded{"rate.nonlinearity_ppm", "ppm", std::nullopt, 500};
  guarded.rule = DecisionRule::kGuardBand;
  guarded.guard_band_multiple = 1;
  j = JudgeMetrics(rate, {guarded}, {nonlin});
  ASSERT_EQ(j.verdicts.size(), 1u);
  EXPECT_EQ(j.verdicts[0].decision, Decision::kNotEvaluated);
  EXPECT_EQ(j.verdicts[0].expanded_uncertainty, 0);
  EXPECT_EQ(j.verdicts[0].guard_band, 0);
  EXPECT_THAT(j.verdicts[0].reason, ::testing::HasSubstr("not evaluated"));
  EXPECT_EQ(j.verdict, Verdict::kNotEvaluated);
  const storage::SpecLimit simple{"rate.nonlinearity_ppm", "ppm", std::nullopt, 500};
  j = JudgeMetrics(rate, {simple}, {nonlin});
  ASSERT_EQ(j.verdicts.size(), 1u);
  EXPECT_EQ(j.verdicts[0].decision, Decision::kPass);
}

// Through JudgeMetrics: U from the metric's standard uncertainty and its stored k (here 2,
// a metric as stored before migration 6), the rule, r, U and w recorded in the verdict, and
// the job's verdict and message.
TEST(DecisionRulesTest, JudgedMetricsRecordTheRuleAndTheGuardBand) {
  const JobTypeInfo* rate = FindJobType("rate_scale_factor");
  // rate.bias 1.875 mV with u = 0.125 (U = 0.25), limits [1, 2] and r = 1: inside by 0.125.
  std::vector<storage::Metric> metrics = {{"rate.bias", 1.875, "mV", 0.125, 0}};
  EXPECT_EQ(CoverageFactor(metrics[0]), 2);
  EXPECT_EQ(ExpandedUncertainty(metrics[0]), 0.25);
  Judgement j = JudgeMetrics(rate, {Guarded(1.0, 2.0)}, metrics);
  ASSERT_EQ(j.verdicts.size(), 1u);
  const storage::Verdict& v = j.verdicts[0];
  EXPECT_EQ(v.decision, Decision::kConditionalPass);
  EXPECT_TRUE(v.pass);  // within the limits (metrics.pass), but not a PASS
  EXPECT_EQ(v.rule, DecisionRule::kGuardBand);
  EXPECT_EQ(v.guard_band_multiple, 1);
  EXPECT_EQ(v.expanded_uncertainty, 0.25);
  EXPECT_EQ(v.guard_band, 0.25);
  EXPECT_EQ(j.verdict, Verdict::kConditionalPass);
  EXPECT_FALSE(j.pass);
  EXPECT_EQ(j.message,
            "CONDITIONAL_PASS: inside the spec limits by less than the guard band: rate.bias "
            "(w = 0.25 mV)");
  metrics[0].value = 2.125;
  j = JudgeMetrics(rate, {Guarded(1.0, 2.0)}, metrics);
  EXPECT_EQ(j.verdict, Verdict::kConditionalFail);
  EXPECT_FALSE(j.verdicts[0].pass);
  EXPECT_EQ(j.message,
            "CONDITIONAL_FAIL: outside the spec limits by less than the guard band: rate.bias "
            "(w = 0.25 mV)");
  // Simple acceptance records no U and no band.
  j = JudgeMetrics(rate, {{"rate.bias", "mV", 1.0, 2.0}}, metrics);
  EXPECT_EQ(j.verdicts[0].decision, Decision::kFail);
  EXPECT_EQ(j.verdicts[0].expanded_uncertainty, 0);
  EXPECT_EQ(j.verdicts[0].guard_band, 0);
  EXPECT_EQ(j.verdicts[0].rule, DecisionRule::kSimpleAcceptance);
  // Nothing to check: not a pass.
  j = JudgeMetrics(rate, {}, metrics);
  EXPECT_EQ(j.verdict, Verdict::kNotEvaluated);
  EXPECT_FALSE(j.pass);
  EXPECT_EQ(j.message, "NOT_EVALUATED: no spec limit applies to this job's metrics");
}

// The strongest evidence decides a result: FAIL, CONDITIONAL_FAIL, NOT_EVALUATED,
// CONDITIONAL_PASS, PASS; only PASS passes.
TEST(DecisionRulesTest, TheResultVerdictTakesTheStrongestEvidence) {
  const auto row = [](Decision d) {
    storage::Verdict v{"k", 0, "u", std::nullopt, std::nullopt, storage::IsWithinLimits(d)};
    v.decision = d;
    return v;
  };
  using V = std::vector<storage::Verdict>;
  EXPECT_EQ(OverallVerdict(V{row(Decision::kPass)}, false), Verdict::kPass);
  EXPECT_EQ(OverallVerdict(V{row(Decision::kPass), row(Decision::kConditionalPass)}, false),
            Verdict::kConditionalPass);
  EXPECT_EQ(OverallVerdict(V{row(Decision::kConditionalPass)}, true), Verdict::kNotEvaluated);
  EXPECT_EQ(OverallVerdict(V{row(Decision::kConditionalPass), row(Decision::kNotEvaluated)}, false),
            Verdict::kNotEvaluated);
  EXPECT_EQ(OverallVerdict(V{row(Decision::kNotEvaluated), row(Decision::kConditionalFail)}, false),
            Verdict::kConditionalFail);
  EXPECT_EQ(OverallVerdict(V{row(Decision::kConditionalFail), row(Decision::kFail)}, false),
            Verdict::kFail);
  EXPECT_EQ(OverallVerdict(V{}, false), Verdict::kNotEvaluated);
  // Stored: `pass` only for PASS, and ResultVerdict reads the same verdicts back.
  storage::NewResult r;
  r.verdicts = {row(Decision::kPass), row(Decision::kConditionalPass)};
  r.pass = false;
  EXPECT_EQ(ResultVerdict(r), Verdict::kConditionalPass);
  r.verdicts = {row(Decision::kConditionalFail)};
  EXPECT_EQ(ResultVerdict(r), Verdict::kConditionalFail);
}

TEST(VerdictsTest, APlanWithAConditionalJobIsConditional) {
  const PlanJob pass = Job(1, JobState::kCompleted, Verdict::kPass);
  const PlanJob cp = Job(2, JobState::kCompleted, Verdict::kConditionalPass);
  const PlanJob cf = Job(3, JobState::kCompleted, Verdict::kConditionalFail);
  PlanVerdict v = SummarizePlan({pass, cp});
  EXPECT_EQ(v.verdict, Verdict::kConditionalPass);
  EXPECT_EQ(v.message,
            "conditional pass (inside a spec limit by less than its guard band): job 2 "
            "(rate_scale_factor); 1 jobs passed");
  v = SummarizePlan({pass, cp, cf});
  EXPECT_EQ(v.verdict, Verdict::kConditionalFail);
  EXPECT_EQ(v.message,
            "conditionally out of spec (outside a spec limit by less than its guard band): job 3 "
            "(rate_scale_factor)");
  // Undecided while a job runs (it may still FAIL); a FAIL decides at once.
  EXPECT_EQ(SummarizePlan({cf, Job(4, JobState::kRunning)}).verdict, Verdict::kUnspecified);
  EXPECT_EQ(SummarizePlan({cf, Job(4, JobState::kCompleted, Verdict::kFail)}).verdict,
            Verdict::kFail);
  // A job not fully tested outweighs a conditional pass.
  EXPECT_EQ(SummarizePlan({cp, Job(4, JobState::kFailed)}).verdict, Verdict::kNotEvaluated);
  PlanJob unjudged = Job(5, JobState::kCompleted, Verdict::kNotEvaluated);
  unjudged.not_judged = {"rate.bias"};
  v = SummarizePlan({cp, unjudged});
  EXPECT_EQ(v.verdict, Verdict::kNotEvaluated);
  EXPECT_EQ(v.message,
            "spec limits not evaluated (a guard band needs the uncertainty, which was not "
            "stated): job 5 (rate_scale_factor): rate.bias");
}

TEST(VerdictsTest, APlanWithAnUncheckedLimitIsNotEvaluatedNamingIt) {
  PlanJob allan = Job(2, JobState::kCompleted, Verdict::kNotEvaluated);
  allan.label = "job 2 (allan_variance)";
  allan.unchecked = {"allan.bias_instability_dph"};
  const PlanVerdict v = SummarizePlan({Job(1, JobState::kCompleted, Verdict::kPass), allan});
  EXPECT_EQ(v.verdict, Verdict::kNotEvaluated);
  EXPECT_EQ(v.message,
            "spec limits not evaluated (the jobs did not report these metrics): job 2 "
            "(allan_variance): allan.bias_instability_dph");
  // A failed limit elsewhere still decides.
  const PlanVerdict f = SummarizePlan({Job(1, JobState::kCompleted, Verdict::kFail), allan});
  EXPECT_EQ(f.verdict, Verdict::kFail);
}

TEST(VerdictsTest, PlanFailsAsSoonAsOneJobFailedALimit) {
  const PlanVerdict v =
      SummarizePlan({Job(1, JobState::kCompleted, Verdict::kFail), Job(2, JobState::kRunning)});
  EXPECT_EQ(v.verdict, Verdict::kFail);
  EXPECT_FALSE(v.done);
  EXPECT_EQ(v.jobs_completed, 1);
  EXPECT_EQ(v.message, "out of spec: job 1 (rate_scale_factor)");
}

TEST(VerdictsTest, PlanIsUndecidedWhileJobsRun) {
  const PlanVerdict v = SummarizePlan({Job(1, JobState::kCompleted, Verdict::kPass),
                                       Job(2, JobState::kQueued), Job(3, JobState::kInterrupted)});
  EXPECT_EQ(v.verdict, Verdict::kUnspecified);
  EXPECT_FALSE(v.done);
  EXPECT_EQ(v.message,
            "2 of 3 jobs still to finish: job 2 (rate_scale_factor), job 3 (rate_scale_factor)");
}

TEST(VerdictsTest, PlanWithAFailedOrCancelledJobIsNotEvaluated) {
  const PlanVerdict v =
      SummarizePlan({Job(1, JobState::kCompleted, Verdict::kPass),
                     Job(2, JobState::kFailed, Verdict::kUnspecified, "step 1: no table"),
                     Job(3, JobState::kCancelled)});
  EXPECT_EQ(v.verdict, Verdict::kNotEvaluated);
  EXPECT_TRUE(v.done);
  EXPECT_EQ(v.jobs_failed, 2);
  EXPECT_EQ(v.message,
            "not fully tested (resubmit the job): job 2 (rate_scale_factor) failed: step 1: no "
            "table; job 3 (rate_scale_factor) was cancelled");
}

TEST(VerdictsTest, PlanPassesWhenEveryCheckedJobPassed) {
  PlanVerdict v = SummarizePlan({Job(1, JobState::kCompleted, Verdict::kPass),
                                 Job(2, JobState::kCompleted, Verdict::kNotEvaluated)});
  EXPECT_EQ(v.verdict, Verdict::kPass);
  EXPECT_EQ(v.message, "1 jobs passed, 1 had no spec limit to check");
  v = SummarizePlan({Job(1, JobState::kCompleted, Verdict::kPass)});
  EXPECT_EQ(v.message, "all 1 jobs passed");
  v = SummarizePlan({Job(1, JobState::kCompleted, Verdict::kNotEvaluated)});
  EXPECT_EQ(v.verdict, Verdict::kNotEvaluated);
  EXPECT_EQ(v.message, "no job had a spec limit to check");
}

TEST(JobAdmissionTest, TheStationsGratingPitchReplacesTheRequests) {
  const JobTypeInfo& shock = *FindJobType("shock_delay");
  ApiStation st;
  st.grating_pitch_deg = 0.1;
  nlohmann::json p = {{"pulses", {{{"width_s", 0.005}, {"peak_dps2", 1e4}}}}};
  EXPECT_EQ(WithStationParams(shock, st, p).at("grating_pitch_deg"), 0.1);
  p["grating_pitch_deg"] = 7;
  EXPECT_EQ(WithStationParams(shock, st, p).at("grating_pitch_deg"), 0.1);
  st.grating_pitch_deg = 0;  // a station without an encoder pitch: none at all
  EXPECT_FALSE(WithStationParams(shock, st, p).contains("grating_pitch_deg"));
  // Other types take nothing from the station.
  const JobTypeInfo& rate = *FindJobType("rate_scale_factor");
  st.grating_pitch_deg = 0.1;
  EXPECT_EQ(WithStationParams(rate, st, {{"rates_dps", {10}}}),
            (nlohmann::json{{"rates_dps", {10}}}));
}

}  // namespace
}  // namespace gyrocal::server
