// Running one claimed job: steps with checkpoints and retries, analysis, result (job_engine.h).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <limits>
#include <optional>

#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/common/failpoint.h"
#include "gyrocal/server/job_types.h"
#include "gyrocal/server/step_codec.h"
#include "gyrocal/server/verdicts.h"
#include "job_engine_internal.h"

namespace gyrocal::server {

namespace {

using storage::JobState;

}  // namespace

std::string StopAndWaitForRest(hardware::Turntable& table, Clock& clock, double timeout_s) {
  if (Status s = table.Stop(); !s.ok()) return "stopping the table failed (" + s.ToString() + ")";
  std::string why;
  std::optional<double> stopped_at_s;
  const auto failsafe = std::chrono::microseconds(static_cast<std::int64_t>(10 * timeout_s * 1e6));
  const bool decided = clock.WaitFor(
      [&] {
        Result<hardware::TableStatus> st = table.ReadStatus();
        if (!st.ok()) {
          why = "reading the table's status after the stop failed (" + st.status().ToString() + ")";
          return true;
        }
        if (hardware::IsRestMode(st->mode)) {
          why.clear();
          return true;
        }
        if (!stopped_at_s) stopped_at_s = st->time_s;
        why = fmt::format("the table did not come to rest within {:g} s of the stop (mode {})",
                          timeout_s, hardware::TableModeName(st->mode));
        return st->time_s - *stopped_at_s > timeout_s;
      },
      failsafe, {}, std::chrono::milliseconds(20));
  if (!decided && why.empty()) why = "the table did not report rest";
  return why;
}

Status ClearHeartbeatLost(hardware::Turntable& table, Clock& clock, double timeout_s,
                          const std::string& station_id) {
  Result<hardware::TableStatus> st = table.ReadStatus();
  if (!st.ok()) return st.status();
  if (st->mode != hardware::TableMode::kFault || st->fault != hardware::FaultCode::kHeartbeatLost) {
    return Status::Ok();
  }
  spdlog::warn("station {}: clearing the heartbeat_lost fault ({}): the connection heartbeats now",
               station_id, st->fault_text);
  const double since_s = st->time_s;
  Status reset;
  const auto failsafe = std::chrono::microseconds(static_cast<std::int64_t>(10 * timeout_s * 1e6));
  clock.WaitFor(
      [&] {
        reset = table.ResetFault();
        if (reset.ok()) return true;
        // Refused while the axes still brake (not_allowed_now): try again until they rest.
        Result<hardware::TableStatus> now = table.ReadStatus();
        if (!now.ok()) {
          reset = now.status();
          return true;
        }
        return now->time_s - since_s > timeout_s;
      },
      failsafe, {}, std::chrono::milliseconds(20));
  return reset.ok() ? reset : reset.WithContext("clearing the table's heartbeat_lost fault");
}

std::string StreamRestartWarning(const std::vector<StepData>& steps) {
  std::string changes;
  const StepData* prev = nullptr;
  for (const StepData& d : steps) {
    const auto it = d.meta.find("stream_session");
    if (it == d.meta.end() || !it->is_string()) continue;  // a step stored before sessions
    if (prev && prev->meta.at("stream_session") != *it) {
      changes +=
          fmt::format("{}{} → {}", changes.empty() ? "" : ", ", prev->index + 1, d.index + 1);
    }
    prev = &d;
  }
  if (changes.empty()) return "";
  return "the station's sample stream restarted between steps " + changes +
         " (a new DDS session): if the DUT was power-cycled, its turn-on bias may differ "
         "between those steps";
}

Status StepStream::Note(Status s) {
  if (!s.ok() && failure_.ok()) failure_ = s;
  return s;
}

Status StepStream::Begin(const StepData& header) {
  GYROCAL_CHECK(!blob_, "StepStream::Begin twice");
  Result<std::unique_ptr<storage::BlobWriter>> w = store_.BeginBlob();
  if (!w.ok()) return Note(w.status());
  blob_ = *std::move(w);
  channels_ = header.window.channels.size();
  rows_announced_ = header.window.rows;
  return Note(blob_->Append(EncodeStepHeader(header)));
}

Status StepStream::Rows(std::span<const double> values) {
  GYROCAL_CHECK(blob_ && channels_ > 0 && values.size() % channels_ == 0,
                "StepStream::Rows before Begin or not whole rows");
  buffer_.clear();
  AppendStepSamples(values, buffer_);
  rows_written_ += values.size() / channels_;
  return Note(blob_->Append(buffer_));
}

Result<storage::BlobInfo> StepStream::Finish(const storage::Context& ctx) {
  GYROCAL_RETURN_IF_ERROR(failure_);
  if (!blob_ || rows_written_ != rows_announced_) {
    return InternalError(fmt::format("the step's blob has {} of the {} rows its header announced",
                                     rows_written_, rows_announced_));
  }
  return blob_->Finish(ctx);
}

JobEngine::Run::Run(JobEngine& engine, storage::ClaimedJob claimed, Slot& slot,
                    std::stop_token engine_stop)
    : engine_(engine),
      claimed_(std::move(claimed)),
      fence_(claimed_.fence()),
      slot_(slot),
      engine_stop_(std::move(engine_stop)) {
  last_renew_us_ = engine_.clock_.NowUs();
  progress_.job_id = claimed_.job.id;
  progress_.station_id = claimed_.station.id;
}

void JobEngine::Run::Publish() { engine_.SetProgress(progress_); }

void JobEngine::Run::Activity(std::string text) {
  std::lock_guard l(progress_mu_);
  progress_.activity = std::move(text);
  Publish();
}

void JobEngine::Run::StepProgress(double done_s) {
  std::lock_guard l(progress_mu_);
  double left = 0;
  const auto& steps = proc_->steps();
  for (std::size_t k = static_cast<std::size_t>(std::max(progress_.step - 1, 0)); k < steps.size();
       ++k) {
    left += steps[k].estimated_s;
  }
  progress_.eta_s = std::max(0.0, left - done_s);
  Publish();
}

StepSink* JobEngine::Run::StreamStep() {
  stream_ = std::make_unique<StepStream>(engine_.store_);  // an earlier attempt's is dropped
  return stream_.get();
}

std::string JobEngine::Run::StepName(int index) const {
  return fmt::format("step {} of {} ('{}') on station '{}'", index + 1, proc_->steps().size(),
                     proc_->steps()[static_cast<std::size_t>(index)].description,
                     claimed_.station.id);
}

bool JobEngine::Run::Abort(const Status& s) {
  if (s.code() != StatusCode::kAborted) return false;
  lost_ = true;
  stop_.request_stop();
  return true;
}

bool JobEngine::Run::Renew() {
  if (lost_) return false;
  auto r = engine_.store_.RenewLease(claimed_.job.id, fence_,
                                     engine_.options_.lease_duration.count(), Ctx("heartbeat"));
  if (r.ok()) {
    last_renew_us_ = engine_.clock_.NowUs();
    return true;
  }
  // Only ABORTED proves someone else has the job; a storage hiccup is retried next beat.
  return !Abort(r.status());
}

bool JobEngine::Run::RefusedForHeartbeatLost(const Status& s) {
  // A command refused, or a step refused to start, because the table latched heartbeat_lost
  // after this attempt cleared it (e.g. between its stream's pre-command rows and the
  // command): the next attempt clears it again (ClearHeartbeatLost), so it is retried like a
  // stop under the window, within the same budget.
  if (s.code() != StatusCode::kFailedPrecondition || lost_ || !slot_.table) return false;
  Result<hardware::TableStatus> st = slot_.table->ReadStatus();
  return st.ok() && st->mode == hardware::TableMode::kFault &&
         st->fault == hardware::FaultCode::kHeartbeatLost;
}

void JobEngine::Run::StopTable() {
  if (lost_ || !slot_.table) return;
  (void)slot_.table->Stop();
}

std::string JobEngine::Run::EndAtRest() {
  if (abandoned_) return "";
  // The station's state as the job leaves it is recorded before the final state is written.
  std::string why = slot_.StopToRest();
  if (!why.empty()) spdlog::warn("job {}: {}", claimed_.job.id, why);
  return why;
}

JobEngine::Run::Next JobEngine::Run::Suspend(const std::string& why) {
  if (lost_) return Next::kEnded;
  const std::string rest = EndAtRest();
  (void)engine_.store_.TransitionJob(
      claimed_.job.id, fence_, JobState::kInterrupted,
      why + "; the steps checkpointed so far are kept and the job resumes when the server " +
          "restarts; " + (rest.empty() ? "the table was stopped" : rest),
      Ctx("checkpoint failed"));
  return Next::kEnded;
}

bool JobEngine::Run::CancelRequested() {
  if (cancel_) return true;
  auto j = engine_.store_.GetJob(claimed_.job.id);
  if (j.ok() && j->cancel_requested_at_us.has_value()) cancel_ = true;
  return cancel_;
}

void JobEngine::Run::Monitor(std::stop_token st) {
  const auto heartbeat = engine_.options_.heartbeat_period.count();
  while (!st.stop_requested()) {
    engine_.clock_.WaitFor(nullptr, engine_.options_.poll_period, st);
    if (st.stop_requested()) return;
    if (CancelRequested()) stop_.request_stop();
    if (engine_.clock_.NowUs() - last_renew_us_ >= heartbeat) Renew();
  }
}

void JobEngine::Run::Execute() {
  std::stop_callback on_engine_stop(engine_stop_, [this] { stop_.request_stop(); });
  nlohmann::json params;
  try {
    params = nlohmann::json::parse(claimed_.job.parameters_json);
  } catch (const nlohmann::json::exception& e) {
    Fail(std::string("the job's parameters are not valid JSON: ") + e.what());
    return;
  }
  StationContext station = slot_.entry.context;
  station.certificate = claimed_.reference.certificate_number;
  auto proc = engine_.options_.make_procedure(claimed_.job.job_type, params, station);
  if (!proc.ok()) {
    Fail("the job cannot run on station '" + claimed_.station.id +
         "': " + proc.status().ToString());
    return;
  }
  proc_ = *std::move(proc);
  const int n = static_cast<int>(proc_->steps().size());
  data_.resize(static_cast<std::size_t>(n));
  hashes_.resize(static_cast<std::size_t>(n));
  progress_.steps = n;
  std::jthread monitor([this](std::stop_token st) { Monitor(st); });
  if (RunSteps() == Next::kContinue) Finish();
  // Another owner has the job: nothing more goes to the store, but the table this server
  // drives is left at rest.
  if (lost_) EndAtRest();
}

JobEngine::Run::Next JobEngine::Run::RunSteps() {
  const int n = static_cast<int>(proc_->steps().size());
  std::map<int, storage::JobStep> done;
  if (auto steps = engine_.store_.ListJobSteps(claimed_.job.id); steps.ok()) {
    for (const storage::JobStep& s : *steps) {
      if (s.state == storage::StepState::kDone && !s.raw_blob_hash.empty()) done[s.index] = s;
    }
  }
  for (int i = 0; i < n; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    if (auto it = done.find(i); it != done.end()) {
      // Read in place: a long record is never copied into memory.
      auto blob = engine_.store_.MapBlob(it->second.raw_blob_hash);
      if (blob.ok()) {
        auto d = ViewStepData(blob->bytes, blob->owner);
        if (d.ok() && d->index == i) {
          data_[idx] = *std::move(d);
          hashes_[idx] = it->second.raw_blob_hash;
          continue;  // checkpointed by an earlier attempt of the job: reused
        }
      }
      // An unreadable checkpoint is measured again (the step is repeatable).
    }
    if (stop_.stop_requested() || CancelRequested()) return OnStop();
    {
      std::lock_guard l(progress_mu_);
      progress_.step = i + 1;
      progress_.attempt = 1;
      progress_.activity = proc_->steps()[idx].description;
      progress_.eta_s = 0;
      for (int k = i; k < n; ++k)
        progress_.eta_s += proc_->steps()[static_cast<std::size_t>(k)].estimated_s;
      Publish();
    }
    Next next = Next::kContinue;
    retries_.clear();
    Result<StepData> d = RunStepWithRetry(i, next);
    if (next == Next::kEnded) return next;
    if (Checkpoint(*d) == Next::kEnded) return Next::kEnded;
  }
  return Next::kContinue;
}

Result<StepData> JobEngine::Run::RunStepWithRetry(int index, Next& next) {
  const RetryPolicy& policy = engine_.options_.retry;
  const int max_attempts = std::max(1, policy.max_attempts_per_step);
  for (int attempt = 1;; ++attempt) {
    {
      std::lock_guard l(progress_mu_);
      progress_.attempt = attempt;
      Publish();
    }
    Status hw = slot_.EnsureHardware();
    // A heartbeat_lost latched since the last attempt (the heartbeats went unanswered: link
    // down, Modbus exceptions) is cleared before the step is tried again.
    if (hw.ok()) {
      hw = ClearHeartbeatLost(*slot_.table, engine_.clock_, engine_.options_.rest_timeout_s,
                              claimed_.station.id);
    }
    Result<StepData> r = hw.ok() ? proc_->RunStep(index, *this) : Result<StepData>(hw);
    if (r.ok()) {
      r->index = index;
      return r;
    }
    // Refused by the table: is it another owner's now? Then the job waits for the table
    // rather than failing (the steps checkpointed so far are kept).
    if (r.status().code() == StatusCode::kFailedPrecondition && slot_.table) {
      slot_.NoteStatus(slot_.table->ReadStatus(), engine_.clock_.NowUs());
    }
    if (slot_.held_elsewhere) {
      next = HandBackToOwner(r.status());
      return r.status();
    }
    StopTable();
    if (stop_.stop_requested() || CancelRequested()) {
      next = OnStop();
      return r.status();
    }
    const Status& s = r.status();
    if (stream_ && stream_->lost()) {
      // The store could not take the samples (a full or failing disk): as for a checkpoint
      // that cannot be written, the job waits for a restart rather than loop the table
      // through the step.
      next = Suspend(fmt::format("recording {} to its blob failed: {}", StepName(index),
                                 stream_->failure().ToString()));
      return s;
    }
    if (!IsRetryableStepError(s.code()) && !RefusedForHeartbeatLost(s)) {
      next = Fail(fmt::format("{} failed: {} (not retried: fix the parameters or the station's "
                              "state and resubmit){}",
                              StepName(index), s.ToString(),
                              retries_.empty() ? "" : "; earlier: " + retries_),
                  index);
      return s;
    }
    if (attempt >= max_attempts) {
      next = Fail(fmt::format("{} failed after {} attempt(s); last error: {} (check the "
                              "station's connection and data stream, then resubmit){}",
                              StepName(index), attempt, s.ToString(),
                              retries_.empty() ? "" : "; earlier: " + retries_),
                  index);
      return s;
    }
    retries_ +=
        fmt::format("{}attempt {} failed: {}", retries_.empty() ? "" : "; ", attempt, s.ToString());
    if (s.code() == StatusCode::kUnavailable) slot_.DropTable();  // reconnect next attempt
    const std::chrono::microseconds delay = engine_.Backoff(attempt);
    if (!engine_.clock_.SleepFor(delay, stop_.get_token()) || !Renew()) {
      next = OnStop();
      return s;
    }
  }
}

JobEngine::Run::Next JobEngine::Run::Checkpoint(const StepData& d) {
  // A streamed step's blob holds its samples already and is only finished here; the others
  // are encoded from memory.
  GYROCAL_CHECK(!d.streamed || stream_, "a streamed step without its stream");
  const std::string bytes = d.streamed ? std::string() : EncodeStepData(d);
  const int max_attempts = std::max(1, engine_.options_.checkpoint_attempts);
  std::string hash;
  for (int attempt = 1;; ++attempt) {
    Status st;
    const storage::Context ctx = Ctx(fmt::format("step {} raw data", d.index));
    auto blob = d.streamed ? stream_->Finish(ctx) : engine_.store_.PutBlob(bytes, ctx);
    if (!blob.ok() && d.streamed && stream_->lost()) {
      // The file is gone with the recording in it: trying again cannot bring it back.
      return Suspend(
          fmt::format("checkpointing {} failed: {}", StepName(d.index), blob.status().ToString()));
    }
    if (blob.ok()) {
      Failpoint("engine.checkpoint");  // the step's blob stored, its step row not yet
      storage::JobStep row;
      row.job_id = claimed_.job.id;
      row.index = d.index;
      row.state = storage::StepState::kDone;
      row.raw_blob_hash = blob->hash;
      row.message = proc_->steps()[static_cast<std::size_t>(d.index)].description;
      if (!retries_.empty()) row.message += " (retried: " + retries_ + ")";  // traceable retries
      row.updated_at_us = engine_.clock_.NowUs();
      st = engine_.store_.PutJobStep(row, fence_, Ctx("checkpoint"));
      if (Abort(st)) return Next::kEnded;
      if (st.ok()) {
        hash = blob->hash;
        break;
      }
    } else {
      st = blob.status();
    }
    // A busy database or a full or failing disk may pass: try again after a backoff; the
    // step's data is kept meanwhile (in memory, or in its streamed blob's file).
    spdlog::warn("job {}: checkpointing {} failed (attempt {} of {}): {}", claimed_.job.id,
                 StepName(d.index), attempt, max_attempts, st.ToString());
    if (attempt >= max_attempts) {
      return Suspend(fmt::format("checkpointing {} failed {} times, last: {}", StepName(d.index),
                                 attempt, st.ToString()));
    }
    const std::chrono::microseconds delay = engine_.Backoff(attempt);
    if (!engine_.clock_.SleepFor(delay, stop_.get_token()) || !Renew()) return OnStop();
  }
  if (d.streamed) {
    // The analysis reads the samples where they now lie: the blob's mapped file.
    stream_.reset();
    auto blob = engine_.store_.MapBlob(hash);
    Result<StepData> viewed =
        blob.ok() ? ViewStepData(blob->bytes, blob->owner) : Result<StepData>(blob.status());
    if (!viewed.ok()) {
      return Suspend(fmt::format("reading {} back from its blob failed: {}", StepName(d.index),
                                 viewed.status().ToString()));
    }
    data_[static_cast<std::size_t>(d.index)] = *std::move(viewed);
  } else {
    data_[static_cast<std::size_t>(d.index)] = d;
  }
  hashes_[static_cast<std::size_t>(d.index)] = hash;
  if (!Renew()) return Next::kEnded;
  if (engine_.options_.after_checkpoint &&
      !engine_.options_.after_checkpoint(claimed_.job.id, d.index)) {
    lost_ = true;  // simulated death: write nothing more, command nothing
    abandoned_ = true;
    stop_.request_stop();
    return Next::kEnded;
  }
  return Next::kContinue;
}

JobEngine::Run::Next JobEngine::Run::OnStop() {
  if (lost_) return Next::kEnded;
  const std::string rest = EndAtRest();
  const std::string stopped = rest.empty() ? "the table was stopped" : rest;
  if (CancelRequested()) {
    (void)engine_.store_.TransitionJob(claimed_.job.id, fence_, JobState::kCancelled,
                                       "cancelled on request; " + stopped, Ctx("cancel"));
    return Next::kEnded;
  }
  // The engine is stopping: hand the job back so it resumes at its next unfinished step.
  (void)engine_.store_.HandBackJob(claimed_.job.id, fence_,
                                   "the server stopped while the job ran; " + stopped,
                                   "queued to resume at its next unfinished step", Ctx("shutdown"));
  return Next::kEnded;
}

JobEngine::Run::Next JobEngine::Run::HandBackToOwner(const Status& refused) {
  if (lost_) return Next::kEnded;
  std::string held;
  {
    std::lock_guard l(slot_.table_mu);
    held = slot_.state.problem;
  }
  if (held.empty()) held = refused.ToString();
  (void)engine_.store_.HandBackJob(
      claimed_.job.id, fence_, "station '" + claimed_.station.id + "': " + held,
      "queued until the station's table is free (" + held + ")", Ctx("table held elsewhere"));
  return Next::kEnded;
}

JobEngine::Run::Next JobEngine::Run::Fail(const std::string& why, int failed_step) {
  if (lost_) return Next::kEnded;
  const std::string rest = EndAtRest();
  const std::string message = rest.empty() ? why : why + "; " + rest;
  if (failed_step >= 0) {
    storage::JobStep row;
    row.job_id = claimed_.job.id;
    row.index = failed_step;
    row.state = storage::StepState::kFailed;
    row.message = message;
    row.updated_at_us = engine_.clock_.NowUs();
    if (Abort(engine_.store_.PutJobStep(row, fence_, Ctx("step failed")))) return Next::kEnded;
  }
  (void)engine_.store_.TransitionJob(claimed_.job.id, fence_, JobState::kFailed, message,
                                     Ctx("job failed"));
  return Next::kEnded;
}

JobEngine::Run::Next JobEngine::Run::Finish() {
  storage::Store& store = engine_.store_;
  const std::int64_t id = claimed_.job.id;
  // The last step ends at rest: the table holds still before the analysis (which may take
  // long) and the job's end.
  const std::string rest = EndAtRest();
  if (lost_) return Next::kEnded;
  auto an = store.TransitionJob(id, fence_, JobState::kAnalyzing, "", Ctx("analyze"));
  if (!an.ok())
    return Abort(an.status()) ? Next::kEnded : Fail("analysis: " + an.status().ToString());
  {
    std::lock_guard l(progress_mu_);
    progress_.state = JobState::kAnalyzing;
    progress_.step = progress_.steps;
    progress_.activity = "analysing";
    progress_.eta_s = 0;
    Publish();
  }
  Failpoint("engine.analysis");  // analyzing, nothing of the result stored yet
  // The DUT and its model: the spec limits, and the channels' noise for a procedure whose
  // analysis uses it (the model's noise model, else the DUT's Allan results).
  auto dut = store.GetDut(claimed_.job.dut_id);
  if (!dut.ok()) return Fail("reading the DUT failed: " + dut.status().ToString());
  auto model = store.GetDutModel(dut->model_id);
  if (!model.ok()) return Fail("reading the DUT model failed: " + model.status().ToString());
  DutContext dut_context;
  if (proc_->uses_dut_noise()) {
    auto noise = ResolveDutNoise(store, *dut, *model);
    if (!noise.ok()) {
      return Fail("reading the DUT's channel noise failed: " + noise.status().ToString());
    }
    dut_context.noise = *std::move(noise);
  }
  auto out = proc_->AnalyzeWithDut(data_, dut_context);
  if (!out.ok()) return Fail("the analysis of the steps' data failed: " + out.status().ToString());
  if (std::string w = StreamRestartWarning(data_); !w.empty()) {
    spdlog::warn("job {}: {}", id, w);
    nlohmann::json& warnings = out->analysis["warnings"];
    if (!warnings.is_array()) warnings = nlohmann::json::array();
    warnings.push_back(std::move(w));
  }

  storage::NewResult res;
  res.job_id = id;
  res.dut_id = claimed_.job.dut_id;
  res.software_version = engine_.options_.software_version;
  res.reference_certificate = claimed_.reference.certificate_number;
  res.raw_blob_hashes = hashes_;
  const std::int64_t now = engine_.clock_.NowUs();
  for (const MetricValue& m : out->metrics) {
    if (!std::isfinite(m.value)) continue;  // not reportable
    storage::Metric stored{m.metric, m.value, m.unit, 0, now};
    if (std::isfinite(m.standard_uncertainty)) {
      // The uncertainty with its dof and k (docs/methods.md §10); a dof that is not positive
      // is not known, and its k that of infinitely many.
      const bool known = m.dof > 0;
      stored.uncertainty = m.standard_uncertainty;
      stored.dof = known ? std::optional<double>(m.dof) : std::nullopt;
      stored.coverage_factor = CoverageFactorOf(m);
    } else {
      stored.uncertainty_evaluated = false;  // stored as not evaluated, not as ±0
    }
    res.metrics.push_back(std::move(stored));
  }
  // Judged against the limits current now (a job queued before a revision of the limits
  // takes the revision in force when its result is formed, docs/api.md "Revisable limits"),
  // and the result records which.
  Judgement judged =
      JudgeMetrics(FindJobType(claimed_.job.job_type), model->spec_limits, res.metrics);
  res.verdicts = std::move(judged.verdicts);
  res.pass = judged.pass;
  if (model->limits_revision > 0) res.limits_revision = model->limits_revision;
  // Only when there is one: otherwise the stored analysis equals `gyrocal analyze`'s.
  if (out->analysis.is_object() && !judged.unchecked.empty()) {
    out->analysis["unchecked_limits"] = UncheckedLimitsJson(judged.unchecked);
  }
  res.summary_json = out->analysis.dump();
  std::string msg = std::move(judged.message);
  if (!rest.empty()) msg += "; " + rest;
  // The result and the job's completion in one transaction: a crash keeps both or neither.
  auto stored = store.CompleteJob(res, fence_, msg, Ctx("completed"));
  if (!stored.ok()) {
    return Abort(stored.status())
               ? Next::kEnded
               : Fail("storing the result failed: " + stored.status().ToString());
  }
  return Next::kEnded;
}

}  // namespace gyrocal::server
