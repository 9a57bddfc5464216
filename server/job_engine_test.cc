// The job engine against a real SQLite store and a simulated station over loopback Modbus
// and DDS. Time is a ManualClock; the table's own clock runs at `speed` × real time.
#include "gyrocal/server/job_engine.h"
#include "gyrocal/testing/files.h"

#include <gtest/gtest.h>

#include <stdlib.h>
#include <unistd.h>
#include <cerrno>

#include <atomic>
#include <filesystem>
#include <functional>
#include <thread>

#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/server/step_codec.h"
#include "gyrocal/sim/presets.h"
#include "gyrocal/sim/sim_station.h"
#include "gyrocal/storage/sqlite_store.h"
#include "server/test_rig.h"

namespace gyrocal::server {
namespace {

using storage::JobState;
constexpr std::int64_t kStartUs = 1'800'000'000'000'000;  // 2027-01-15
constexpr std::int64_t kDayUs = 86'400'000'000;

// Non-owning adapters so the engine's factories can hand out the rig's hardware.
class BorrowedTable final : public hardware::Turntable {
 public:
  explicit BorrowedTable(hardware::Turntable& t) : t_(t) {}
  Result<hardware::Capabilities> GetCapabilities() override { return t_.GetCapabilities(); }
  Result<hardware::TableStatus> ReadStatus() override { return t_.ReadStatus(); }
  Status MoveTo(const hardware::MoveToCommand& c) override { return t_.MoveTo(c); }
  Status HoldRate(const hardware::HoldRateCommand& c) override { return t_.HoldRate(c); }
  Status Sine(const hardware::SineCommand& c) override { return t_.Sine(c); }
  Status Shock(const hardware::ShockCommand& c) override { return t_.Shock(c); }
  Status Stop() override { return t_.Stop(); }
  Status EmergencyStop() override { return t_.EmergencyStop(); }
  Status ResetFault() override { return t_.ResetFault(); }

 private:
  hardware::Turntable& t_;
};

// `on_block` (when set) sees the count of blocks returned since the last DiscardBacklog,
// i.e. within the current window.
class BorrowedAcquisition final : public hardware::Acquisition {
 public:
  BorrowedAcquisition(hardware::Acquisition& a, bool fail, const std::function<void(int)>& on_block)
      : a_(a), fail_(fail), on_block_(on_block) {}
  Result<hardware::SampleBlock> Next(std::chrono::milliseconds timeout) override {
    if (fail_) return DataLossError("injected: 200 samples lost");
    Result<hardware::SampleBlock> b = a_.Next(timeout);
    if (b.ok() && on_block_) on_block_(++in_window_);
    return b;
  }
  void DiscardBacklog() override {
    in_window_ = 0;
    a_.DiscardBacklog();
  }

 private:
  hardware::Acquisition& a_;
  bool fail_;
  const std::function<void(int)>& on_block_;
  int in_window_ = 0;
};

// Counts RunStep calls of the real procedure; `before` (when set) runs first.
class CountingProcedure final : public Procedure {
 public:
  CountingProcedure(std::unique_ptr<Procedure> p, std::atomic<int>& n,
                    const std::function<void(int)>& before, const std::function<Status(int)>& fail)
      : p_(std::move(p)), n_(n), before_(before), fail_(fail) {}
  std::string_view type() const override { return p_->type(); }
  const std::vector<StepPlan>& steps() const override { return p_->steps(); }
  Result<StepData> RunStep(int index, ProcedureContext& ctx) override {
    ++n_;
    if (before_) before_(index);
    if (fail_) GYROCAL_RETURN_IF_ERROR(fail_(index));
    return p_->RunStep(index, ctx);
  }
  Result<ProcedureOutput> Analyze(const std::vector<StepData>& s) const override {
    return p_->Analyze(s);
  }
  bool uses_dut_noise() const override { return p_->uses_dut_noise(); }
  Result<ProcedureOutput> AnalyzeWithDut(const std::vector<StepData>& s,
                                         const DutContext& dut) const override {
    return p_->AnalyzeWithDut(s, dut);
  }

 private:
  std::unique_ptr<Procedure> p_;
  std::atomic<int>& n_;
  const std::function<void(int)>& before_;
  const std::function<Status(int)>& fail_;
};

class JobEngineTest : public ::testing::Test {
 protected:
  // The gyro on the station and the job types the station runs (a derived fixture mounts
  // another one).
  virtual const char* DutPreset() const { return "fog-analog"; }
  virtual std::vector<std::string> JobTypes() const { return {"rate_scale_factor"}; }

  void SetUp() override {
    storage::SqliteStoreOptions so;
    so.blob_fault = [this](std::string_view call, const std::string& path) {
      return blob_fault_ ? blob_fault_(call, path) : 0;
    };
    auto s = storage::OpenSqliteStore(scratch_.path(), std::move(so));
    ASSERT_TRUE(s.ok()) << s.status();
    store_ = *std::move(s);

    sim::SimStationConfig c = testing::RateTableConfig(
        testing::StationId("engine") + "_" + std::to_string(++seq_), 200, 400);
    const hardware::Capabilities& caps = c.table.table.capabilities;
    auto acq = hardware::DdsAcquisition::Create(c.id);
    ASSERT_TRUE(acq.ok()) << acq.status();
    acq_ = *std::move(acq);
    sim::GyroErrorParams dut = *sim::GyroPreset(DutPreset());
    dut.sample_rate_hz = 200;
    auto st = sim::SimStation::Start(c, *sim::MakeSingleAxisGyroDut(dut, {}, 2, 17));
    ASSERT_TRUE(st.ok()) << st.status();
    sim_ = *std::move(st);
    hardware::ModbusTurntableOptions mo;
    mo.port = sim_->modbus_port();
    auto t = hardware::ModbusTurntable::Connect(mo);
    ASSERT_TRUE(t.ok()) << t.status();
    table_ = *std::move(t);
    station_.station_id = c.id;
    station_.capabilities = caps;
    station_.latitude_deg = 45;

    storage::Context ctx{"test", "", kStartUs - kDayUs};
    storage::Station row;
    row.id = c.id;
    row.kind = "rate_table";
    row.job_types = JobTypes();
    ASSERT_TRUE(store_->CreateStation(row, ctx).ok());
    storage::ReferenceStandard ref;
    ref.station_id = c.id;
    ref.certificate_number = "CERT-" + c.id;
    ref.issuer = "lab";
    ref.calibrated_on_us = kStartUs - kDayUs;
    ref.due_on_us = kStartUs + 365 * kDayUs;
    ASSERT_TRUE(store_->AddReferenceStandard(ref, ctx).ok());
  }
  void TearDown() override {
    table_.reset();
    sim_.reset();
    acq_.reset();
    store_.reset();
  }

