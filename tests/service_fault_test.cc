// Faults injected into a running job through the simulator's admin registers (docs/
// modbus-register-map.md §6), with `gyrocal sim` and `gyrocal serve` as real processes:
// a dropped Modbus connection and a sample gap are retried and the job completes; a table
// fault that persists fails the job with a message naming the station and the fault, and
// the table ends stopped. The server runs a short retry policy (3 attempts, backoff capped
// at 0.5 s) so every test stays well under a minute.
#include <gtest/gtest.h>
#include <signal.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <thread>

#include "gyrocal/common/clock.h"
#include "tests/service_harness.h"

namespace gyrocal::testing {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

// At 20x a one-revolution step at 10 deg/s records 36 station s ≈ 1.8 s of wall time from
// the moment the table settles at the rate (~0.03 s after the command): a fault injected as
// soon as the table reports settled lands inside the step's window.
constexpr double kSpeed = 20;
// |rate| of a table at rest after braking: far below 1 deg/s (the settle band is 1 mdeg/s +
// 10 ppm; 0.05 deg/s allows for the cogging ripple of the simulated servo).
constexpr double kRestRateDps = 0.05;
// fog-analog: 6.6 mV/(deg/s) nominal with 200 ppm scale-factor error, 50 ppm asymmetry and a
// cubic sag of 500 ppm at 500 deg/s (≈ 260 ppm at 400 deg/s): |error| < 0.6e-3. Noise is
// negligible (ARW 0.02 deg/√h over 0.9 s ≈ 4e-4 deg/s, 1e-6 of 400 deg/s). 2e-3 is a wide
// margin; data of a table at rest would give a scale factor near 0.
constexpr double kNominalScaleFactor = 6.6, kScaleFactorRelTol = 2e-3;

class ServiceFaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(h_.error().empty()) << h_.error();
    Status st = h_.StartSim(kSpeed);
    ASSERT_TRUE(st.ok()) << st;
    st = h_.StartServer(ServerSettings{});
    ASSERT_TRUE(st.ok()) << st;
    Result<std::string> dut = h_.MakeDut("svc-fog", "FAULT-1");
    ASSERT_TRUE(dut.ok()) << dut.status();
    dut_ = *dut;
  }

  // Submits ±10 deg/s (2 steps) and returns once step 1 runs.
  std::string SubmitAndWaitForStep1(const std::string& request_id) {
    Result<v1::Job> job = h_.SubmitRateJob(dut_, request_id, {10}, 1);
    EXPECT_TRUE(job.ok()) << job.status();
    if (!job.ok()) return "";
    const auto deadline = std::chrono::steady_clock::now() + seconds(20);
    while (std::chrono::steady_clock::now() < deadline) {
      Result<v1::Job> j = h_.GetJob(job->job_id());
      if (j.ok() && j->state() == v1::JOB_STATE_RUNNING && j->progress().step() == 1) {
        return job->job_id();
      }
      std::this_thread::sleep_for(milliseconds(10));
    }
    ADD_FAILURE() << "step 1 never started";
    return "";
  }

  // Returns once the table holds `rate_dps`, settled: the step's command has run and its
  // window, which starts at the first settled sample, is recording.
  void WaitUntilRecordingAt(double rate_dps) {
    const bool recording = SystemClock::Instance().WaitFor(
        [&] {
          Result<hardware::TableStatus> t = h_.ReadTableStatus();
          return t.ok() && t->mode == hardware::TableMode::kRate && t->axes.size() == 1 &&
                 t->axes[0].settled && std::abs(t->axes[0].rate_dps - rate_dps) < 0.1;
        },
        seconds(20), {}, milliseconds(5));
    ASSERT_TRUE(recording) << "the table never settled at " << rate_dps << " deg/s";
  }

  // After the server stopped: the job's step rows.
  std::vector<storage::JobStep> Steps(const std::string& job_id) {
    auto store = h_.OpenStore();
    EXPECT_TRUE(store.ok()) << store.status();
    if (!store.ok()) return {};
    auto steps = (*store)->ListJobSteps(std::stoll(job_id));
    EXPECT_TRUE(steps.ok()) << steps.status();
    return steps.ok() ? *steps : std::vector<storage::JobStep>{};
  }

  void StopServer() {
    Result<ExitInfo> e = h_.StopServer(SIGTERM, seconds(15));
    ASSERT_TRUE(e.ok()) << e.status();
    EXPECT_TRUE(e->ExitedWith(0)) << ::testing::PrintToString(*h_.server());
  }

  ServiceHarness h_;
  std::string dut_;
};

