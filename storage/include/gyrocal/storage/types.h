// Domain records of the store: plain structs, no SQL. Every field states its unit.
//
// Time is an integer count of microseconds since 1970-01-01T00:00:00Z (UTC), `TimeUs`.
// The store never reads a clock: every mutating call carries the time in `Context`.
// Ids are assigned by the store (positive, increasing), except station ids (chosen by
// the caller) and blob hashes (content addresses).
//
// Thread-safety: value types.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace gyrocal::storage {

// Microseconds since the Unix epoch, UTC.
using TimeUs = std::int64_t;

// Who does a mutating call, why, and when: recorded in the audit entry of the call.
struct Context {
  std::string actor;   // user or component, e.g. "operator:alice", "server"
  std::string reason;  // free text; may be empty
  TimeUs now_us = 0;   // the call's time
};

// How a verdict is decided against a spec limit (docs/api.md "Decision rules"). Stored as
// text names (DecisionRuleName): add-only, never rename.
enum class DecisionRule : int {
  // PASS iff the value is within the limits (inclusive); the uncertainty is not used.
  kSimpleAcceptance = 1,
  // ILAC-G8:09/2019 guarded acceptance with a guard band w = r·U around each limit.
  kGuardBand = 2,
};
std::string_view DecisionRuleName(DecisionRule r);  // "simple_acceptance", "guard_band"
std::optional<DecisionRule> ParseDecisionRule(std::string_view name);

// A limit a metric of a DUT model must meet; either bound may be absent.
struct SpecLimit {
  std::string metric;                  // e.g. "scale_factor_ppm"
  std::string unit;                    // unit of the limits and of the metric's values, e.g. "ppm"
  std::optional<double> lower, upper;  // inclusive bounds, in `unit`
  // Added with decision rules (schema migration 7), after the original fields so that
  // existing aggregate initialisers keep their meaning. A limit stored before them is simple
  // acceptance.
  DecisionRule rule = DecisionRule::kSimpleAcceptance;
  double guard_band_multiple = 0;  // r of w = r·U: > 0 under kGuardBand, 0 otherwise
};

// One revision of a model's spec limits (docs/storage.md "spec_limit_revisions"). Immutable
// once stored; revision 1 holds the limits the model was created with.
struct SpecLimitRevision {
  std::int64_t model_id = 0;
  std::int64_t revision = 0;  // 1, 2, ... per model
  TimeUs created_at_us = 0;
  std::string actor;   // who made it (Context::actor); '' when the store did not record it
  std::string reason;  // why (Context::reason); required for every revision after the first
  std::vector<SpecLimit> spec_limits;  // ordered by metric
};

// One output channel of a DUT model, as named on the acquisition stream without the
// "dut." prefix.
struct DutChannel {
  std::string name;  // [a-z0-9_]{1,32}, unique within the model, e.g. "out", "gx"
  std::string unit;  // non-empty, at most 32 characters, e.g. "mV", "deg/s"

  bool operator==(const DutChannel&) const = default;
};

// The noise of one channel of a DUT model (docs/api.md "Noise model"): the IEEE 952 terms
// the multi-position fit needs for the covariance of its stop means, each a value in the
// unit beside it (the server checks the units against the channel's); 0: the term is not
// part of the model.
struct ChannelNoise {
  std::string channel;                // a channel of the model (DutChannel::name)
  double white = 0;                   // ARW (gyro) or VRW (accelerometer), a density; >= 0
  std::string white_unit;             // e.g. "deg/sqrt(h)", "m/s/sqrt(h)"
  double bias_instability = 0;        // IEEE 952 B; >= 0
  std::string bias_instability_unit;  // e.g. "deg/h", "m/s^2"
  double correlation_time_s = 0;      // > 0: B is first-order Gauss–Markov; 0: flicker
  double rate_random_walk = 0;        // K; >= 0
  std::string rate_random_walk_unit;  // e.g. "deg/h/sqrt(h)"

  bool operator==(const ChannelNoise&) const = default;
};

struct DutModel {
  std::int64_t id = 0;
  std::string name;                    // unique
  std::string kind;                    // e.g. "fog", "mems_imu"
  int channels = 0;                    // number of sensing axes, >= 1; channel_list.size()
                                       // when channel_list is given
  std::vector<SpecLimit> spec_limits;  // at most one per metric
  TimeUs created_at_us = 0;
  // Added in schema migration 3 (after the original fields, so that existing aggregate
  // initialisers still compile).
  std::string manufacturer;              // free text, may be empty
  std::string display_name;              // free text, may be empty
  std::vector<DutChannel> channel_list;  // in channel order; empty for a model stored
                                         // before migration 3 or created with a count only
  // Added in schema migration 8: at most one entry per channel, in the caller's order;
  // empty when the model states no noise (every model stored before it).
  std::vector<ChannelNoise> noise_model;
  // Added in schema migration 7: the revision `spec_limits` belong to (the current one when
  // the store returns a model; CreateDutModel ignores it: a new model's limits are revision 1).
  std::int64_t limits_revision = 0;
};

