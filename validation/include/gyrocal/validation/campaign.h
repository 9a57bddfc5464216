// Validation campaigns (docs/validation.md): a procedure run M times in process against the
// simulated lab (seeds S … S+M−1: a new DUT noise stream, reference errors and, for the IMU,
// a new unit each run), every reported metric compared with the truth of its run.
//
// Per metric, over the runs that reported it with a stated uncertainty (U = k·u with the k the
// server stores for it, server::CoverageFactorOf):
//   mean_normalized_error  mean of (x − truth)/u          (0 for an unbiased estimate)
//   rms_normalized_error   sqrt(mean of ((x − truth)/u)²) (1 when u is right)
//   coverage_95            fraction with |x − truth| ≤ U  (0.95 when U is right)
//   mean_standard_uncertainty, mean_expanded_uncertainty
// Runs that reported the metric without an uncertainty are counted apart (not_evaluated).
//
// Thread-safety: RunCampaign runs its runs on `jobs` threads of its own; call it from one.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::validation {

struct CampaignOptions {
  std::string procedure;  // a name of ValidationProcedures()
  int runs = 20;          // M >= 1
  std::uint64_t seed = 1;
  double speed = 0;  // simulated seconds per clock second of the paced station; 0: default
  int jobs = 0;      // runs side by side; 0: the machine's hardware threads
  // After each run: runs done, runs in all (from the runs' threads, one at a time).
  std::function<void(int done, int total)> progress;
};

struct MetricSummary {
  std::string metric;
  std::string unit;
  int runs = 0;           // runs that reported it with an uncertainty
  int not_evaluated = 0;  // runs that reported it without one
  double mean_normalized_error = 0;
  double rms_normalized_error = 0;
  double coverage_95 = 0;
  double max_abs_normalized_error = 0;
  double mean_standard_uncertainty = 0;
  double mean_expanded_uncertainty = 0;
  double mean_coverage_factor = 0;
};

struct CampaignResult {
  std::string procedure;
  int runs = 0;  // asked for
  std::uint64_t seed = 0;
  int failed_runs = 0;
  int retried_steps = 0;               // steps run again (RunProcedure's engine rule)
  std::vector<std::string> failures;   // "seed N: message", at most the first 10
  std::vector<MetricSummary> metrics;  // in the order the procedure reports them
  double wall_s = 0;

  // {"procedure", "runs", "seed", "failed_runs", "retried_steps", "failures", "wall_s",
  //  "metrics": [{"metric", "unit", "runs", "not_evaluated", "mean_normalized_error",
  //  "rms_normalized_error", "coverage_95", "max_abs_normalized_error",
  //  "mean_standard_uncertainty", "mean_expanded_uncertainty", "mean_coverage_factor"}]}
  nlohmann::json ToJson() const;
};

// INVALID_ARGUMENT for an unknown procedure or runs < 1. A run that fails is counted in
// failed_runs (and named in failures); the campaign itself fails only when every run did.
Result<CampaignResult> RunCampaign(const CampaignOptions& options);

}  // namespace gyrocal::validation