  // A DUT of a model with the given limit on rate.scale_factor; returns the job id.
  std::int64_t Submit(std::optional<double> upper, nlohmann::json params = {},
                      const std::string& limit_unit = "mV/(deg/s)") {
    storage::Context ctx{"operator:test", "", kStartUs};
    storage::DutModel m;
    m.name = "fog-" + std::to_string(++seq_);
    m.kind = "fog";
    m.channels = 1;
    m.spec_limits = {{"rate.scale_factor", limit_unit, std::nullopt, upper}};
    auto model = store_->CreateDutModel(m, ctx);
    EXPECT_TRUE(model.ok()) << model.status();
    auto dut = store_->CreateDut(model->id, "SN" + std::to_string(seq_), ctx);
    EXPECT_TRUE(dut.ok()) << dut.status();
    if (params.is_null()) params = {{"rates_dps", {100, 200}}};
    storage::NewJob j;
    j.request_id = "req-" + std::to_string(seq_);
    j.job_type = "rate_scale_factor";
    j.dut_id = dut->id;
    j.parameters_json = params.dump();
    auto sub = store_->SubmitJob(j, ctx);
    EXPECT_TRUE(sub.ok()) << sub.status();
    return sub->job.id;
  }

  std::unique_ptr<JobEngine> Engine(JobEngineOptions o = {}, bool failing_acq = false) {
    if (o.retry.seed == 0) o.retry.seed = 7;
    o.poll_period = std::chrono::milliseconds(20);
    o.make_procedure = [this](std::string_view t, const nlohmann::json& p,
                              const StationContext& s) -> Result<std::unique_ptr<Procedure>> {
      GYROCAL_ASSIGN_OR_RETURN(auto inner, MakeProcedure(t, p, s));
      auto counting = std::unique_ptr<Procedure>(
          new CountingProcedure(std::move(inner), run_steps_, before_step_, fail_step_));
      return wrap_ ? wrap_(std::move(counting)) : std::move(counting);
    };
    StationEntry e;
    e.context = station_;
    e.make_table = [this]() -> Result<std::unique_ptr<hardware::Turntable>> {
      return std::unique_ptr<hardware::Turntable>(new BorrowedTable(*table_));
    };
    e.make_acquisition = [this, failing_acq]() -> Result<std::unique_ptr<hardware::Acquisition>> {
      return std::unique_ptr<hardware::Acquisition>(
          new BorrowedAcquisition(*acq_, failing_acq, on_block_));
    };
    std::map<std::string, StationEntry> m;
    m.emplace(station_.station_id, std::move(e));
    return std::make_unique<JobEngine>(*store_, clock_, std::move(m), std::move(o));
  }

  storage::Job Job(std::int64_t id) { return *store_->GetJob(id); }
  bool TableStopped() {
    auto s = table_->ReadStatus();
    return s.ok() &&
           (s->mode == hardware::TableMode::kIdle || s->mode == hardware::TableMode::kStopping);
  }

  static inline int seq_ = 0;
  gyrocal::testing::ScratchDir scratch_;  // removed after the store closes (TearDown)
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<hardware::DdsAcquisition> acq_;
  std::unique_ptr<sim::SimStation> sim_;
  std::unique_ptr<hardware::ModbusTurntable> table_;
  StationContext station_;
  ManualClock clock_{kStartUs};
  std::atomic<int> run_steps_{0};
  std::function<void(int)> before_step_;  // runs before each RunStep (test hooks)
  std::function<Status(int)> fail_step_;  // then: an error fails that step instead
  std::function<void(int)> on_block_;     // after each block of a window (BorrowedAcquisition)
  // When set, wraps every procedure the engine builds (after the counting one).
  std::function<std::unique_ptr<Procedure>(std::unique_ptr<Procedure>)> wrap_;
  // File-system faults of the blob files (SqliteStoreOptions::blob_fault): an errno, or 0.
  std::function<int(std::string_view call, const std::string& path)> blob_fault_;
  // The table idle (mode 0), not merely stopping: what a job's end must leave.
  bool TableIdle() {
    auto s = table_->ReadStatus();
    return s.ok() && s->mode == hardware::TableMode::kIdle;
  }
};

TEST_F(JobEngineTest, CompletesWithResultMetricsBlobsAndAudit) {
  const std::int64_t id = Submit(1e9);
  auto e = Engine();
  auto ran = e->RunOnce();
  ASSERT_TRUE(ran.ok()) << ran.status();
  ASSERT_EQ(*ran, id);
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(j.message, "PASS");
  EXPECT_EQ(run_steps_.load(), 4);
  auto steps = store_->ListJobSteps(id);
  ASSERT_EQ(steps->size(), 4u);
  auto results = store_->ListResultsForJob(id);
  ASSERT_EQ(results->size(), 1u);
  const storage::NewResult& r = (*results)[0].r;
  EXPECT_TRUE(r.pass);
  ASSERT_EQ(r.raw_blob_hashes.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.raw_blob_hashes[i], (*steps)[i].raw_blob_hash);
    EXPECT_TRUE(DecodeStepData(*store_->GetBlob(r.raw_blob_hashes[i])).ok());
  }
  EXPECT_EQ(r.reference_certificate, "CERT-" + station_.station_id);
  EXPECT_FALSE(r.software_version.empty());
  EXPECT_FALSE(r.metrics.empty());
  ASSERT_EQ(r.verdicts.size(), 1u);
  EXPECT_TRUE(nlohmann::json::parse(r.summary_json).is_object());
  auto audit = store_->ListAudit(0, 1000);
  std::size_t mine = 0;
  for (const storage::AuditEntry& a : *audit) mine += a.actor == "engine:server";
  EXPECT_GE(mine, 4u + 4u + 3u);  // blobs, checkpoints, claim/analyze/result/complete
  auto v = store_->Verify();
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v->ok());
  EXPECT_FALSE(e->Progress(id).has_value());  // only running jobs have progress
}

