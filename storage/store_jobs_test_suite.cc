// Store conformance: jobs — idempotent submit, claim order and gating, leases and
// fencing, the state machine, concurrency.
#include <gmock/gmock.h>

#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "store_test_suite.h"

namespace gyrocal::storage::testing {
namespace {

using ::testing::HasSubstr;

// prefix + n (appending: GCC 12 warns falsely on "literal" + std::string&&).
std::string Name(const char* prefix, int n) {
  std::string s = prefix;
  s += std::to_string(n);
  return s;
}

Result<std::optional<ClaimedJob>> Claim(Store& s, TimeUs now, const std::string& owner = "w1") {
  return s.ClaimNextJob(owner, kLease, Ctx(now, owner));
}

TEST_P(StoreTest, SubmitJobsIsAllOrNothing) {
  const std::int64_t dut = MakeDut();
  const std::size_t audited = store().ListAudit(0, 1000)->size();
  std::vector<NewJob> plan = {{"p/0", "allan_variance", dut, "{}", 0, "p"},
                              {"p/1", "rate_scale_factor", 9999, "{}", 0, "p"}};  // no such DUT
  auto bad = store().SubmitJobs(plan, Ctx(kT0));
  EXPECT_EQ(bad.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(bad.status().message(), HasSubstr("jobs[1]"));
  EXPECT_TRUE(store().ListJobs(JobFilter())->empty());     // the first was rolled back
  EXPECT_EQ(store().ListAudit(0, 1000)->size(), audited);  // and so was its audit
  plan[1].dut_id = dut;
  auto ok = store().SubmitJobs(plan, Ctx(kT0));
  ASSERT_TRUE(ok.ok()) << ok.status();
  ASSERT_EQ(ok->size(), 2u);
  EXPECT_TRUE((*ok)[0].created && (*ok)[1].created);
  auto again = store().SubmitJobs(plan, Ctx(kT0 + 1));
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE((*again)[1].created);
  EXPECT_EQ((*again)[1].job.id, (*ok)[1].job.id);
  EXPECT_EQ(store().ListJobs(JobFilter())->size(), 2u);
  plan[0].parameters_json = "[]";
  EXPECT_EQ(store().SubmitJobs(plan, Ctx(kT0)).status().code(), StatusCode::kInvalidArgument);
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

TEST_P(StoreTest, SubmitIsIdempotentByRequestId) {
  const std::int64_t dut = MakeDut();
  NewJob nj{"req-1", "allan_variance", dut, R"({"duration_s":3600})", 1, "plan-7"};
  auto a = store().SubmitJob(nj, Ctx(kT0));
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_TRUE(a->created);
  EXPECT_EQ(a->job.state, JobState::kQueued);
  EXPECT_EQ(a->job.submitted_by, "test");
  auto b = store().SubmitJob(nj, Ctx(kT0 + 5));
  ASSERT_TRUE(b.ok());
  EXPECT_FALSE(b->created);
  EXPECT_EQ(b->job.id, a->job.id);
  EXPECT_EQ(b->job.submitted_at_us, kT0);
  nj.priority = 9;
  EXPECT_EQ(store().SubmitJob(nj, Ctx(kT0)).status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(store().ListJobs(JobFilter())->size(), 1u);
  EXPECT_EQ(store().SubmitJob({"req-2", "x", 9999, "{}", 0, ""}, Ctx(kT0)).status().code(),
            StatusCode::kNotFound);
  EXPECT_EQ(store().SubmitJob({"req-3", "x", dut, "[1]", 0, ""}, Ctx(kT0)).status().code(),
            StatusCode::kInvalidArgument);
  JobFilter in_plan;
  in_plan.plan_id = "plan-7";
  EXPECT_EQ(store().ListJobs(in_plan)->size(), 1u);
}

TEST_P(StoreTest, ClaimConsidersOnlyTheStationsGiven) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"allan_variance"});
  MakeStation("rt2", {"allan_variance"});
  Submit(dut, "req-1", "allan_variance", 0, kT0);
  auto none = store().ClaimNextJob("w1", kLease, Ctx(kT0, "w1"), {"elsewhere"});
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_FALSE(none->has_value());  // queued, but not for a station of this caller
  auto got = store().ClaimNextJob("w1", kLease, Ctx(kT0, "w1"), {"rt2"});
  ASSERT_TRUE(got.ok() && got->has_value()) << got.status();
  EXPECT_EQ((*got)->station.id, "rt2");  // rt1 would rank first without the filter
}

TEST_P(StoreTest, ADutRunsOneJobAtATime) {
  // A DUT is one physical unit: with two free stations its second job waits for the first.
  const std::int64_t dut = MakeDut("SN1");
  MakeStation("a", {"allan_variance"});
  MakeStation("b", {"allan_variance"});
  const std::int64_t first = Submit(dut, "r1", "allan_variance", 0, kT0);
  const std::int64_t second = Submit(dut, "r2", "allan_variance", 0, kT0 + 1);
  const std::int64_t other = Submit(MakeDut("SN2"), "r3", "allan_variance", 0, kT0 + 2);
  auto c1 = Claim(store(), kT0 + 10);
  ASSERT_TRUE(c1.ok() && c1->has_value()) << c1.status();
  EXPECT_EQ((*c1)->job.id, first);
  auto c2 = Claim(store(), kT0 + 10);
  ASSERT_TRUE(c2.ok() && c2->has_value()) << c2.status();
  EXPECT_EQ((*c2)->job.id, other);  // the free station goes to another DUT's job
  ASSERT_TRUE(store()
                  .TransitionJob(first, (*c1)->fence(), JobState::kCancelled, "done", Ctx(kT0 + 11))
                  .ok());
  auto c3 = Claim(store(), kT0 + 12);
  ASSERT_TRUE(c3.ok() && c3->has_value()) << c3.status();
  EXPECT_EQ((*c3)->job.id, second);  // its DUT is free again
}

TEST_P(StoreTest, ClaimsByPriorityThenSubmissionOrder) {
  // Three DUTs (one DUT runs one job at a time, see ADutRunsOneJobAtATime).
  for (const char* id : {"a", "b", "c"}) MakeStation(id, {"allan_variance"});
  const std::int64_t low_old = Submit(MakeDut("SN1"), "r1", "allan_variance", 0, kT0);
  const std::int64_t high = Submit(MakeDut("SN2"), "r2", "allan_variance", 5, kT0 + 2);
  const std::int64_t low_new = Submit(MakeDut("SN3"), "r3", "allan_variance", 0, kT0 + 1);
  std::vector<std::int64_t> order;
  for (int i = 0; i < 3; ++i) {
    auto c = Claim(store(), kT0 + 10);
    ASSERT_TRUE(c.ok()) << c.status();
    ASSERT_TRUE(c->has_value());
    order.push_back((*c)->job.id);
    EXPECT_EQ((*c)->job.state, JobState::kRunning);
    EXPECT_EQ((*c)->job.epoch, 1);
    EXPECT_EQ((*c)->job.attempts, 1);
    EXPECT_EQ((*c)->job.lease_expires_at_us, kT0 + 10 + kLease);
    EXPECT_EQ((*c)->reference.certificate_number, "CERT-" + (*c)->station.id);
  }
  EXPECT_EQ(order, (std::vector<std::int64_t>{high, low_old, low_new}));
}

TEST_P(StoreTest, OneJobPerStationAtATime) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"allan_variance"});
  Submit(dut, "r1", "allan_variance", 0, kT0);
  const std::int64_t second = Submit(dut, "r2", "allan_variance", 0, kT0 + 1);
  auto first = Claim(store(), kT0 + 10);
  ASSERT_TRUE(first.ok() && first->has_value());
  auto none = Claim(store(), kT0 + 11);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  auto ready = store().Readiness(kT0 + 11);
  ASSERT_TRUE(ready.ok());
  ASSERT_EQ(ready->size(), 1u);
  EXPECT_FALSE((*ready)[0].free);
  EXPECT_THAT((*ready)[0].reason, HasSubstr("busy with job"));
  // Finishing the first job frees the station for the second.
  const JobFence f = (*first)->fence();
  const std::int64_t id = (*first)->job.id;
  ASSERT_TRUE(store().TransitionJob(id, f, JobState::kAnalyzing, "", Ctx(kT0 + 12)).ok());
  ASSERT_TRUE(store().TransitionJob(id, f, JobState::kCompleted, "", Ctx(kT0 + 13)).ok());
  auto next = Claim(store(), kT0 + 14);
  ASSERT_TRUE(next.ok() && next->has_value());
  EXPECT_EQ((*next)->job.id, second);
}