TEST_F(ServiceFaultTest, ConnectionDropMidStepIsRetriedAndTheJobCompletes) {
  const std::string id = SubmitAndWaitForStep1("fault-drop");
  ASSERT_FALSE(id.empty());
  ASSERT_NO_FATAL_FAILURE(WaitUntilRecordingAt(+10));  // step 1: +10 deg/s
  ASSERT_TRUE(h_.WriteAdmin(kAdminDropConnections, {1}).ok());
  Result<v1::Job> j = h_.WaitFinal(id, seconds(40));
  ASSERT_TRUE(j.ok()) << j.status();
  ASSERT_EQ(j->state(), v1::JOB_STATE_COMPLETED) << j->message();
  EXPECT_EQ(j->attempts(), 1);  // retried within the claim, not re-queued
  Result<hardware::TableStatus> t = h_.ReadTableStatus();
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->fault, hardware::FaultCode::kNone) << t->fault_text;
  StopServer();
  const std::vector<storage::JobStep> steps = Steps(id);
  ASSERT_EQ(steps.size(), 2u);
  // Step 1's checkpoint row records the failed attempt: the table stopped when its
  // connection was closed, so the window saw it leave its settled state.
  EXPECT_NE(steps[0].message.find("retried: attempt 1 failed"), std::string::npos)
      << steps[0].message;
  EXPECT_EQ(steps[1].message.find("retried"), std::string::npos) << steps[1].message;
}

TEST_F(ServiceFaultTest, PersistentTableFaultFailsTheJobNamingStationAndFault) {
  const std::string id = SubmitAndWaitForStep1("fault-drive");
  ASSERT_FALSE(id.empty());
  ASSERT_NO_FATAL_FAILURE(WaitUntilRecordingAt(+10));
  constexpr std::uint16_t kDriveFault = 5;  // register map §7
  ASSERT_TRUE(h_.WriteAdmin(kAdminRaiseFault, {kDriveFault}).ok());
  Result<v1::Job> j = h_.WaitFinal(id, seconds(40));
  ASSERT_TRUE(j.ok()) << j.status();
  ASSERT_EQ(j->state(), v1::JOB_STATE_FAILED) << j->message();
  const std::string& msg = j->message();
  EXPECT_NE(msg.find("step 1 of 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("station '" + h_.station_id() + "'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("drive_fault"), std::string::npos) << msg;
  // The first attempt saw the table stop under the window (ABORTED, retried); the retry's
  // command was refused by the faulted table (FAILED_PRECONDITION: final).
  EXPECT_NE(msg.find("earlier: attempt 1 failed: ABORTED"), std::string::npos) << msg;
  // The table ends stopped, in its fault (only reset_fault leaves it).
  Result<hardware::TableStatus> t = h_.ReadTableStatus();
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->mode, hardware::TableMode::kFault) << hardware::TableModeName(t->mode);
  EXPECT_EQ(t->fault, hardware::FaultCode::kDriveFault);
  ASSERT_EQ(t->axes.size(), 1u);
  EXPECT_LT(std::abs(t->axes[0].rate_dps), kRestRateDps);  // "at rest" (register map §7)
  StopServer();
  const std::vector<storage::JobStep> steps = Steps(id);
  ASSERT_EQ(steps.size(), 1u);
  EXPECT_EQ(steps[0].state, storage::StepState::kFailed);
  EXPECT_EQ(steps[0].message, msg);
}

TEST_F(ServiceFaultTest, SampleGapIsRetriedAsDataLossAndTheJobCompletes) {
  const std::string id = SubmitAndWaitForStep1("fault-gap");
  ASSERT_FALSE(id.empty());
  ASSERT_NO_FATAL_FAILURE(WaitUntilRecordingAt(+10));
  // Drop the next 3 sample blocks (u32 at 904–905, high word first).
  ASSERT_TRUE(h_.WriteAdmin(kAdminDropBlocks, {0, 3}).ok());
  Result<v1::Job> j = h_.WaitFinal(id, seconds(40));
  ASSERT_TRUE(j.ok()) << j.status();
  // job_engine.h: DATA_LOSS is retried (the step is repeatable); the job completes.
  ASSERT_EQ(j->state(), v1::JOB_STATE_COMPLETED) << j->message();
  StopServer();
  const std::vector<storage::JobStep> steps = Steps(id);
  ASSERT_EQ(steps.size(), 2u);
  const std::string& note = steps[0].message;
  EXPECT_NE(note.find("attempt 1 failed: DATA_LOSS"), std::string::npos) << note;
  EXPECT_NE(note.find("3 sample block(s) lost"), std::string::npos) << note;
}