// A procedure whose analysis uses the DUT's channel noise (as multiposition does) and
// records what the engine handed it.
class NoiseSpyProcedure final : public Procedure {
 public:
  NoiseSpyProcedure(std::unique_ptr<Procedure> p, std::vector<ResolvedNoise>& seen)
      : p_(std::move(p)), seen_(seen) {}
  std::string_view type() const override { return p_->type(); }
  const std::vector<StepPlan>& steps() const override { return p_->steps(); }
  Result<StepData> RunStep(int index, ProcedureContext& ctx) override {
    return p_->RunStep(index, ctx);
  }
  Result<ProcedureOutput> Analyze(const std::vector<StepData>& s) const override {
    return p_->Analyze(s);
  }
  bool uses_dut_noise() const override { return true; }
  Result<ProcedureOutput> AnalyzeWithDut(const std::vector<StepData>& s,
                                         const DutContext& dut) const override {
    seen_ = dut.noise;
    return p_->Analyze(s);
  }

 private:
  std::unique_ptr<Procedure> p_;
  std::vector<ResolvedNoise>& seen_;
};

// The engine reads the DUT's channel noise for a procedure that uses it: here the noise
// model of the DUT's model (docs/api.md "Noise model").
TEST_F(JobEngineTest, AnAnalysisThatUsesTheDutNoiseGetsTheModelsNoiseModel) {
  storage::Context ctx{"operator:test", "", kStartUs};
  storage::DutModel m;
  m.name = "fog-noise";
  m.kind = "fog";
  m.channel_list = {{"out", "mV"}};
  m.noise_model = {{"out", 0.02, "deg/sqrt(h)", 0.05, "deg/h", 0, 0, ""}};
  auto model = store_->CreateDutModel(m, ctx);
  ASSERT_TRUE(model.ok()) << model.status();
  auto dut = store_->CreateDut(model->id, "SN-noise", ctx);
  ASSERT_TRUE(dut.ok());
  storage::NewJob j;
  j.request_id = "req-noise";
  j.job_type = "rate_scale_factor";
  j.dut_id = dut->id;
  j.parameters_json = R"({"rates_dps":[100]})";
  auto sub = store_->SubmitJob(j, ctx);
  ASSERT_TRUE(sub.ok()) << sub.status();
  std::vector<ResolvedNoise> seen;
  wrap_ = [&](std::unique_ptr<Procedure> p) -> std::unique_ptr<Procedure> {
    return std::make_unique<NoiseSpyProcedure>(std::move(p), seen);
  };
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  ASSERT_EQ(Job(sub->job.id).state, JobState::kCompleted) << Job(sub->job.id).message;
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].noise, m.noise_model[0]);
  EXPECT_EQ(seen[0].source, "DUT model fog-noise");
}

TEST_F(JobEngineTest, LimitInAnotherUnitFailsSayingWhy) {
  // The simulated FOG reports mV/(deg/s); a limit in V/(deg/s) cannot be compared.
  const std::int64_t id = Submit(1e9, {}, "V/(deg/s)");
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_NE(j.message.find("rate.scale_factor (limit in V/(deg/s), measured in mV/(deg/s))"),
            std::string::npos)
      << j.message;
  auto results = store_->ListResultsForJob(id);
  ASSERT_EQ(results->size(), 1u);
  EXPECT_FALSE((*results)[0].r.pass);
}

TEST_F(JobEngineTest, OutOfSpecDutCompletesWithFailVerdict) {
  const std::int64_t id = Submit(1e-9);  // no gyro has a scale factor this small
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_NE(j.message.find("FAIL"), std::string::npos);
  auto results = store_->ListResultsForJob(id);
  ASSERT_EQ(results->size(), 1u);
  EXPECT_FALSE((*results)[0].r.pass);
  ASSERT_EQ((*results)[0].r.verdicts.size(), 1u);
  EXPECT_FALSE((*results)[0].r.verdicts[0].pass);
}