struct Dut {
  std::int64_t id = 0;
  std::int64_t model_id = 0;
  std::string serial;  // unique within the model
  TimeUs created_at_us = 0;
};

struct Station {
  std::string id;                        // caller-chosen, unique, e.g. "rt1"
  std::string kind;                      // e.g. "rate_table"
  std::string endpoint;                  // e.g. "127.0.0.1:1502"
  std::vector<std::string> job_types;    // job types the station can run (claim matching)
  std::string capabilities_json = "{}";  // further capabilities (JSON object), free-form
  TimeUs created_at_us = 0;
};

// A reference standard's calibration certificate. A station may have several over time;
// its current one at time t is the one with the latest calibrated_on_us among those valid
// at t (calibrated_on_us <= t < due_on_us). A station without one takes no jobs.
struct ReferenceStandard {
  std::int64_t id = 0;
  std::string station_id;
  std::string certificate_number;  // unique
  std::string issuer;
  TimeUs calibrated_on_us = 0;
  TimeUs due_on_us = 0;                 // the certificate expires at this instant
  std::string uncertainty_json = "{}";  // the certificate's uncertainty statement (JSON)
  TimeUs created_at_us = 0;
};

// Stored values are add-only: never renumber.
enum class JobState : int {
  kQueued = 1,
  kRunning = 2,
  kAnalyzing = 3,
  kCompleted = 4,
  kFailed = 5,
  kCancelled = 6,
  kInterrupted = 7,
};
std::string_view JobStateName(JobState s);  // "queued", "running", ...
std::optional<JobState> ParseJobState(std::string_view name);
bool IsTerminal(JobState s);  // completed, failed, cancelled

struct NewJob {
  std::string request_id;  // client idempotency key, unique across all jobs
  std::string job_type;    // e.g. "multiposition"
  std::int64_t dut_id = 0;
  std::string parameters_json = "{}";  // JSON object
  int priority = 0;                    // higher runs first
  std::string plan_id;                 // empty: not part of a plan
};

struct Job {
  std::int64_t id = 0;
  std::string request_id;
  std::string job_type;
  std::int64_t dut_id = 0;
  std::string parameters_json;
  int priority = 0;
  std::string plan_id;
  JobState state = JobState::kQueued;
  std::string station_id;   // empty until first claimed; kept for resumption
  int attempts = 0;         // number of claims
  std::string lease_owner;  // empty when not leased
  TimeUs lease_expires_at_us = 0;
  std::int64_t epoch = 0;  // fencing epoch: +1 on every claim
  std::string submitted_by;
  TimeUs submitted_at_us = 0;
  TimeUs updated_at_us = 0;
  std::optional<TimeUs> cancel_requested_at_us;
  std::string message;  // last state message (why it failed, was interrupted, ...)
};

// The proof that a writer holds a job's lease.
struct JobFence {
  std::string owner;
  std::int64_t epoch = 0;
};

// Stored values are add-only.
enum class StepState : int { kPending = 1, kRunning = 2, kDone = 3, kFailed = 4 };
std::string_view StepStateName(StepState s);
std::optional<StepState> ParseStepState(std::string_view name);

struct JobStep {
  std::int64_t job_id = 0;
  int index = 0;  // 0-based position in the job's plan of steps
  StepState state = StepState::kPending;
  std::string raw_blob_hash;  // empty: no raw data yet
  std::string message;
  TimeUs updated_at_us = 0;
};

struct BlobInfo {
  std::string hash;  // lowercase hex SHA-256 of the content
  std::int64_t size_bytes = 0;
  TimeUs created_at_us = 0;
};

// A blob's content mapped read-only into memory (Store::MapBlob): read in place, never
// copied. `bytes` stays valid while `owner`, or any copy of it, lives.
struct MappedBlob {
  std::string hash;
  std::span<const std::byte> bytes;
  std::shared_ptr<const void> owner;
};

// The decision for one spec limit (docs/api.md "Decision rules"): the API's Verdict values
// without "VERDICT_". Stored as text names (DecisionName): add-only, never rename.
enum class Decision : int {
  kPass = 1,
  kFail = 2,
  kConditionalPass = 3,  // inside the limits, but by less than the guard band
  kConditionalFail = 4,  // outside the limits, but by less than the guard band
  kNotEvaluated = 5,     // the rule could not be applied (a guard band without an uncertainty)
};
// "PASS", "FAIL", "CONDITIONAL_PASS", "CONDITIONAL_FAIL", "NOT_EVALUATED".
std::string_view DecisionName(Decision d);
std::optional<Decision> ParseDecision(std::string_view name);
// PASS and CONDITIONAL_PASS: the value is within the limits (metrics.pass = 1).
bool IsWithinLimits(Decision d);

