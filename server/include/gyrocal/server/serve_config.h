// The server config of `gyrocal serve` (docs/server.md): a TOML file with [server],
// [[token]], [retry], [limits], [site] and [[station]] (+ [station.certificate]) tables. Errors
// name file:line:column and the key.
//
// Thread-safety: value types and free functions.
#pragma once

#include <chrono>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/server/access.h"
#include "gyrocal/server/clock.h"
#include "gyrocal/server/job_admission.h"
#include "gyrocal/server/job_engine.h"
#include "gyrocal/storage/store.h"

namespace gyrocal::server {

struct ServeCertificate {
  std::string number;
  std::string issuer;
  storage::TimeUs calibrated_on_us = 0;  // ISO date, 00:00 UTC
  storage::TimeUs due_on_us = 0;
  double relative_uncertainty = 0;  // k = 1, of the reference rate/angle scale
};

struct ServeStation {
  std::string id;
  std::string kind;  // rate_table | position_table | vibration_exciter | shock_table
  std::string modbus_host = "127.0.0.1";
  int modbus_port = 0;
  std::string topic;                   // default gyrocal_samples_<id>
  std::vector<std::string> job_types;  // default from kind
  double grating_pitch_deg = 0;
  std::optional<ServeCertificate> certificate;
};

struct ServeConfig {
  std::string address = "127.0.0.1:50051";
  std::string data_dir;
  // [server] tls_cert / tls_key: PEM files (relative paths: from the config file's folder).
  // Both or neither; with them the API is served over TLS only. LoadServeConfig reads the
  // files into the *_pem fields.
  std::string tls_cert_file, tls_key_file;
  std::string tls_cert_pem, tls_key_pem;
  // Job lease (JobEngineOptions::lease_duration); renewed every lease_s / 6. After a crash a
  // restarted server resumes the job once the lease has expired.
  double lease_s = 60;
  std::vector<ApiToken> tokens;
  RetryPolicy retry;
  // [limits]: every job's bounds (job_limits.h), at admission and in the procedures.
  JobLimits limits;
  double latitude_deg = 0, height_m = 0, heading_deg = 0, gravity_mps2 = 0;
  // [site] latitude_uncertainty_deg, heading_uncertainty_deg (standard uncertainties, >= 0);
  // NaN when not stated: the multi-position method's defaults apply (docs/methods.md §9.6).
  double latitude_uncertainty_deg = std::numeric_limits<double>::quiet_NaN();
  double heading_uncertainty_deg = std::numeric_limits<double>::quiet_NaN();
  std::vector<ServeStation> stations;
};

Result<ServeConfig> LoadServeConfig(const std::string& path);
Result<ServeConfig> ParseServeConfig(const std::string& text, const std::string& source);

// Default job types of a station kind (job_types.h StationKinds; empty for an unknown kind).
std::vector<std::string> DefaultJobTypes(const std::string& kind);

// Creates the configured stations and adds their certificates when missing (idempotent).
// An existing station whose row differs from the config (kind, endpoint, job types as a
// set, topic, grating pitch) is updated to the config, with an audit entry; when the store
// refuses (a job is running or analyzing on it) the stored row is kept and a warning logged.
Status ProvisionStations(storage::Store& store, const ServeConfig& config, Clock& clock);

// The engine's stations: each table is connected once to read its capabilities, then its
// stream's sample rate is read (ReadStationSampleRate; unknown, 0, with a warning when no
// block comes within kSampleRateTimeout), and every context carries config.limits. A station
// that cannot be reached is logged, listed in `unreachable`, marked not reachable in `api`
// (SubmitJob does not route to it) and not available in `entries` (the engine claims no
// job for it); `gyrocal serve` probes it again until it answers.
struct ServeStations {
  std::map<std::string, StationEntry> entries;
  std::vector<ApiStation> api;
  std::vector<std::string> unreachable;
};
// `owner_id`: the id every table is claimed under (the register map's owner lease; 0:
// claim nothing). A table that another owner holds is read (read-only) but not claimed:
// its station is reachable for the API, its entry carries `held_by`, and the engine claims
// its jobs only once it holds the table itself.
ServeStations ConnectStations(const ServeConfig& config, std::uint64_t owner_id = 0);
// Reads the station's table over a read-only connection (nothing is claimed or sent): its
// capabilities and, when another owner than `owner_id` holds its lease, who
// ("turntable at HOST:PORT is owned by 0x… (lease S s left)").
struct StationTable {
  hardware::Capabilities capabilities;
  std::string held_by;  // "" when nobody else holds the table
};
Result<StationTable> ReadStationTable(const ServeStation& station, std::uint64_t owner_id);
// Subscribes to the station's sample stream and returns its rate (1 / the first block's
// dt_s, station Hz); DEADLINE_EXCEEDED when no publisher or no block comes within `timeout`
// each.
inline constexpr std::chrono::milliseconds kSampleRateTimeout{2000};
Result<double> ReadStationSampleRate(const ServeStation& station,
                                     std::chrono::milliseconds timeout = kSampleRateTimeout);
// ReadStationSampleRate, or 0 (unknown) with a warning on the log saying that the checks
// that need the rate wait until the job's steps start.
double ReadSampleRateOrUnknown(const ServeStation& station);

}  // namespace gyrocal::server
