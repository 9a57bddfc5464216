// JobEngine: claiming, recovery, workers and progress (job_engine.h). Running one claimed
// job is in job_run.cc.
#include "gyrocal/server/job_engine.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "gyrocal/common/utc_time.h"
#include "job_engine_internal.h"

#ifndef GYROCAL_SERVER_VERSION
#define GYROCAL_SERVER_VERSION "unknown"
#endif

namespace gyrocal::server {

std::chrono::microseconds BackoffDelay(const RetryPolicy& policy, int attempt,
                                       std::mt19937_64& rng) {
  const double cap = static_cast<double>(policy.max_backoff.count());
  double ceiling = static_cast<double>(policy.initial_backoff.count()) *
                   std::pow(policy.multiplier, std::max(0, attempt - 1));
  if (!(ceiling < cap)) ceiling = cap;  // also catches overflow to inf
  if (ceiling <= 0) return std::chrono::microseconds(0);
  std::uniform_real_distribution<double> u(0, ceiling);
  return std::chrono::microseconds(std::llround(u(rng)));
}

Status JobEngine::Slot::EnsureTable() {
  if (table) return Status::Ok();
  if (!entry.make_table) return FailedPreconditionError("station has no table factory");
  auto t = entry.make_table();
  if (!t.ok()) {
    // FAILED_PRECONDITION: the table refused us (another owner holds its lease, or it
    // speaks no register map we drive); no job is claimed for it until a connection works.
    const bool refused = t.status().code() == StatusCode::kFailedPrecondition;
    if (refused) NoteHeldElsewhere(std::string(t.status().message()));
    std::lock_guard l(table_mu);
    state.reachable = false;
    state.problem = refused ? std::string(t.status().message()) : t.status().ToString();
    return t.status().WithContext("connecting to the table");
  }
  std::shared_ptr<hardware::Turntable> fresh = *std::move(t);
  // A table that lost its heartbeat while no server was connected (a crash, a restart, a
  // dropped link) latched heartbeat_lost; that cause is gone now that this connection
  // heartbeats, so the fault is cleared. Any other fault stays for an operator.
  if (Status r = ClearHeartbeatLost(*fresh, *clock, rest_timeout_s, entry.context.station_id);
      !r.ok() && r.code() == StatusCode::kFailedPrecondition) {
    return r;  // a status read that failed is the next call's to report
  }
  {
    std::lock_guard l(table_mu);
    table = std::move(fresh);
  }
  NoteHeldElsewhere("");
  return Status::Ok();
}

Status JobEngine::Slot::EnsureHardware() {
  GYROCAL_RETURN_IF_ERROR(EnsureTable());
  if (!acquisition) {
    if (!entry.make_acquisition) {
      return FailedPreconditionError("station has no acquisition factory");
    }
    auto a = entry.make_acquisition();
    if (!a.ok()) return a.status().WithContext("opening the data stream");
    acquisition = *std::move(a);
  }
  return Status::Ok();
}

std::string JobEngine::Slot::StopToRest() {
  if (!table) {
    const Status st = EnsureHardware();
    if (!table) return "the table could not be reached to stop it (" + st.ToString() + ")";
  }
  std::string why = StopAndWaitForRest(*table, *clock, rest_timeout_s);
  NoteStatus(table->ReadStatus(), clock->NowUs());
  return why;
}

void JobEngine::Slot::DropTable() {
  std::shared_ptr<hardware::Turntable> old;
  std::lock_guard l(table_mu);
  old.swap(table);  // destroyed (disconnected) after the lock is released
}

void JobEngine::Slot::NoteStatus(const Result<hardware::TableStatus>& st, std::int64_t now_us) {
  // Our lease lost to another owner (this process stalled past it, and someone claimed the
  // table): no job is claimed for the station while the other one holds it. A lease that
  // merely lapsed (owner 0) is claimed again by the connection's heartbeat.
  std::string held;
  const bool other_owner =
      st.ok() && entry.owner_id != 0 && st->owner_id != 0 && st->owner_id != entry.owner_id;
  if (other_owner) {
    held = "turntable is " + hardware::OwnerText(st->owner_id, st->lease_left_s);
    NoteHeldElsewhere(held);
  } else if (st.ok() && entry.owner_id != 0 && st->owner_id == entry.owner_id) {
    NoteHeldElsewhere("");
  }
  std::lock_guard l(table_mu);
  state.read_at_us = now_us;
  state.reachable = st.ok();
  if (st.ok()) {
    state.status = *st;
    state.problem = held;
  } else {
    state.status.reset();
    state.problem = st.status().ToString();
  }
}

void JobEngine::Slot::NoteHeldElsewhere(const std::string& why) {
  const bool was = held_elsewhere.exchange(!why.empty());
  if (!why.empty() && !was) {
    spdlog::warn("station {}: {}; its jobs wait until the table is free", entry.context.station_id,
                 why);
  } else if (why.empty() && was) {
    // At the warning's level, so that whoever saw the warning sees its end.
    spdlog::warn("station {}: the table is ours again; it takes jobs", entry.context.station_id);
  }
  if (!why.empty()) {
    std::lock_guard l(table_mu);
    state.problem = why;
  }
}

std::shared_ptr<hardware::Turntable> JobEngine::Slot::TableCopy() const {
  std::lock_guard l(table_mu);
  return table;
}

JobEngine::JobEngine(storage::Store& store, Clock& clock,
                     std::map<std::string, StationEntry> stations, JobEngineOptions options)
    : store_(store), clock_(clock), options_(std::move(options)) {
  if (options_.software_version.empty()) options_.software_version = GYROCAL_SERVER_VERSION;
  if (!options_.make_procedure) options_.make_procedure = MakeProcedure;
  std::uint64_t seed = options_.retry.seed;
  if (seed == 0)
    seed = (static_cast<std::uint64_t>(std::random_device{}()) << 32) | std::random_device{}();
  rng_.seed(seed);
  for (auto& [id, entry] : stations) {
    auto slot = std::make_unique<Slot>();
    slot->entry = std::move(entry);
    slot->clock = &clock_;
    slot->rest_timeout_s = options_.rest_timeout_s;
    slots_.emplace(id, std::move(slot));
  }
  for (const auto& [id, slot] : slots_) {
    if (slot->entry.available) served_.push_back(id);
    if (!slot->entry.held_by.empty()) slot->NoteHeldElsewhere(slot->entry.held_by);
  }
}

Status JobEngine::SetStationAvailable(const std::string& station_id, StationContext context,
                                      const std::string& held_by) {
  auto it = slots_.find(station_id);
  if (it == slots_.end()) return NotFoundError("station '" + station_id + "' is not served");
  {
    std::lock_guard l(it->second->mu);  // no job runs on an unavailable station
    it->second->entry.context = std::move(context);
    it->second->entry.available = true;
    if (!held_by.empty()) it->second->NoteHeldElsewhere(held_by);
  }
  std::lock_guard l(served_mu_);
  if (std::find(served_.begin(), served_.end(), station_id) == served_.end()) {
    served_.push_back(station_id);
  }
  return Status::Ok();
}

std::vector<std::string> JobEngine::ServedStations() const {
  std::lock_guard l(served_mu_);
  return served_;
}

std::vector<std::string> JobEngine::AvailableStations() const {
  std::vector<std::string> out;
  for (std::string& id : ServedStations()) {
    if (!slots_.at(id)->held_elsewhere) out.push_back(std::move(id));
  }
  return out;
}

std::string JobEngine::StationProblem(const std::string& station_id) const {
  auto it = slots_.find(station_id);
  if (it == slots_.end()) return "";
  const Slot& s = *it->second;
  const std::vector<std::string> served = ServedStations();
  const bool available = std::find(served.begin(), served.end(), station_id) != served.end();
  if (available && !s.held_elsewhere) return "";
  std::lock_guard l(s.table_mu);
  if (!s.state.problem.empty()) return s.state.problem;
  return available ? "its table is held by another client" : "its table has not answered yet";
}

JobEngine::~JobEngine() { Stop(); }

std::chrono::microseconds JobEngine::Backoff(int attempt) {
  std::lock_guard l(rng_mu_);
  return BackoffDelay(options_.retry, attempt, rng_);
}

storage::Context JobEngine::Ctx(std::string reason) {
  return {"engine:" + options_.owner, std::move(reason), clock_.NowUs()};
}

std::string JobEngine::StopStation(const std::string& station_id) {
  auto it = slots_.find(station_id);
  if (it == slots_.end()) return "station not served by this engine: its table was not stopped";
  std::lock_guard l(it->second->mu);
  const std::string why = it->second->StopToRest();
  return why.empty() ? "table stopped" : why;
}

Result<std::vector<std::int64_t>> JobEngine::Recover() { return RecoverJobs(true); }

Result<std::vector<std::int64_t>> JobEngine::RecoverJobs(bool left_interrupted) {
  GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::Job> expired, store_.ExpiredLeases(clock_.NowUs()));
  std::vector<std::int64_t> handled;
  for (const storage::Job& j : expired) {
    // The table first, then the job: interrupted and queued in one transaction.
    const std::string safe = StopStation(j.station_id);
    auto q = store_.RequeueExpired(j.id, j.epoch,
                                   "interrupted: the lease expired (" + safe +
                                       "); queued to resume at its next unfinished step",
                                   Ctx("lease of owner '" + j.lease_owner + "' expired at " +
                                       FormatUtcUs(j.lease_expires_at_us)));
    if (!q.ok()) {
      const StatusCode c = q.status().code();
      if (c == StatusCode::kAborted || c == StatusCode::kFailedPrecondition) continue;
      return q.status();
    }
    handled.push_back(j.id);
  }
  if (!left_interrupted) return handled;
  // Jobs left interrupted on this engine's stations: handed back by a checkpoint that could
  // not be written, or by an older server that crashed between interrupting and queueing.
  storage::JobFilter f;
  f.state = storage::JobState::kInterrupted;
  f.limit = 1000;
  GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::Job> left, store_.ListJobs(f));
  for (const storage::Job& j : left) {
    if (slots_.find(j.station_id) == slots_.end()) continue;  // another server's station
    const std::string safe = StopStation(j.station_id);
    auto q = store_.TransitionJob(j.id, std::nullopt, storage::JobState::kQueued,
                                  "interrupted (" + j.message + "); " + safe +
                                      "; queued to resume at its next unfinished step",
                                  Ctx("recovery at startup"));
    if (!q.ok()) {
      if (q.status().code() == StatusCode::kFailedPrecondition) continue;  // moved on
      return q.status();
    }
    handled.push_back(j.id);
  }
  return handled;
}