TEST_P(StoreTest, ExpiredCertificateTakesNoJobAndSaysWhy) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"allan_variance"}, kT0 + kDay);
  const std::int64_t job = Submit(dut, "r1", "allan_variance", 0, kT0);
  auto none = Claim(store(), kT0 + 2 * kDay);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  EXPECT_EQ(store().GetJob(job)->state, JobState::kQueued);
  auto ready = store().Readiness(kT0 + 2 * kDay);
  ASSERT_TRUE(ready.ok());
  EXPECT_TRUE((*ready)[0].free);
  EXPECT_FALSE((*ready)[0].certified);
  EXPECT_THAT((*ready)[0].reason, HasSubstr("CERT-rt1 expired at "));
  EXPECT_EQ((*ready)[0].not_certified_reason, (*ready)[0].reason);  // free: nothing else
  // Dates for people, not microseconds.
  EXPECT_THAT((*ready)[0].reason, ::testing::MatchesRegex(".*expired at [0-9]{4}-[0-9]{2}-"
                                                          "[0-9]{2}T[0-9:]{8}Z \\(now .*Z\\)"));
  // Before expiry the same job is claimable.
  auto c = Claim(store(), kT0 + 1);
  ASSERT_TRUE(c.ok() && c->has_value());
  // Busy and past due: `reason` names both, `not_certified_reason` the certificate alone.
  auto busy = store().Readiness(kT0 + 2 * kDay);
  ASSERT_TRUE(busy.ok());
  EXPECT_THAT((*busy)[0].reason, HasSubstr("busy with job"));
  EXPECT_THAT((*busy)[0].not_certified_reason, HasSubstr("CERT-rt1 expired at "));
  EXPECT_THAT((*busy)[0].not_certified_reason, ::testing::Not(HasSubstr("busy")));
}