// The station itself dies mid-job (kill -9 of `gyrocal sim` in step 2) and comes back on
// the same port: its table and its stream are new. The step in progress is retried on the new
// station (reconnect; a new DDS session is no loss before a window), the job completes,
// and the result warns that its steps came from two stream sessions: a DUT power-cycled
// with its station would have a new turn-on bias.
TEST_F(ServiceFaultTest, AStationRestartedMidJobIsRetriedAndTheResultSaysSo) {
  const std::string id = SubmitAndWaitForStep1("fault-restart");
  ASSERT_FALSE(id.empty());
  // Step 1 must be checkpointed from the first station: kill inside step 2's window.
  const auto deadline = std::chrono::steady_clock::now() + seconds(20);
  while (true) {
    Result<v1::Job> j = h_.GetJob(id);
    ASSERT_TRUE(j.ok()) << j.status();
    if (j->progress().step() == 2) break;
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "step 2 never started";
    std::this_thread::sleep_for(milliseconds(10));
  }
  ASSERT_NO_FATAL_FAILURE(WaitUntilRecordingAt(-10));  // step 2: −10 deg/s
  ASSERT_TRUE(h_.sim()->Signal(SIGKILL));
  ASSERT_TRUE(h_.sim()->WaitExit(seconds(10)).has_value());
  Status st = h_.StartSim(kSpeed, h_.modbus_port());
  ASSERT_TRUE(st.ok()) << st;
  Result<v1::Job> j = h_.WaitFinal(id, seconds(40));
  ASSERT_TRUE(j.ok()) << j.status();
  ASSERT_EQ(j->state(), v1::JOB_STATE_COMPLETED) << j->message();
  v1::GetResultRequest gr;
  gr.set_result_id(j->result_id());
  v1::Result r;
  ASSERT_TRUE(h_.results().GetResult(h_.Ctx(ServiceHarness::kQa).get(), gr, &r).ok());
  const nlohmann::json a = nlohmann::json::parse(r.analysis_json());
  ASSERT_TRUE(a.contains("warnings")) << r.analysis_json();
  bool said = false;
  for (const auto& w : a.at("warnings")) {
    said |= w.get<std::string>().find("sample stream restarted between steps 1 → 2") !=
            std::string::npos;
  }
  EXPECT_TRUE(said) << a.at("warnings").dump();
  // The scale factor is still the gyro's: both stations run the same seeded DUT.
  for (const v1::Metric& m : r.metrics()) {
    if (m.metric() == "rate.scale_factor") {
      EXPECT_NEAR(m.quantity().value() / kNominalScaleFactor - 1, 0, kScaleFactorRelTol);
    }
  }
  StopServer();
}

// A connection dropped while the table still ramps to its rate: the controller stops the
// table, which then settles at rest. The window must not record that rest as the commanded
// rate (it did before procedure.cc checked the table's mode after the window: the job
// completed PASS with a scale factor of ~1e-6 mV/(deg/s)).
TEST(ServiceFaultSettleTest, ConnectionDropBeforeTheWindowIsRetriedNotRecordedAtRest) {
  ServiceHarness h;
  ASSERT_TRUE(h.error().empty()) << h.error();
  // At 5x the ramp to 400 deg/s (0.8 station s at 500 deg/s²) plus the 0.5 s settle time
  // last ~0.26 s of wall time: ample for the test to see "rate mode, not settled".
  ASSERT_TRUE(h.StartSim(5).ok());
  Status st = h.StartServer(ServerSettings{});
  ASSERT_TRUE(st.ok()) << st;
  Result<std::string> dut = h.MakeDut("svc-fog", "SETTLE-1");
  ASSERT_TRUE(dut.ok()) << dut.status();
  Result<v1::Job> job = h.SubmitRateJob(*dut, "fault-settle", {400}, 1);
  ASSERT_TRUE(job.ok()) << job.status();
  const auto deadline = std::chrono::steady_clock::now() + seconds(20);
  while (true) {
    Result<hardware::TableStatus> t = h.ReadTableStatus();
    ASSERT_TRUE(t.ok()) << t.status();
    if (t->mode == hardware::TableMode::kRate && !t->axes.at(0).settled) break;
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "the table never ramped";
  }
  ASSERT_TRUE(h.WriteAdmin(kAdminDropConnections, {1}).ok());
  Result<v1::Job> j = h.WaitFinal(job->job_id(), seconds(40));
  ASSERT_TRUE(j.ok()) << j.status();
  ASSERT_EQ(j->state(), v1::JOB_STATE_COMPLETED) << j->message();
  v1::GetResultRequest gr;
  gr.set_result_id(j->result_id());
  v1::Result r;
  ASSERT_TRUE(h.results().GetResult(h.Ctx(ServiceHarness::kQa).get(), gr, &r).ok());
  double sf = 0;
  for (const v1::Metric& m : r.metrics()) {
    if (m.metric() == "rate.scale_factor") sf = m.quantity().value();
  }
  EXPECT_NEAR(sf, kNominalScaleFactor, kNominalScaleFactor * kScaleFactorRelTol);
  ASSERT_TRUE(h.StopServer(SIGTERM, seconds(15)).ok());
  auto store = h.OpenStore();
  ASSERT_TRUE(store.ok()) << store.status();
  auto steps = (*store)->ListJobSteps(std::stoll(job->job_id()));
  ASSERT_TRUE(steps.ok()) << steps.status();
  ASSERT_EQ(steps->size(), 2u);
  // The window's own rows show it (the first settled row is in mode idle, not rate:
  // "the table left rate mode at t = ..."), or the check after the window does (by the
  // table's mode, or by its status read failing on the dropped link when the heartbeat had
  // not noticed the drop yet).
  const std::string& note = (*steps)[0].message;
  EXPECT_NE(note.find("(retried: attempt 1 failed: "), std::string::npos) << note;
  EXPECT_TRUE(note.find("the table left rate mode") != std::string::npos ||
              note.find("connection closed, will reconnect") != std::string::npos)
      << note;
}

}  // namespace
}  // namespace gyrocal::testing