Result<std::optional<std::int64_t>> JobEngine::RunOnce() { return RunOnce(std::stop_token{}); }

Result<std::optional<std::int64_t>> JobEngine::RunOnce(std::stop_token stop) {
  // No stations: nothing this engine could run (an empty list would mean "any station").
  const std::vector<std::string> served = AvailableStations();
  if (served.empty()) return std::optional<std::int64_t>();
  GYROCAL_ASSIGN_OR_RETURN(
      std::optional<storage::ClaimedJob> claimed,
      store_.ClaimNextJob(options_.owner, options_.lease_duration.count(), Ctx("claim"), served));
  if (!claimed) return std::optional<std::int64_t>();
  const std::int64_t id = claimed->job.id;
  auto it = slots_.find(claimed->station.id);
  if (it == slots_.end()) {
    // Not ours to run: hand it back to the sweeper/operator (see the header).
    (void)store_.TransitionJob(
        id, claimed->fence(), storage::JobState::kInterrupted,
        "station '" + claimed->station.id + "' is not served by engine '" + options_.owner + "'",
        Ctx("unknown station"));
    return std::optional<std::int64_t>(id);
  }
  {
    std::lock_guard l(it->second->mu);
    Run run(*this, *std::move(claimed), *it->second, stop);
    run.Execute();
  }
  ClearProgress(id);
  return std::optional<std::int64_t>(id);
}