TEST_P(StoreTest, JobsGoOnlyToStationsListingTheirType) {
  const std::int64_t dut = MakeDut();
  MakeStation("vib", {"frequency_response"});
  const std::int64_t job = Submit(dut, "r1", "multiposition", 0, kT0);
  auto none = Claim(store(), kT0 + 1);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  MakeStation("mp", {"multiposition", "rate_scale_factor"});
  auto c = Claim(store(), kT0 + 2);
  ASSERT_TRUE(c.ok() && c->has_value());
  EXPECT_EQ((*c)->job.id, job);
  EXPECT_EQ((*c)->station.id, "mp");
}

TEST_P(StoreTest, LeasesRenewExpireAndFenceStaleWriters) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"allan_variance"});
  const std::int64_t job = Submit(dut, "r1", "allan_variance", 0, kT0);
  auto c = Claim(store(), kT0 + 10, "w1");
  ASSERT_TRUE(c.ok() && c->has_value());
  const JobFence old = (*c)->fence();
  auto renewed = store().RenewLease(job, old, kLease, Ctx(kT0 + 20));
  ASSERT_TRUE(renewed.ok()) << renewed.status();
  EXPECT_EQ(renewed->lease_expires_at_us, kT0 + 20 + kLease);
  EXPECT_EQ(store().RenewLease(job, {"w1", 7}, kLease, Ctx(kT0 + 21)).status().code(),
            StatusCode::kAborted);
  EXPECT_EQ(store().RenewLease(job, {"w2", 1}, kLease, Ctx(kT0 + 21)).status().code(),
            StatusCode::kAborted);
  const TimeUs expired_at = kT0 + 20 + kLease;
  EXPECT_TRUE(store().ExpiredLeases(expired_at - 1)->empty());
  auto expired = store().ExpiredLeases(expired_at);
  ASSERT_EQ(expired->size(), 1u);
  EXPECT_EQ((*expired)[0].id, job);
  EXPECT_EQ(store().RenewLease(job, old, kLease, Ctx(expired_at)).status().code(),
            StatusCode::kAborted);
  EXPECT_EQ(store().InterruptExpired(job, 1, Ctx(expired_at - 1)).status().code(),
            StatusCode::kFailedPrecondition);
  auto interrupted = store().InterruptExpired(job, 1, Ctx(expired_at));
  ASSERT_TRUE(interrupted.ok()) << interrupted.status();
  EXPECT_EQ(interrupted->state, JobState::kInterrupted);
  EXPECT_THAT(interrupted->message, HasSubstr("expired"));
  // Resume: back to the queue, claimed again on the same station with a new epoch.
  ASSERT_TRUE(
      store().TransitionJob(job, std::nullopt, JobState::kQueued, "resume", Ctx(expired_at)).ok());
  auto again = Claim(store(), expired_at + 1, "w2");
  ASSERT_TRUE(again.ok() && again->has_value());
  EXPECT_EQ((*again)->job.epoch, 2);
  EXPECT_EQ((*again)->job.attempts, 2);
  EXPECT_EQ((*again)->station.id, "rt1");
  // Every write from the old epoch is rejected; the new one's are accepted.
  const Context later = Ctx(expired_at + 2);
  EXPECT_EQ(store().PutJobStep({job, 0, StepState::kDone, "", "", 0}, old, later).code(),
            StatusCode::kAborted);
  EXPECT_EQ(store().TransitionJob(job, old, JobState::kAnalyzing, "", later).status().code(),
            StatusCode::kAborted);
  NewResult r{job, dut, "{}", "0.1.0", "CERT-rt1", {}, {}, true, std::nullopt, {}};
  EXPECT_EQ(store().AddResult(r, old, later).status().code(), StatusCode::kAborted);
  EXPECT_EQ(store().AddResult(r, std::nullopt, later).status().code(),
            StatusCode::kFailedPrecondition);
  const JobFence cur = (*again)->fence();
  EXPECT_TRUE(store().PutJobStep({job, 0, StepState::kDone, "", "step 0", 0}, cur, later).ok());
  EXPECT_TRUE(store().AddResult(r, cur, later).ok());
  EXPECT_EQ(store().ListJobSteps(job)->size(), 1u);
  EXPECT_EQ(store().ListResultsForJob(job)->size(), 1u);
}

