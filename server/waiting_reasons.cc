// Why a queued job waits (waiting_reasons.h).
#include "gyrocal/server/waiting_reasons.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>

namespace gyrocal::server {

std::shared_ptr<const WaitingReasons::Snapshot> WaitingReasons::Current(std::int64_t now) {
  {
    std::lock_guard l(mu_);
    if (snapshot_ && now - snapshot_->read_at_us <= kSnapshotUs && now >= snapshot_->read_at_us) {
      return snapshot_;
    }
  }
  auto fresh = std::make_shared<Snapshot>();
  fresh->read_at_us = now;
  for (storage::JobState s : {storage::JobState::kRunning, storage::JobState::kAnalyzing,
                              storage::JobState::kInterrupted}) {
    storage::JobFilter f;
    f.state = s;
    f.limit = 1000;  // at most one per station each
    Result<std::vector<storage::Job>> jobs = store_.ListJobs(f);
    if (!jobs.ok()) return nullptr;
    fresh->active.insert(fresh->active.end(), jobs->begin(), jobs->end());
  }
  Result<std::vector<storage::Station>> stations = store_.ListStations();
  Result<std::vector<storage::StationReadiness>> ready = store_.Readiness(now);
  if (!stations.ok() || !ready.ok()) return nullptr;
  fresh->stations = *std::move(stations);
  fresh->ready = *std::move(ready);
  std::lock_guard l(mu_);
  snapshot_ = fresh;
  return fresh;
}

std::string WaitingReasons::For(const storage::Job& j, std::int64_t now_us) {
  std::shared_ptr<const Snapshot> snap = Current(now_us);
  if (!snap) return "";
  for (const storage::Job& b : snap->active) {
    if (b.dut_id != j.dut_id || b.id == j.id) continue;
    return fmt::format("waiting for its DUT: job {} ({}) is {} on station {}", b.id, b.job_type,
                       storage::JobStateName(b.state), b.station_id);
  }
  std::vector<std::string> why;
  for (const storage::Station& s : snap->stations) {
    if (std::find(s.job_types.begin(), s.job_types.end(), j.job_type) == s.job_types.end()) {
      continue;
    }
    if (!j.station_id.empty() && s.id != j.station_id) continue;  // resumes on its station
    auto r = std::find_if(snap->ready.begin(), snap->ready.end(),
                          [&](const storage::StationReadiness& x) { return x.station_id == s.id; });
    if (r == snap->ready.end()) continue;
    if (problem_) {
      if (std::string p = problem_(s.id); !p.empty()) {
        why.push_back(fmt::format("{} cannot be used: {}", s.id, p));
        continue;
      }
    }
    if (r->free && r->certified) return fmt::format("next: station {} is free", s.id);
    why.push_back(fmt::format("{} {}", s.id, r->reason));
  }
  if (why.empty()) return "waiting: no station runs " + j.job_type + " jobs";
  return fmt::format("waiting for a station: {}", fmt::join(why, "; "));
}

}  // namespace gyrocal::server