// Outcome of one spec limit for a result.
struct Verdict {
  std::string metric;
  double value = 0;
  std::string unit;
  std::optional<double> lower, upper;
  bool pass = false;  // within the limits: IsWithinLimits(decision)
  // Added with decision rules (schema migration 7), after the original fields. A verdict
  // stored before them has no decision (it is PASS or FAIL by `pass`, DecisionOf) and the
  // defaults below.
  std::optional<Decision> decision{};
  DecisionRule rule = DecisionRule::kSimpleAcceptance;
  double guard_band_multiple = 0;   // r; 0 under simple acceptance
  double expanded_uncertainty = 0;  // U of the value the guard band was formed from
  double guard_band = 0;            // w = r·U, in `unit`; 0 under simple acceptance
  std::string reason{};             // why: NOT_EVALUATED, a unit mismatch; may be empty
};
// The verdict's decision; PASS or FAIL by `pass` for one stored without it.
Decision DecisionOf(const Verdict& v);

// One reported number (indexed for trends by model, metric and time). The defaults of the
// last three fields are what a row stored before migration 6 reads as (docs/storage.md).
struct Metric {
  std::string metric;  // name
  double value = 0;
  std::string unit;
  // Standard uncertainty, in `unit`; 0 when not reported or not evaluated (below).
  double uncertainty = 0;
  TimeUs measured_at_us = 0;
  // The coverage factor k of the expanded uncertainty k·uncertainty (docs/methods.md §10).
  double coverage_factor = 2;
  // Effective degrees of freedom of `uncertainty`: > 0, +infinity when infinite;
  // nullopt when not known (rows stored before migration 6, an uncertainty not evaluated).
  std::optional<double> dof = std::nullopt;
  // False: the method did not evaluate an uncertainty for this value (`uncertainty` is
  // then 0): "not evaluated", which is not an uncertainty of 0.
  bool uncertainty_evaluated = true;
};

struct NewResult {
  std::int64_t job_id = 0;  // 0: a correction not tied to a running job
  std::int64_t dut_id = 0;
  std::string summary_json = "{}";  // analysis summary incl. effective options (JSON)
  std::string software_version;
  std::string reference_certificate;         // certificate number of the reference used
  std::vector<std::string> raw_blob_hashes;  // every blob must exist
  std::vector<Verdict> verdicts;
  bool pass = false;                       // overall verdict
  std::optional<std::int64_t> supersedes;  // result this one corrects
  std::vector<Metric> metrics;
  // Added in schema migration 7: the revision of the model's spec limits the verdicts were
  // formed against; nullopt for a result stored before revisions (when every model had only
  // the limits it was created with) or stored without one.
  std::optional<std::int64_t> limits_revision{};
};

// Immutable once stored. `content_hash` covers every field (docs/storage.md).
struct StoredResult {
  std::int64_t id = 0;
  NewResult r;
  TimeUs created_at_us = 0;
  std::string content_hash;
};

struct MetricPoint {
  std::int64_t result_id = 0;
  std::int64_t dut_id = 0;
  double value = 0;
  std::string unit;
  double uncertainty = 0;
  TimeUs measured_at_us = 0;
  std::string serial;                  // the DUT's serial
  std::optional<bool> pass;            // the metric's verdict; nullopt when no limit applied
  std::optional<Decision> decision{};  // the same in full (metrics.verdict); nullopt: no limit
  // As Metric's.
  double coverage_factor = 2;
  std::optional<double> dof = std::nullopt;
  bool uncertainty_evaluated = true;
};

// One hash-chained audit entry (docs/storage.md gives the canonical form).
struct AuditEntry {
  std::int64_t id = 0;
  TimeUs at_us = 0;
  std::string actor, action, entity_type, entity_id, reason;
  std::string details_json;  // stored verbatim; hashed as stored
  std::string prev_hash;     // 64 '0' for the first entry
  std::string entry_hash;
};

// Why a station can or cannot take a job at a given time.
struct StationReadiness {
  std::string station_id;
  bool free = false;                 // no running, analyzing or interrupted job
  bool certified = false;            // a reference certificate is valid
  std::string reason;                // empty when free and certified
  std::string not_certified_reason;  // the certificate problem alone; empty when certified
};

// One line of a verification report.
struct VerifyCheck {
  std::string name;                   // e.g. "audit chain"
  std::vector<std::string> problems;  // empty: the check passed
  std::string summary;                // e.g. "1234 entries"
  bool ok() const { return problems.empty(); }
};

struct VerifyReport {
  std::vector<VerifyCheck> checks;
  bool ok() const {
    for (const VerifyCheck& c : checks) {
      if (!c.ok()) return false;
    }
    return true;
  }
};

}  // namespace gyrocal::storage