TEST_P(StoreTest, InvalidTransitionsAreRejected) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"allan_variance"});
  const std::int64_t job = Submit(dut, "r1", "allan_variance", 0, kT0);
  const Context ctx = Ctx(kT0 + 1);
  for (JobState to :
       {JobState::kRunning, JobState::kAnalyzing, JobState::kCompleted, JobState::kInterrupted}) {
    EXPECT_EQ(store().TransitionJob(job, std::nullopt, to, "", ctx).status().code(),
              StatusCode::kFailedPrecondition)
        << JobStateName(to);
  }
  auto c = Claim(store(), kT0 + 2);
  ASSERT_TRUE(c.ok() && c->has_value());
  const JobFence f = (*c)->fence();
  const Status skip = store().TransitionJob(job, f, JobState::kCompleted, "", ctx).status();
  EXPECT_EQ(skip.code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(skip.message(), HasSubstr("cannot go from running to completed"));
  // A leased job needs the fence even for a valid transition.
  EXPECT_EQ(store().TransitionJob(job, std::nullopt, JobState::kFailed, "", ctx).status().code(),
            StatusCode::kAborted);
  auto failed = store().TransitionJob(job, f, JobState::kFailed, "table fault: axis 0", ctx);
  ASSERT_TRUE(failed.ok());
  EXPECT_EQ(failed->message, "table fault: axis 0");
  EXPECT_TRUE(failed->lease_owner.empty());
  EXPECT_EQ(store().TransitionJob(job, std::nullopt, JobState::kQueued, "", ctx).status().code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(store().RequestCancel(job, ctx).status().code(), StatusCode::kFailedPrecondition);
}

TEST_P(StoreTest, CancelQueuedAtOnceAndRunningByRequest) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"allan_variance"});
  const std::int64_t running = Submit(dut, "r1", "allan_variance", 1, kT0);
  const std::int64_t queued = Submit(dut, "r2", "allan_variance", 0, kT0);
  auto c = Claim(store(), kT0 + 1);
  ASSERT_TRUE(c.ok() && c->has_value());
  EXPECT_EQ(store().RequestCancel(queued, Ctx(kT0 + 2))->state, JobState::kCancelled);
  auto req = store().RequestCancel(running, Ctx(kT0 + 3));
  ASSERT_TRUE(req.ok());
  EXPECT_EQ(req->state, JobState::kRunning);
  EXPECT_EQ(req->cancel_requested_at_us, kT0 + 3);
  EXPECT_EQ(
      store().TransitionJob(running, (*c)->fence(), JobState::kCancelled, "", Ctx(kT0 + 4))->state,
      JobState::kCancelled);
}