TEST_F(JobEngineTest, ResumesAfterACrashReusingCheckpointedSteps) {
  const std::int64_t id = Submit(1e9);
  std::vector<std::string> first_hashes;
  {
    JobEngineOptions o;
    o.owner = "dead";
    o.after_checkpoint = [](std::int64_t, int index) { return index < 1; };  // dies after step 2
    auto e = Engine(o);
    ASSERT_TRUE(e->RunOnce().ok());
  }
  EXPECT_EQ(run_steps_.load(), 2);
  ASSERT_EQ(Job(id).state, JobState::kRunning);
  const auto first_steps = store_->ListJobSteps(id);
  for (const auto& s : *first_steps) first_hashes.push_back(s.raw_blob_hash);
  ASSERT_EQ(first_hashes.size(), 2u);

  clock_.Advance(std::chrono::seconds(61));  // past the 60 s lease
  run_steps_ = 0;
  auto e = Engine();
  auto rec = e->Recover();
  ASSERT_TRUE(rec.ok()) << rec.status();
  ASSERT_EQ(*rec, std::vector<std::int64_t>{id});
  EXPECT_EQ(Job(id).state, JobState::kQueued);
  EXPECT_TRUE(TableStopped());
  ASSERT_EQ(*e->RunOnce(), id);
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(j.attempts, 2);
  EXPECT_EQ(run_steps_.load(), 2);  // steps 1 and 2 were not measured again
  auto results = store_->ListResultsForJob(id);
  ASSERT_EQ(results->size(), 1u);
  const storage::NewResult& r = (*results)[0].r;
  ASSERT_EQ(r.raw_blob_hashes.size(), 4u);
  EXPECT_EQ(r.raw_blob_hashes[0], first_hashes[0]);
  EXPECT_EQ(r.raw_blob_hashes[1], first_hashes[1]);
  EXPECT_EQ(r.verdicts.size(), 1u);
  EXPECT_TRUE(store_->Verify()->ok());
}

// Stored parameters beyond the job limits (stored by an older server, or before [limits]
// was lowered) are refused by the procedure the engine builds: the job fails naming the limit
// before any step runs.
TEST_F(JobEngineTest, StoredParametersBeyondTheJobLimitsFailBeforeAnyStep) {
  const std::int64_t id = Submit(1e9, {{"rates_dps", std::vector<double>(1001, 100)}});
  auto e = Engine();
  ASSERT_EQ(*e->RunOnce(), id);
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kFailed) << j.message;
  EXPECT_NE(j.message.find("rate_scale_factor: 1001 rates × 2 directions make 2002 steps, more "
                           "than max_steps_per_job 2000"),
            std::string::npos)
      << j.message;
  EXPECT_EQ(run_steps_.load(), 0);
  EXPECT_TRUE(store_->ListJobSteps(id)->empty());
}

TEST_F(JobEngineTest, AnEngineClaimsOnlyForItsOwnStations) {
  const std::int64_t id = Submit(1e9);
  JobEngine none(*store_, clock_, {}, {});  // serves no station
  auto r = none.RunOnce();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(r->has_value());
  EXPECT_EQ(Job(id).state, JobState::kQueued);  // untouched, not claimed and handed back
}

TEST_F(JobEngineTest, HeartbeatLostLatchedWhileDisconnectedIsClearedOnConnect) {
  const std::int64_t id = Submit(1e9);
  sim_->table().WithController([](sim::TableController& c) {
    c.InjectFault(hardware::FaultCode::kHeartbeatLost, "no heartbeat (the server was down)");
  });
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  EXPECT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(j.attempts, 1);  // no step failed: the fault was cleared before the first command
}

// The table stops itself with heartbeat_lost while the engine holds its connection (its
// heartbeats went unanswered: Modbus exceptions, a stalled link): the step's window is
// aborted, and before the retry the engine clears that fault as it does on a reconnect,
// so the retried step runs instead of being refused by a faulted table (which failed the
// job, naming heartbeat_lost rather than what happened to the link).
TEST_F(JobEngineTest, HeartbeatLostLatchedWhileConnectedIsClearedBeforeTheRetry) {
  const std::int64_t id = Submit(1e9);
  int step = -1;
  bool injected = false;
  before_step_ = [&](int index) { step = index; };
  on_block_ = [&](int in_window) {
    if (step == 1 && in_window == 3 && !injected) {
      injected = true;
      sim_->table().WithController([](sim::TableController& c) {
        c.InjectFault(hardware::FaultCode::kHeartbeatLost, "no heartbeat for 1 s");
      });
    }
  };
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  ASSERT_TRUE(injected);
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(j.attempts, 1);         // retried within the claim
  EXPECT_EQ(run_steps_.load(), 5);  // step 2 ran twice
  auto steps = store_->ListJobSteps(id);
  ASSERT_EQ(steps->size(), 4u);
  EXPECT_NE((*steps)[1].message.find("retried: attempt 1 failed: ABORTED"), std::string::npos)
      << (*steps)[1].message;
}

// heartbeat_lost latched after the attempt cleared it, before the step's command: the
// command is refused (FAILED_PRECONDITION), which for that fault alone is retried too.
TEST_F(JobEngineTest, ACommandRefusedForHeartbeatLostIsRetried) {
  const std::int64_t id = Submit(1e9);
  bool injected = false;
  before_step_ = [&](int index) {
    if (index == 2 && !injected) {
      injected = true;
      sim_->table().WithController([](sim::TableController& c) {
        c.InjectFault(hardware::FaultCode::kHeartbeatLost, "no heartbeat for 1 s");
      });
    }
  };
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  ASSERT_TRUE(injected);
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(run_steps_.load(), 5);  // step 3 ran twice
  auto steps = store_->ListJobSteps(id);
  ASSERT_EQ(steps->size(), 4u);
  EXPECT_NE((*steps)[2].message.find("retried: attempt 1 failed: FAILED_PRECONDITION"),
            std::string::npos)
      << (*steps)[2].message;
  EXPECT_NE((*steps)[2].message.find("heartbeat_lost"), std::string::npos) << (*steps)[2].message;
}

