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