void JobEngine::Start() {
  if (!workers_.empty()) return;
  const std::size_t n = std::max<std::size_t>(1, slots_.size());
  for (std::size_t i = 0; i < n; ++i) {
    workers_.emplace_back([this](std::stop_token st) {
      while (!st.stop_requested()) {
        Result<std::optional<std::int64_t>> r = RunOnce(st);
        if (!r.ok() || !r->has_value()) clock_.WaitFor(nullptr, options_.poll_period, st);
      }
    });
  }
  // Lease sweeper: a job whose owner died inside its lease (kill -9 and a restart before the
  // lease expired) is handed back once the lease expires, not only at the next start.
  const auto sweep =
      std::max(options_.poll_period,
               std::chrono::duration_cast<std::chrono::milliseconds>(options_.lease_duration / 2));
  workers_.emplace_back([this, sweep](std::stop_token st) {
    while (!st.stop_requested()) {
      clock_.WaitFor(nullptr, sweep, st);
      if (!st.stop_requested()) (void)RecoverJobs(false);
    }
  });
  if (options_.status_period.count() > 0) {
    workers_.emplace_back([this](std::stop_token st) {
      while (!st.stop_requested()) {
        PollStations();
        clock_.WaitFor(nullptr, options_.status_period, st);
      }
    });
  }
}

