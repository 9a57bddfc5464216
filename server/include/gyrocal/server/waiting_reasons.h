// Why a queued job is not running yet, for an operator (docs/api.md "Jobs": "waiting for
// its DUT: ...", "waiting for a station: ...", "waiting: no station runs T jobs", "next:
// station S is free"). A station that cannot take jobs now (StationProblem, live, not
// snapshotted) is listed with its reason, e.g. "waiting for a station: rate_table cannot
// be used: turntable at HOST:PORT is owned by 0x… (lease S s left)".
//
// The active jobs, stations and readiness are read from the store at most once per
// kSnapshotUs and shared by every caller meanwhile, so that reading many queued jobs (a list
// page, every poll of a watched job) costs one set of store reads per period; a reason may
// lag by that much.
//
// Thread-safety: For() may be called from any thread.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "gyrocal/storage/store.h"

namespace gyrocal::server {

class WaitingReasons {
 public:
  static constexpr std::int64_t kSnapshotUs = 500'000;

  // Why station `id` cannot take jobs now, live ("" when it can): e.g. its table is held by
  // another client (JobEngine::StationProblem).
  using StationProblem = std::function<std::string(const std::string& station_id)>;

  // `store` must outlive this object.
  explicit WaitingReasons(storage::Store& store, StationProblem problem = {})
      : store_(store), problem_(std::move(problem)) {}

  // The reason for queued job `job` at `now_us` (clock microseconds); empty when a store
  // read fails (the message is informative only).
  std::string For(const storage::Job& job, std::int64_t now_us);

 private:
  struct Snapshot {
    std::int64_t read_at_us = 0;
    std::vector<storage::Job> active;  // running, analyzing or interrupted
    std::vector<storage::Station> stations;
    std::vector<storage::StationReadiness> ready;
  };
  // The snapshot, read again when older than kSnapshotUs; null when a store read fails.
  std::shared_ptr<const Snapshot> Current(std::int64_t now_us);

  storage::Store& store_;
  StationProblem problem_;
  std::mutex mu_;
  std::shared_ptr<const Snapshot> snapshot_;  // guarded by mu_
};

}  // namespace gyrocal::server
