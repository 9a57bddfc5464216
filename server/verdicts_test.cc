// Result and plan verdicts (verdicts.h), and the parameters a station supplies to a job
// (job_admission.h), without a store or a station.
#include "gyrocal/server/verdicts.h"

#include <gtest/gtest.h>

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