TEST_F(JobEngineTest, OtherTableFaultsStayForAnOperator) {
  const std::int64_t id = Submit(1e9);
  sim_->table().WithController([](sim::TableController& c) {
    c.InjectFault(hardware::FaultCode::kDriveFault, "amplifier overtemperature");
  });
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kFailed);
  EXPECT_NE(j.message.find("drive_fault"), std::string::npos) << j.message;
  auto s = table_->ReadStatus();
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->mode, hardware::TableMode::kFault);  // not cleared behind the operator's back
}

TEST_F(JobEngineTest, DataLossIsRetriedAndTheJobCompletes) {
  const std::int64_t id = Submit(1e9);
  // Blocks go missing after the third block of step 2's window (its first attempt only), so
  // the gap is inside the window whatever the machine's load. (A gap before a window is no
  // loss: AcquireWindow discards the backlog.)
  int step = -1;
  bool dropped = false;
  before_step_ = [&](int index) { step = index; };
  on_block_ = [&](int in_window) {
    if (step == 1 && in_window == 3 && !dropped) {
      dropped = true;
      sim_->DropBlocks(2);
    }
  };
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_GE(run_steps_.load(), 5);  // one step ran twice
  EXPECT_GT(clock_.slept_us(), 0);  // after a backoff
}