TEST_P(StoreTest, LifecycleCheckpointsStepsAndStoresTheResult) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"rate_scale_factor"});
  const std::int64_t job = Submit(dut, "r1", "rate_scale_factor", 0, kT0);
  auto c = Claim(store(), kT0 + 1);
  ASSERT_TRUE(c.ok() && c->has_value());
  const JobFence f = (*c)->fence();
  auto blob = store().PutBlob("step 0 samples", Ctx(kT0 + 2));
  ASSERT_TRUE(blob.ok());
  ASSERT_TRUE(store().PutJobStep({job, 0, StepState::kRunning, "", "", 0}, f, Ctx(kT0 + 2)).ok());
  ASSERT_TRUE(
      store().PutJobStep({job, 0, StepState::kDone, blob->hash, "", 0}, f, Ctx(kT0 + 3)).ok());
  EXPECT_EQ(
      store()
          .PutJobStep({job, 1, StepState::kDone, std::string(64, 'a'), "", 0}, f, Ctx(kT0 + 3))
          .code(),
      StatusCode::kNotFound);
  auto steps = store().ListJobSteps(job);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 1u);  // the failed step 1 left no row
  EXPECT_EQ((*steps)[0].state, StepState::kDone);
  EXPECT_EQ((*steps)[0].raw_blob_hash, blob->hash);
  EXPECT_EQ((*steps)[0].updated_at_us, kT0 + 3);
  ASSERT_TRUE(store().TransitionJob(job, f, JobState::kAnalyzing, "", Ctx(kT0 + 4)).ok());
  NewResult r{job,
              dut,
              R"({"k1":1.0})",
              "0.1.0",
              "CERT-rt1",
              {blob->hash},
              {{"scale_factor_ppm", 80.0, "ppm", -50.0, 50.0, false}},
              false,
              std::nullopt,
              {{"scale_factor_ppm", 80.0, "ppm", 2.0, kT0 + 3}}};
  auto stored = store().AddResult(r, f, Ctx(kT0 + 5));
  ASSERT_TRUE(stored.ok()) << stored.status();
  // Out of spec is a completed job with a FAIL verdict.
  auto done = store().TransitionJob(job, f, JobState::kCompleted, "", Ctx(kT0 + 6));
  ASSERT_TRUE(done.ok());
  EXPECT_EQ(done->state, JobState::kCompleted);
  EXPECT_FALSE(store().GetResult(stored->id)->r.pass);
  auto ready = store().Readiness(kT0 + 7);
  ASSERT_TRUE(ready.ok());
  EXPECT_TRUE((*ready)[0].free);
  EXPECT_TRUE((*ready)[0].certified);
  EXPECT_EQ((*ready)[0].reason, "");
  // Every state change and mutating call on the job is in the audit log, in order.
  std::vector<std::string> job_actions;
  auto audit = store().ListAudit(0, 1000);
  ASSERT_TRUE(audit.ok());
  for (const AuditEntry& e : *audit) {
    if (e.entity_type == "job" && e.entity_id == std::to_string(job)) {
      job_actions.push_back(e.action);
    }
  }
  EXPECT_EQ(job_actions,
            (std::vector<std::string>{"submit_job", "claim_job", "put_job_step", "put_job_step",
                                      "transition_job", "transition_job"}));
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