void JobEngine::PollStations() {
  for (const std::string& id : ServedStations()) {
    Slot& slot = *slots_.at(id);
    std::shared_ptr<hardware::Turntable> table = slot.TableCopy();
    if (!table) {
      // No connection yet: make one unless a job or recovery holds the station (it connects
      // itself). Held from then on, so the table is heartbeated from the server's start.
      std::unique_lock l(slot.mu, std::try_to_lock);
      if (!l.owns_lock()) continue;
      if (!slot.EnsureTable().ok()) continue;  // EnsureTable noted the problem
      table = slot.TableCopy();
    }
    slot.NoteStatus(table->ReadStatus(), clock_.NowUs());
  }
}

std::vector<StationState> JobEngine::StationStates() const {
  std::vector<StationState> out;
  for (const auto& [id, slot] : slots_) out.push_back(*GetStationState(id));
  return out;
}

std::optional<StationState> JobEngine::GetStationState(const std::string& station_id) const {
  auto it = slots_.find(station_id);
  if (it == slots_.end()) return std::nullopt;
  std::lock_guard l(it->second->table_mu);
  StationState s = it->second->state;
  s.station_id = station_id;
  return s;
}

void JobEngine::Stop() {
  for (std::jthread& w : workers_) w.request_stop();
  workers_.clear();  // joins
}

void JobEngine::SetProgress(const JobProgress& p) {
  std::lock_guard l(progress_mu_);
  progress_[p.job_id] = p;
}

void JobEngine::ClearProgress(std::int64_t job_id) {
  std::lock_guard l(progress_mu_);
  progress_.erase(job_id);
}

std::vector<JobProgress> JobEngine::Progress() const {
  std::lock_guard l(progress_mu_);
  std::vector<JobProgress> out;
  for (const auto& [id, p] : progress_) out.push_back(p);
  return out;
}

std::optional<JobProgress> JobEngine::Progress(std::int64_t job_id) const {
  std::lock_guard l(progress_mu_);
  auto it = progress_.find(job_id);
  if (it == progress_.end()) return std::nullopt;
  return it->second;
}

}  // namespace gyrocal::server