TEST_F(JobEngineTest, ExhaustedRetryBudgetFailsNamingTheStep) {
  const std::int64_t id = Submit(1e9);
  JobEngineOptions o;
  o.retry.max_attempts_per_step = 3;
  auto e = Engine(o, /*failing_acq=*/true);
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kFailed);
  EXPECT_NE(j.message.find("step 1 of 4"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("after 3 attempt(s)"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("DATA_LOSS"), std::string::npos) << j.message;
  // Every attempt is in the message, not only the last (the first may say what started it).
  EXPECT_NE(j.message.find("; earlier: attempt 1 failed: DATA_LOSS: injected"), std::string::npos)
      << j.message;
  EXPECT_NE(j.message.find("attempt 2 failed: DATA_LOSS: injected"), std::string::npos)
      << j.message;
  EXPECT_EQ(run_steps_.load(), 3);
  EXPECT_LE(clock_.slept_us(), 1'000'000 + 2'000'000);  // full jitter under 1 s, 2 s
  auto steps = store_->ListJobSteps(id);
  ASSERT_EQ(steps->size(), 1u);
  EXPECT_EQ((*steps)[0].state, storage::StepState::kFailed);
  EXPECT_TRUE(TableStopped());
}

TEST_F(JobEngineTest, CancelBetweenStepsEndsCancelledWithTheTableStopped) {
  const std::int64_t id = Submit(1e9);
  JobEngineOptions o;
  o.after_checkpoint = [this](std::int64_t job, int) {
    EXPECT_TRUE(store_->RequestCancel(job, {"operator:test", "", clock_.NowUs()}).ok());
    return true;
  };
  auto e = Engine(o);
  ASSERT_TRUE(e->RunOnce().ok());
  EXPECT_EQ(Job(id).state, JobState::kCancelled);
  EXPECT_EQ(run_steps_.load(), 1);
  EXPECT_TRUE(TableStopped());
}

// Every end of a job leaves the table idle by the time its final state is written: the
// engine stops the table and waits for rest first (job_engine.h, "Safe at every end").
TEST_F(JobEngineTest, EveryEndLeavesTheTableIdleBeforeTheFinalState) {
  {
    const std::int64_t id = Submit(1e9);
    auto e = Engine();
    ASSERT_TRUE(e->RunOnce().ok());
    EXPECT_EQ(Job(id).state, JobState::kCompleted) << Job(id).message;
    EXPECT_EQ(Job(id).message, "PASS");
    EXPECT_TRUE(TableIdle());
  }
  {
    const std::int64_t id = Submit(1e9, {{"rates_dps", {100}}}, "mV/(deg/s)");
    JobEngineOptions o;
    o.after_checkpoint = [this](std::int64_t job, int) {
      EXPECT_TRUE(store_->RequestCancel(job, {"operator:test", "", clock_.NowUs()}).ok());
      return true;
    };
    auto e = Engine(o);
    ASSERT_TRUE(e->RunOnce().ok());
    EXPECT_EQ(Job(id).state, JobState::kCancelled);
    EXPECT_EQ(Job(id).message, "cancelled on request; the table was stopped");
    EXPECT_TRUE(TableIdle());
  }
  {
    // Step 2 fails while the table still turns at step 1's rate.
    const std::int64_t id = Submit(1e9, {{"rates_dps", {100}}}, "mV/(deg/s)");
    bool moving = false;
    fail_step_ = [&](int index) {
      if (index == 0) return Status();
      auto st = table_->ReadStatus();
      moving = st.ok() && st->mode == hardware::TableMode::kRate;
      return InvalidArgumentError("injected");
    };
    auto e = Engine();
    ASSERT_TRUE(e->RunOnce().ok());
    EXPECT_TRUE(moving);
    EXPECT_EQ(Job(id).state, JobState::kFailed) << Job(id).message;
    EXPECT_TRUE(TableIdle());
    fail_step_ = nullptr;
  }
}

// A checkpoint write that fails (here the blob file's write fails ENOSPC twice) is tried
// again: the job completes and its record holds every step.
TEST_F(JobEngineTest, AFailedCheckpointWriteIsRetried) {
  const std::int64_t id = Submit(1e9);
  int failures = 0;
  blob_fault_ = [&](std::string_view call, const std::string&) {
    return call == "write" && failures++ < 2 ? ENOSPC : 0;
  };
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(failures, 2 + 4);       // two injected, then one write per step
  EXPECT_EQ(run_steps_.load(), 4);  // no step measured twice
  EXPECT_EQ(store_->ListJobSteps(id)->size(), 4u);
  EXPECT_TRUE(store_->Verify()->ok());
}

// A checkpoint that keeps failing (EIO from the disk) hands the job back, interrupted with a
// message naming the error, its earlier steps kept; the next startup's recovery queues it,
// and it resumes from its checkpoints once the disk works again.
TEST_F(JobEngineTest, ACheckpointThatKeepsFailingSuspendsTheJobKeepingItsSteps) {
  const std::int64_t id = Submit(1e9);
  int blobs = 0;
  blob_fault_ = [&](std::string_view call, const std::string&) {
    if (call != "write") return 0;
    return ++blobs > 1 ? EIO : 0;  // step 1's blob is written, nothing after
  };
  JobEngineOptions o;
  o.checkpoint_attempts = 3;
  auto e = Engine(o);
  ASSERT_TRUE(e->RunOnce().ok());
  storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kInterrupted) << j.message;
  EXPECT_NE(j.message.find("checkpointing step 2 of 4"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("failed 3 times"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("Input/output error"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("the table was stopped"), std::string::npos) << j.message;
  EXPECT_TRUE(TableIdle());
  ASSERT_EQ(store_->ListJobSteps(id)->size(), 1u);  // step 1's checkpoint is kept
  EXPECT_TRUE(store_->ListResultsForJob(id)->empty());
  // Still interrupted: nothing claims it before a restart's recovery.
  EXPECT_FALSE(e->RunOnce()->has_value());
  blob_fault_ = nullptr;  // the disk works again
  auto recovered = e->Recover();
  ASSERT_TRUE(recovered.ok()) << recovered.status();
  EXPECT_EQ(*recovered, std::vector<std::int64_t>{id});
  EXPECT_EQ(Job(id).state, JobState::kQueued);
  const int measured = run_steps_.load();
  ASSERT_TRUE(e->RunOnce().ok());
  j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(run_steps_.load() - measured, 3);  // step 1 reused from its checkpoint
  EXPECT_TRUE(store_->Verify()->ok());
}

TEST_F(JobEngineTest, CancelDuringAStepIsSeenWithinASecond) {
  const std::int64_t id = Submit(1e9, {{"rates_dps", {100}}, {"min_dwell_s", 2000}});
  std::atomic<int> in_window{0};  // blocks of the current window so far (1 station s each)
  on_block_ = [&](int n) { in_window = n; };
  auto e = Engine();
  std::thread t([&] { ASSERT_TRUE(e->RunOnce().ok()); });
  // Inside the step's 2000 s window, with the job's monitor waiting on the engine's clock
  // for its next poll (nothing else waits on it here).
  ASSERT_TRUE(SystemClock::Instance().WaitFor(
      [&] { return in_window.load() >= 10 && clock_.waiters() == 1; }, std::chrono::seconds(60)));
  const std::int64_t asked_us = clock_.NowUs();
  ASSERT_TRUE(store_->RequestCancel(id, {"operator:test", "", asked_us}).ok());
  clock_.Advance(std::chrono::milliseconds(20));  // one poll_period: the monitor polls once
  t.join();
  // Seen within a second of the engine's time (its first poll after the request), and
  // during the step: the window stopped short and no step was checkpointed.
  EXPECT_LT(clock_.NowUs() - asked_us, 1'000'000);
  EXPECT_LT(in_window.load(), 2000);
  EXPECT_TRUE(store_->ListJobSteps(id)->empty());
  EXPECT_EQ(Job(id).state, JobState::kCancelled);
  EXPECT_TRUE(TableStopped());
}

TEST_F(JobEngineTest, AStaleFenceStopsTheFirstEngine) {
  const std::int64_t id = Submit(1e9);
  JobEngineOptions o;
  o.after_checkpoint = [this](std::int64_t job, int index) {
    if (index == 0) {  // another server takes the job over
      clock_.Advance(std::chrono::seconds(61));
      storage::Context c{"engine:other", "", clock_.NowUs()};
      EXPECT_TRUE(store_->InterruptExpired(job, 1, c).ok());
      EXPECT_TRUE(store_->TransitionJob(job, std::nullopt, JobState::kQueued, "", c).ok());
      auto claimed = store_->ClaimNextJob("other", 60'000'000, c);
      EXPECT_TRUE(claimed.ok() && claimed->has_value());
    }
    return true;
  };
  auto e = Engine(o);
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  EXPECT_EQ(j.state, JobState::kRunning);
  EXPECT_EQ(j.lease_owner, "other");
  EXPECT_EQ(j.epoch, 2);
  EXPECT_EQ(store_->ListJobSteps(id)->size(), 1u);  // nothing written after the takeover
  EXPECT_TRUE(store_->ListResultsForJob(id)->empty());
}

// A table another client holds (its connection refused FAILED_PRECONDITION, naming the
// owner, as ModbusTurntable's claim is refused): the claimed job is handed back QUEUED with
// a message naming the owner and nothing of it is run; no job is claimed for the station
// while it is held; once the table can be connected (the station poller tries every
// status_period) the job runs.
TEST_F(JobEngineTest, AJobWaitsQueuedWhileAnotherClientHoldsTheTable) {
  const std::int64_t id = Submit(1e9);
  const std::string owned =
      "turntable at 127.0.0.1:1 is owned by 0x00000000000000b0 (lease 2.9 s left)";
  std::atomic<bool> held{true};
  JobEngineOptions o;
  o.retry.seed = 7;
  o.poll_period = std::chrono::milliseconds(20);
  o.status_period = std::chrono::milliseconds(20);
  StationEntry e;
  e.context = station_;
  e.make_table = [&]() -> Result<std::unique_ptr<hardware::Turntable>> {
    if (held) return FailedPreconditionError(owned);
    return std::unique_ptr<hardware::Turntable>(new BorrowedTable(*table_));
  };
  e.make_acquisition = [this]() -> Result<std::unique_ptr<hardware::Acquisition>> {
    return std::unique_ptr<hardware::Acquisition>(new BorrowedAcquisition(*acq_, false, on_block_));
  };
  std::map<std::string, StationEntry> m;
  m.emplace(station_.station_id, std::move(e));
  JobEngine engine(*store_, clock_, std::move(m), o);

  auto r = engine.RunOnce();  // claimed: nobody knew the table was held
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->has_value());
  storage::Job j = Job(id);
  EXPECT_EQ(j.state, JobState::kQueued) << j.message;
  EXPECT_NE(j.message.find("owned by 0x00000000000000b0"), std::string::npos) << j.message;
  EXPECT_EQ(run_steps_, 0);
  EXPECT_TRUE(store_->ListJobSteps(id)->empty());

  auto again = engine.RunOnce();
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_FALSE(again->has_value());  // held: nothing is claimed for the station
  EXPECT_TRUE(engine.AvailableStations().empty());
  EXPECT_EQ(engine.StationProblem(station_.station_id), owned);
  EXPECT_EQ(Job(id).attempts, 1);

  held = false;  // the other client let go
  engine.Start();
  for (int i = 0; i < 4000 && Job(id).state != JobState::kCompleted; ++i) {
    clock_.Advance(std::chrono::milliseconds(20));  // the poller's and the workers' periods
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  engine.Stop();
  j = Job(id);
  EXPECT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(j.attempts, 2);  // the hand-back's claim and the run
  EXPECT_EQ(engine.StationProblem(station_.station_id), "");
}

TEST_F(JobEngineTest, WorkersRunSubmittedJobsUntilStopped) {
  const std::int64_t id = Submit(1e9);
  auto e = Engine();
  e->Start();
  for (int i = 0; i < 1000 && Job(id).state != JobState::kCompleted; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  e->Stop();
  EXPECT_EQ(Job(id).state, JobState::kCompleted) << Job(id).message;
}

// An Allan station: a tactical gyro (deg/s) at 200 Hz, whose records stream to their blobs
// (docs/architecture.md §3, "Run the steps").
class StreamedStepTest : public JobEngineTest {
 protected:
  const char* DutPreset() const override { return "tactical"; }
  std::vector<std::string> JobTypes() const override { return {"allan_variance"}; }

  std::int64_t SubmitAllan(double duration_s) {
    storage::Context ctx{"operator:test", "", kStartUs};
    storage::DutModel m;
    m.name = "gyro-" + std::to_string(++seq_);
    m.kind = "gyro";
    m.channels = 1;
    auto model = store_->CreateDutModel(m, ctx);
    EXPECT_TRUE(model.ok()) << model.status();
    auto dut = store_->CreateDut(model->id, "SN" + std::to_string(seq_), ctx);
    EXPECT_TRUE(dut.ok()) << dut.status();
    storage::NewJob j;
    j.request_id = "req-" + std::to_string(seq_);
    j.job_type = "allan_variance";
    j.dut_id = dut->id;
    j.parameters_json = nlohmann::json{{"duration_s", duration_s}}.dump();
    auto sub = store_->SubmitJob(j, ctx);
    EXPECT_TRUE(sub.ok()) << sub.status();
    return sub->job.id;
  }
  // The streamed blobs' temporaries left in the store (docs/storage.md, "Blobs").
  std::vector<std::string> Temporaries() const {
    std::vector<std::string> out;
    std::error_code ec;
    for (const auto& f :
         std::filesystem::directory_iterator(scratch_.path() + "/blobs/incoming", ec)) {
      out.push_back(f.path().string());
    }
    return out;
  }
  static bool Incoming(const std::string& path) {
    return path.find("/blobs/incoming/") != std::string::npos;
  }
};

// The record goes to its blob as it arrives, and the blob is byte for byte the one the
// in-memory encoding of the same step gives; the analysis of the mapped file is the analysis
// of that step decoded into memory.
TEST_F(StreamedStepTest, AnAllanRecordStreamsToItsBlobAndIsAnalysedFromTheMappedFile) {
  const std::int64_t id = SubmitAllan(600);
  int streamed_writes = 0;
  blob_fault_ = [&](std::string_view call, const std::string& path) {
    if (call == "write" && Incoming(path)) ++streamed_writes;
    return 0;
  };
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_GE(streamed_writes, 1);
  EXPECT_TRUE(Temporaries().empty());
  auto results = store_->ListResultsForJob(id);
  ASSERT_EQ(results->size(), 1u);
  const storage::NewResult& r = (*results)[0].r;
  ASSERT_EQ(r.raw_blob_hashes.size(), 1u);
  auto bytes = store_->GetBlob(r.raw_blob_hashes[0]);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto step = DecodeStepData(*bytes);
  ASSERT_TRUE(step.ok()) << step.status();
  EXPECT_EQ(step->window.rows, 600u * 200u);
  EXPECT_EQ(step->window.channels.size(), 1u);
  EXPECT_EQ(EncodeStepData(*step), *bytes);
  auto p =
      MakeProcedure("allan_variance", nlohmann::json::parse(Job(id).parameters_json), station_);
  ASSERT_TRUE(p.ok()) << p.status();
  auto in_memory = (*p)->Analyze({*step});
  ASSERT_TRUE(in_memory.ok()) << in_memory.status();
  EXPECT_EQ(nlohmann::json::parse(r.summary_json), in_memory->analysis);
  EXPECT_FALSE(r.metrics.empty());
  EXPECT_TRUE(store_->Verify()->ok());
  // The DUT's channel noise is now this result's noise terms (docs/api.md "Noise model"),
  // unless its model states its own.
  auto dut = store_->GetDut(j.dut_id);
  auto model = store_->GetDutModel(dut->model_id);
  ASSERT_TRUE(dut.ok() && model.ok());
  auto noise = ResolveDutNoise(*store_, *dut, *model);
  ASSERT_TRUE(noise.ok()) << noise.status();
  ASSERT_EQ(noise->size(), 1u);
  const ResolvedNoise& n = noise->front();
  EXPECT_EQ(n.noise.channel, "out");
  EXPECT_EQ(n.source, "Allan result " + std::to_string((*results)[0].id) + " (job " +
                          std::to_string(id) + ")");
  EXPECT_EQ(n.noise.correlation_time_s, 0);  // an Allan floor is flicker
  bool arw = false;
  for (const storage::Metric& m : r.metrics) {
    if (m.metric != "allan.arw_deg_per_sqrt_h") continue;
    arw = true;
    EXPECT_EQ(n.noise.white, m.value);
    EXPECT_EQ(n.noise.white_unit, "deg/sqrt(h)");
  }
  EXPECT_TRUE(arw);
  storage::DutModel stated = *model;
  stated.noise_model = {{"out", 0.05, "deg/sqrt(h)", 0, "", 0, 0, ""}};
  noise = ResolveDutNoise(*store_, *dut, stated);
  ASSERT_TRUE(noise.ok());
  ASSERT_EQ(noise->size(), 1u);
  EXPECT_EQ(noise->front().source, "DUT model " + model->name);
  EXPECT_EQ(noise->front().noise, stated.noise_model[0]);
}

// A full disk while the record streams: its samples cannot be kept, so the job waits,
// interrupted, for a restart (as for a checkpoint that cannot be written) instead of running
// the table through the step again; nothing of the record is left in the store.
TEST_F(StreamedStepTest, ADiskFullWhileTheRecordStreamsSuspendsTheJob) {
  // 700 s at 200 Hz: 1.1 MB of samples, so the writer's 1 MiB buffer goes to the file
  // before the record ends.
  const std::int64_t id = SubmitAllan(700);
  int faults = 0;
  blob_fault_ = [&](std::string_view call, const std::string& path) {
    if (call != "write" || !Incoming(path)) return 0;
    ++faults;
    return ENOSPC;
  };
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kInterrupted) << j.message;
  EXPECT_NE(j.message.find("recording step 1 of 1"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("No space left on device"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("the table was stopped"), std::string::npos) << j.message;
  EXPECT_EQ(faults, 1);
  EXPECT_EQ(run_steps_.load(), 1);  // not retried
  EXPECT_TRUE(store_->ListJobSteps(id)->empty());
  EXPECT_TRUE(Temporaries().empty());
  EXPECT_TRUE(TableIdle());
  EXPECT_FALSE(e->RunOnce()->has_value());  // not before a restart's recovery
  blob_fault_ = nullptr;
  ASSERT_TRUE(e->Recover().ok());
  ASSERT_TRUE(e->RunOnce().ok());
  j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(run_steps_.load(), 2);
  EXPECT_TRUE(store_->Verify()->ok());
}

// A disk that fails the blob's final fsync: the file holding the record is gone, and no
// retry of the checkpoint can bring it back, so the job is suspended at once.
TEST_F(StreamedStepTest, AFailedFsyncOfTheStreamedBlobSuspendsTheJobAtOnce) {
  const std::int64_t id = SubmitAllan(60);
  int fsyncs = 0;
  blob_fault_ = [&](std::string_view call, const std::string& path) {
    if (call != "fsync" || !Incoming(path)) return 0;
    ++fsyncs;
    return EIO;
  };
  auto e = Engine();
  ASSERT_TRUE(e->RunOnce().ok());
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kInterrupted) << j.message;
  EXPECT_NE(j.message.find("checkpointing step 1 of 1"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("Input/output error"), std::string::npos) << j.message;
  EXPECT_EQ(fsyncs, 1);
  EXPECT_TRUE(store_->ListJobSteps(id)->empty());
  EXPECT_TRUE(Temporaries().empty());
}

// A job whose server died after the streamed step's checkpoint resumes from the blob: the
// step is read back in place, not measured again.
TEST_F(StreamedStepTest, AResumedJobReadsItsStreamedStepBack) {
  const std::int64_t id = SubmitAllan(60);
  {
    JobEngineOptions o;
    o.owner = "dead";
    o.after_checkpoint = [](std::int64_t, int) { return false; };
    auto e = Engine(o);
    ASSERT_TRUE(e->RunOnce().ok());
  }
  ASSERT_EQ(Job(id).state, JobState::kRunning);
  const auto steps = store_->ListJobSteps(id);
  ASSERT_EQ(steps->size(), 1u);
  clock_.Advance(std::chrono::seconds(61));  // past the 60 s lease
  run_steps_ = 0;
  auto e = Engine();
  ASSERT_TRUE(e->Recover().ok());
  ASSERT_EQ(*e->RunOnce(), id);
  const storage::Job j = Job(id);
  ASSERT_EQ(j.state, JobState::kCompleted) << j.message;
  EXPECT_EQ(run_steps_.load(), 0);
  auto results = store_->ListResultsForJob(id);
  ASSERT_EQ(results->size(), 1u);
  EXPECT_EQ((*results)[0].r.raw_blob_hashes, std::vector<std::string>{(*steps)[0].raw_blob_hash});
}

}  // namespace
}  // namespace gyrocal::server