// The job's states in its audit entries, in order ("submit_job" has none).
std::vector<std::string> JobStates(Store& s, std::int64_t job) {
  std::vector<std::string> out;
  const Result<std::vector<AuditEntry>> audit = s.ListAudit(0, 1000);
  EXPECT_TRUE(audit.ok()) << audit.status();
  if (!audit.ok()) return out;
  for (const AuditEntry& e : *audit) {
    if (e.entity_type != "job" || e.entity_id != std::to_string(job)) continue;
    const auto d = nlohmann::json::parse(e.details_json, nullptr, false);
    if (d.is_object() && d.contains("to")) out.push_back(d["to"].get<std::string>());
  }
  return out;
}

TEST_P(StoreTest, CompleteJobStoresTheResultAndCompletesInOneTransaction) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"rate_scale_factor"});
  const std::int64_t job = Submit(dut, "r1", "rate_scale_factor", 0, kT0);
  auto c = Claim(store(), kT0 + 1);
  ASSERT_TRUE(c.ok() && c->has_value());
  const JobFence f = (*c)->fence();
  NewResult r;
  r.job_id = job;
  r.dut_id = dut;
  r.software_version = "0.1.0";
  r.reference_certificate = "CERT-rt1";
  r.pass = true;
  r.metrics = {{"rate.bias", 0.5, "mV", 0.01, kT0 + 2}};
  // Still running: the transition to completed is refused, and so is the result with it.
  auto early = store().CompleteJob(r, f, "PASS", Ctx(kT0 + 2));
  EXPECT_EQ(early.status().code(), StatusCode::kFailedPrecondition) << early.status();
  EXPECT_TRUE(store().ListResultsForJob(job)->empty());
  EXPECT_EQ(store().GetJob(job)->state, JobState::kRunning);
  ASSERT_TRUE(store().TransitionJob(job, f, JobState::kAnalyzing, "", Ctx(kT0 + 3)).ok());
  // A stale fence: ABORTED, nothing stored.
  JobFence stale = f;
  stale.epoch += 1;
  EXPECT_EQ(store().CompleteJob(r, stale, "PASS", Ctx(kT0 + 4)).status().code(),
            StatusCode::kAborted);
  EXPECT_TRUE(store().ListResultsForJob(job)->empty());
  auto done = store().CompleteJob(r, f, "PASS", Ctx(kT0 + 5));
  ASSERT_TRUE(done.ok()) << done.status();
  const Job j = *store().GetJob(job);
  EXPECT_EQ(j.state, JobState::kCompleted);
  EXPECT_EQ(j.message, "PASS");
  ASSERT_EQ(store().ListResultsForJob(job)->size(), 1u);
  EXPECT_EQ(store().ListResultsForJob(job)->at(0).id, done->id);
  // A result without its job, or a correction, is not a job's end.
  NewResult bad = r;
  bad.job_id = 0;
  EXPECT_EQ(store().CompleteJob(bad, f, "PASS", Ctx(kT0 + 6)).status().code(),
            StatusCode::kInvalidArgument);
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

TEST_P(StoreTest, AJobHasOneResultAndACorrectionSupersedesIt) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"rate_scale_factor"});
  const std::int64_t job = Submit(dut, "r1", "rate_scale_factor", 0, kT0);
  auto c = Claim(store(), kT0 + 1);
  ASSERT_TRUE(c.ok() && c->has_value());
  const JobFence f = (*c)->fence();
  NewResult r;
  r.job_id = job;
  r.dut_id = dut;
  r.software_version = "0.1.0";
  r.reference_certificate = "CERT-rt1";
  r.pass = true;
  auto first = store().AddResult(r, f, Ctx(kT0 + 2));
  ASSERT_TRUE(first.ok()) << first.status();
  auto second = store().AddResult(r, f, Ctx(kT0 + 3));
  EXPECT_EQ(second.status().code(), StatusCode::kAlreadyExists) << second.status();
  EXPECT_THAT(second.status().message(), HasSubstr("has a result already"));
  r.supersedes = first->id;
  auto correction = store().AddResult(r, std::nullopt, Ctx(kT0 + 4));
  ASSERT_TRUE(correction.ok()) << correction.status();
  EXPECT_EQ(store().ListResultsForJob(job)->size(), 2u);
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

