// `gyrocal serve` killed with SIGKILL in the middle of a job, then restarted on the same data
// directory: the table stops when its owner vanishes, the job resumes at its next unfinished
// step reusing the checkpointed steps, and nothing committed before the kill is lost.
// Real processes (gyrocal sim + gyrocal serve), real SQLite, loopback only.
#include <gtest/gtest.h>
#include <signal.h>

#include <cmath>
#include <map>
#include <thread>

#include "tests/run_process.h"
#include "tests/service_harness.h"

namespace gyrocal::testing {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

// Simulated seconds per wall second. At 20x a 10 deg/s revolution (36 station s) runs ~1.8 s,
// long enough to kill the server reliably inside a step.
constexpr double kSpeed = 20;
// |rate| of a table at rest after braking: far below 1 deg/s (the settle band is 1 mdeg/s +
// 10 ppm; 0.05 deg/s allows for the cogging ripple of the simulated servo).
constexpr double kRestRateDps = 0.05;

TEST(ServiceCrashTest, KillNineMidJobResumesFromCheckpointsAndLosesNothing) {
  ServiceHarness h;
  ASSERT_TRUE(h.error().empty()) << h.error();
  ASSERT_TRUE(h.StartSim(kSpeed).ok());
  ServerSettings settings;
  settings.lease_s = 3;  // a crashed owner's job is handed back ~3 s after its last renewal
  Status st = h.StartServer(settings);
  ASSERT_TRUE(st.ok()) << st;
  Result<std::string> dut = h.MakeDut("svc-fog", "CRASH-1");
  ASSERT_TRUE(dut.ok()) << dut.status();

  // A first job runs to its end: its result and blobs must survive the crash.
  Result<v1::Job> first = h.SubmitRateJob(*dut, "crash-first", {100}, 1);
  ASSERT_TRUE(first.ok()) << first.status();
  Result<v1::Job> first_done = h.WaitFinal(first->job_id(), seconds(30));
  ASSERT_TRUE(first_done.ok()) << first_done.status();
  ASSERT_EQ(first_done->state(), v1::JOB_STATE_COMPLETED) << first_done->message();
  v1::GetResultRequest gr;
  gr.set_result_id(first_done->result_id());
  v1::Result first_result;
  ASSERT_TRUE(h.results().GetResult(h.Ctx(ServiceHarness::kQa).get(), gr, &first_result).ok());
  ASSERT_EQ(first_result.raw_data_sha256_size(), 2);

  // The job to crash: ±10, ±20, ±30 deg/s, one revolution each = 6 steps.
  Result<v1::Job> job = h.SubmitRateJob(*dut, "crash-second", {10, 20, 30}, 1);
  ASSERT_TRUE(job.ok()) << job.status();
  const std::int64_t job_id = std::stoll(job->job_id());
  constexpr int kSteps = 6;
  // Wait until step 3 runs (steps 1 and 2 checkpointed), then kill -9.
  const auto deadline = std::chrono::steady_clock::now() + seconds(30);
  v1::Job seen;
  while (true) {
    Result<v1::Job> j = h.GetJob(job->job_id());
    ASSERT_TRUE(j.ok()) << j.status();
    seen = *j;
    if (seen.state() == v1::JOB_STATE_RUNNING && seen.progress().step() >= 3) break;
    ASSERT_FALSE(IsFinal(seen.state())) << "the job ended before the kill: " << seen.message();
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "step 3 never started";
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_EQ(seen.progress().steps(), kSteps);
  Result<ExitInfo> killed = h.StopServer(SIGKILL, seconds(10));
  ASSERT_TRUE(killed.ok()) << killed.status();
  EXPECT_EQ(killed->term_signal, SIGKILL);

  // The table's owner vanished: the kernel closed its Modbus connection, and a controller that
  // loses its last client while moving stops the table (register map §8). It must come to rest
  // (stopping → idle) without a fault, well before the 1 s heartbeat watchdog would matter.
  hardware::TableStatus table;
  const auto stop_deadline = std::chrono::steady_clock::now() + seconds(10);
  while (true) {
    Result<hardware::TableStatus> t = h.ReadTableStatus();
    ASSERT_TRUE(t.ok()) << t.status();
    table = *t;
    if (table.mode != hardware::TableMode::kStopping && table.mode != hardware::TableMode::kRate)
      break;
    ASSERT_LT(std::chrono::steady_clock::now(), stop_deadline)
        << "the table still moves after its owner died";
    std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_EQ(table.mode, hardware::TableMode::kIdle) << hardware::TableModeName(table.mode);
  EXPECT_EQ(table.fault, hardware::FaultCode::kNone) << table.fault_text;
  ASSERT_EQ(table.axes.size(), 1u);
  EXPECT_LT(std::abs(table.axes[0].rate_dps), kRestRateDps);

  // What the crash left in the store (no server runs on it now).
  std::map<int, storage::JobStep> pre_kill;
  storage::Job before;
  {
    auto store = h.OpenStore();
    ASSERT_TRUE(store.ok()) << store.status();
    Result<storage::Job> j = (*store)->GetJob(job_id);
    ASSERT_TRUE(j.ok()) << j.status();
    before = *j;
    EXPECT_EQ(before.state, storage::JobState::kRunning);  // nobody could write the interrupt
    auto steps = (*store)->ListJobSteps(job_id);
    ASSERT_TRUE(steps.ok()) << steps.status();
    for (const storage::JobStep& s : *steps) {
      EXPECT_EQ(s.state, storage::StepState::kDone) << s.message;
      EXPECT_TRUE((*store)->GetBlob(s.raw_blob_hash).ok()) << s.raw_blob_hash;
      pre_kill[s.index] = s;
    }
    ASSERT_GE(pre_kill.size(), 2u);
    ASSERT_LT(pre_kill.size(), static_cast<std::size_t>(kSteps));
    for (int i = 0; i < static_cast<int>(pre_kill.size()); ++i) ASSERT_TRUE(pre_kill.count(i));
    for (const std::string& hash : first_result.raw_data_sha256()) {
      EXPECT_TRUE((*store)->GetBlob(hash).ok()) << hash;
    }
    EXPECT_TRUE((*store)->GetResult(std::stoll(first_result.result_id())).ok());
  }

  // Restart at once, inside the dead owner's lease (as a supervisor would): the engine hands
  // the job back when the lease expires and resumes it at its next unfinished step.
  st = h.StartServer(settings);
  ASSERT_TRUE(st.ok()) << st;
  Result<v1::Job> done = h.WaitFinal(job->job_id(), seconds(40));
  ASSERT_TRUE(done.ok()) << done.status() << "\nserver: " << h.server()->err();
  ASSERT_EQ(done->state(), v1::JOB_STATE_COMPLETED) << done->message();
  EXPECT_EQ(done->attempts(), before.attempts + 1);  // one more claim
  gr.set_result_id(done->result_id());
  v1::Result result;
  ASSERT_TRUE(h.results().GetResult(h.Ctx(ServiceHarness::kQa).get(), gr, &result).ok());
  ASSERT_EQ(result.raw_data_sha256_size(), kSteps);
  for (const auto& [index, step] : pre_kill) {
    EXPECT_EQ(result.raw_data_sha256(index), step.raw_blob_hash) << "step " << index + 1;
  }
  // The first result is still there, unchanged.
  gr.set_result_id(first_result.result_id());
  v1::Result again;
  ASSERT_TRUE(h.results().GetResult(h.Ctx(ServiceHarness::kQa).get(), gr, &again).ok());
  EXPECT_EQ(again.SerializeAsString(), first_result.SerializeAsString());

  Result<ExitInfo> stopped = h.StopServer(SIGTERM, seconds(15));
  ASSERT_TRUE(stopped.ok()) << stopped.status();
  EXPECT_TRUE(stopped->ExitedWith(0)) << stopped->exit_code << " " << stopped->term_signal;

  {
    auto store = h.OpenStore();
    ASSERT_TRUE(store.ok()) << store.status();
    Result<storage::Job> j = (*store)->GetJob(job_id);
    ASSERT_TRUE(j.ok()) << j.status();
    EXPECT_EQ(j->epoch, before.epoch + 1);
    // The checkpoints committed before the kill were reused, not measured again.
    auto steps = (*store)->ListJobSteps(job_id);
    ASSERT_TRUE(steps.ok()) << steps.status();
    ASSERT_EQ(steps->size(), static_cast<std::size_t>(kSteps));
    for (const storage::JobStep& s : *steps) {
      EXPECT_EQ(s.state, storage::StepState::kDone);
      if (auto it = pre_kill.find(s.index); it != pre_kill.end()) {
        EXPECT_EQ(s.raw_blob_hash, it->second.raw_blob_hash) << "step " << s.index + 1;
        EXPECT_EQ(s.updated_at_us, it->second.updated_at_us) << "step " << s.index + 1;
      }
    }
    // running (dead owner) → interrupted → queued → running → analyzing → completed.
    const std::vector<std::string> history = JobStateHistory(**store, job_id);
    std::string joined;
    for (const std::string& s : history) joined += s + " ";
    const std::vector<std::string> tail = {"running", "interrupted", "queued",
                                           "running", "analyzing",   "completed"};
    ASSERT_GE(history.size(), tail.size()) << joined;
    EXPECT_TRUE(std::equal(tail.begin(), tail.end(), history.end() - tail.size())) << joined;
  }

  const ProcessResult verify =
      RunProcess(GYROCAL_BINARY, {"verify", "--data-dir", h.data_dir()}, seconds(60));
  EXPECT_TRUE(verify.ExitedWith(0)) << ::testing::PrintToString(verify);
}

}  // namespace
}  // namespace gyrocal::testing