TEST_P(StoreTest, HandBackAndRequeueAreOneTransactionEach) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"allan_variance"});
  const std::int64_t job = Submit(dut, "r1", "allan_variance", 0, kT0);
  auto c = Claim(store(), kT0 + 1);
  ASSERT_TRUE(c.ok() && c->has_value());
  JobFence stale = (*c)->fence();
  stale.epoch += 1;
  EXPECT_EQ(store().HandBackJob(job, stale, "stop", "queued", Ctx(kT0 + 2)).status().code(),
            StatusCode::kAborted);
  EXPECT_EQ(store().GetJob(job)->state, JobState::kRunning);
  auto back = store().HandBackJob(job, (*c)->fence(), "the server stopped",
                                  "queued to resume at its next unfinished step", Ctx(kT0 + 2));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->state, JobState::kQueued);
  EXPECT_EQ(back->message, "queued to resume at its next unfinished step");
  EXPECT_EQ(back->station_id, "rt1");  // it resumes on its station
  EXPECT_EQ(JobStates(store(), job),
            (std::vector<std::string>{"running", "interrupted", "queued"}));
  // Expired lease: interrupted and queued again at once.
  auto again = Claim(store(), kT0 + 3);
  ASSERT_TRUE(again.ok() && again->has_value());
  const std::int64_t epoch = (*again)->job.epoch;
  EXPECT_EQ(store().RequeueExpired(job, epoch, "resume", Ctx(kT0 + 4)).status().code(),
            StatusCode::kFailedPrecondition);  // the lease is still valid
  EXPECT_EQ(store().RequeueExpired(job, epoch + 1, "resume", Ctx(kT0 + 4 + kLease)).status().code(),
            StatusCode::kAborted);
  auto requeued = store().RequeueExpired(job, epoch, "resume", Ctx(kT0 + 4 + kLease));
  ASSERT_TRUE(requeued.ok()) << requeued.status();
  EXPECT_EQ(requeued->state, JobState::kQueued);
  EXPECT_EQ(requeued->message, "resume");
  EXPECT_EQ(JobStates(store(), job),
            (std::vector<std::string>{"running", "interrupted", "queued", "running", "interrupted",
                                      "queued"}));
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

TEST_P(StoreTest, ConcurrentClaimsNeverShareAJob) {
  constexpr int kStations = 12;
  for (int i = 0; i < kStations; ++i) MakeStation(Name("s", i), {"allan_variance"});
  for (int i = 0; i < kStations + 4; ++i) {
    Submit(MakeDut(Name("SN", i)), Name("r", i), "allan_variance", 0, kT0 + i);
  }
  std::vector<std::int64_t> claimed[2];
  std::vector<std::string> stations[2];
  auto worker = [&](int w) {
    while (true) {
      auto c = Claim(store(), kT0 + 100, Name("w", w));
      if (!c.ok() || !c->has_value()) break;
      claimed[w].push_back((*c)->job.id);
      stations[w].push_back((*c)->station.id);
    }
  };
  std::thread t0(worker, 0), t1(worker, 1);
  t0.join();
  t1.join();
  std::set<std::int64_t> jobs(claimed[0].begin(), claimed[0].end());
  jobs.insert(claimed[1].begin(), claimed[1].end());
  std::set<std::string> used(stations[0].begin(), stations[0].end());
  used.insert(stations[1].begin(), stations[1].end());
  EXPECT_EQ(claimed[0].size() + claimed[1].size(), static_cast<std::size_t>(kStations));
  EXPECT_EQ(jobs.size(), static_cast<std::size_t>(kStations));  // no job twice
  EXPECT_EQ(used.size(), static_cast<std::size_t>(kStations));  // no station twice
}

}  // namespace
}  // namespace gyrocal::storage::testing
