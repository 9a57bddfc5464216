// The gyrocal subcommands, independent of the argument parser (CLI11 lives in main.cc
// only; it is expensive to compile). Each Run* returns the process exit status.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;   // something outside the input went wrong
inline constexpr int kExitBadInput = 2;  // bad arguments or bad input data

// Prints "gyrocal: error: <message>" on one line to stderr; returns kExitBadInput for
// errors caused by the input (invalid argument, not found, permission, out of range,
// failed precondition) and kExitFailure otherwise.
int ReportError(const Status& status);
// kExitOk for OK, else ReportError(status).
inline int ExitCode(const Status& status) { return status.ok() ? kExitOk : ReportError(status); }

struct GlobalArgs {
  int threads = 0;  // 0: one per hardware thread
};

struct AnalyzeAllanArgs {
  std::string input;   // CSV, .npy, or a step blob of the store (docs/storage.md)
  std::string column;  // name or 0-based index; empty: the file must have one column
  double rate_hz = 0;
  bool rate_given = false;  // false: a step blob's own rate (1 / dt_s); CSV and .npy need one
  std::string taus = "octave";
  std::string units = "dps";
  double confidence = 0.682689492137086;
  bool modified = false;  // also MDEV
  bool hadamard = false;  // also OHDEV
  bool no_fit = false;
  bool json = false;
};
int RunAnalyzeAllan(const GlobalArgs& g, const AnalyzeAllanArgs& a);

struct AnalyzeRateArgs {
  std::string input;
  bool polynomial = false;
  std::string poly_terms = "abs,square,cube";
  bool json = false;
};
int RunAnalyzeRate(const GlobalArgs& g, const AnalyzeRateArgs& a);

// gyrocal analyze sine: one frequency, columns t,reference,output.
struct AnalyzeSineArgs {
  std::string input;
  double frequency_hz = 0;
  std::string reference = "angle";   // quantity of the reference channel: angle|rate|acceleration
  std::string dut = "rate";          // quantity the DUT senses: angle|rate|acceleration
  bool free_frequency = false;       // 4-parameter fit on the DUT (own clock)
  bool no_drift = false;             // no linear drift column
  bool no_trim = false;              // use the whole record, not whole periods
  double reference_uncertainty = 0;  // relative, reference amplitude (certificate)
  double reference_phase_uncertainty_deg = 0;  // reference phase (certificate)
  double timing_uncertainty_s = 0;             // inter-channel time skew
  bool json = false;
};
int RunAnalyzeSine(const GlobalArgs& g, const AnalyzeSineArgs& a);

// gyrocal analyze response: columns frequency_hz,sensitivity,phase_lag_deg.
struct AnalyzeResponseArgs {
  std::string input;
  std::string model = "auto";  // auto|delay|lowpass2_delay
  bool json = false;
};
int RunAnalyzeResponse(const GlobalArgs& g, const AnalyzeResponseArgs& a);

// gyrocal analyze shock: columns t,angle,output or t,ux,uy,output.
struct AnalyzeShockArgs {
  std::string input;
  std::string reference = "angle";         // angle|quadrature
  double grating_pitch_deg = 0;            // angle per signal period (quadrature only)
  std::string dut = "rate";                // rate|acceleration|angle
  double cutoff_factor = 10;               // k in f_c = k/T
  double min_width_s = 1e-3;               // shortest pulse to detect (detection low-pass)
  std::string differentiator = "central";  // central|dft
  bool json = false;
};
int RunAnalyzeShock(const GlobalArgs& g, const AnalyzeShockArgs& a);

// gyrocal analyze multiposition: one row per position,
// position,ax_mps2,ay_mps2,az_mps2,gx_dph,gy_dph,gz_dph.
struct AnalyzeMultipositionArgs {
  std::string input;
  int scheme = 0;  // 8 or 16
  double latitude_deg = 0;
  bool latitude_given = false;
  double height_m = 0;
  double heading_deg = 0;
  double gravity_mps2 = 0;  // 0: WGS-84 normal gravity at latitude and height
  bool json = false;
};
int RunAnalyzeMultiposition(const GlobalArgs& g, const AnalyzeMultipositionArgs& a);

struct SynthStaticArgs {
  std::string preset = "tactical";
  double duration_s = 3600;
  double rate_hz = 100;
  double input_rate_dps = 0;  // true rate seen by the gyro (e.g. Earth rate component)
  std::uint64_t seed = 1;
  std::string output;  // .npy or .csv
  std::string truth;   // optional JSON file with the true parameters
};
int RunSynthStatic(const GlobalArgs& g, const SynthStaticArgs& a);

struct SynthRateArgs {
  std::string preset = "fog-analog";
  std::string rates_dps = "1,2,5,10,20,50,100,200,400";
  double dwell_s = 10;
  double rate_hz = 100;
  std::uint64_t seed = 1;
  std::string output;  // .csv (columns rate_dps,output) or .npy (2 columns)
  std::string truth;
};
int RunSynthRate(const GlobalArgs& g, const SynthRateArgs& a);

// gyrocal sim: the simulated lab (docs/simulator.md).
struct SimArgs {
  std::string config;      // lab TOML file
  double speed = 1;        // simulated seconds per wall second
  std::uint64_t seed = 1;  // lab seed: DUT truths and noise
  std::string truth_dir;   // write <station>.json truths and lab.json here
  double duration_s = 0;   // wall seconds to run; 0: until SIGINT/SIGTERM
};
int RunSim(const GlobalArgs& g, const SimArgs& a);

// gyrocal record: command one station over Modbus and write its DDS stream to a file.
struct RecordArgs {
  std::string station;  // station id (DDS topic gyrocal_samples_<id>)
  std::string host = "127.0.0.1";
  int port = 0;    // the station's Modbus TCP port
  int domain = 0;  // DDS domain
  int axis = 0;
  std::optional<double> move_deg, hold_rate_dps;
  std::string sine;           // "HZ:AMPLITUDE_DEG"
  std::string shock;          // "PEAK_DPS2:WIDTH_S"
  bool wait_settled = false;  // start recording when the table reports settled
  double pre_s = 0;           // station seconds recorded before the command
  double duration_s = 0;      // station seconds recorded (after the command or settling)
  std::string select;         // "name=channel,..." (default: every channel, own names)
  std::string output;         // .csv or .npy; first column t
  // Wall seconds to keep retrying the first Modbus connection (0: one attempt).
  double connect_timeout_s = 5;
};
int RunRecord(const GlobalArgs& g, const RecordArgs& a);

// gyrocal verify: audit chain, blobs, results and database integrity (docs/storage.md).
// gyrocal validate: a procedure run M times against the simulated lab, every metric compared
// with the truth (docs/validation.md).
struct ValidateArgs {
  std::string procedure;
  int runs = 20;
  std::uint64_t seed = 1;
  double speed = 0;  // 0: the procedure's default
  bool json = false;
};
int RunValidate(const GlobalArgs& g, const ValidateArgs& a);

struct VerifyArgs {
  std::string data_dir;  // empty: $GYROCAL_DATA_DIR, else ./gyrocal-data
};
int RunVerify(const GlobalArgs& g, const VerifyArgs& a);

// gyrocal serve: the gRPC server (docs/server.md).
struct ServeArgs {
  std::string config;    // server TOML file
  std::string data_dir;  // overrides server.data_dir
};
int RunServe(const GlobalArgs& g, const ServeArgs& a);

// ---- Client verbs on the gRPC API (docs/cli.md; code in cli/client_*.cc) ----

inline constexpr int kExitJobsNotCompleted = 3;  // watch: a job FAILED or was CANCELLED

// Connection settings of every client verb.
struct ClientArgs {
  std::string server;     // HOST:PORT; empty: $GYROCAL_SERVER, else 127.0.0.1:50051
  std::string token;      // empty: $GYROCAL_TOKEN; sent as "authorization: Bearer <token>"
  std::string ca_cert;    // PEM file of the CA for TLS; empty: $GYROCAL_CA_CERT, else plaintext
  double timeout_s = 10;  // deadline of each unary RPC, s
  bool json = false;      // print protobuf JSON (one object) instead of text
};

// gyrocal models [list|get|create].
struct ModelsArgs {
  ClientArgs client;
  std::string model_id;  // get, create, revise-limits
  // create: a DutModel in protobuf JSON; revise-limits: a ReviseSpecLimitsRequest
  // ({"spec_limits": [...]}). decision_rule may be short: "guard_band", "simple_acceptance".
  std::string file;
  std::string kind;                   // create: gyro|imu|angular_accelerometer
  std::vector<std::string> channels;  // create: NAME:UNIT
  std::string manufacturer, display_name;
  // create, revise-limits: METRIC:LOWER:UPPER[:UNIT[:RULE[:R]]], an empty side unbounded,
  // RULE simple_acceptance (default) or guard_band, R its multiple (default 1).
  std::vector<std::string> limits;
  std::int64_t revision = 0;       // get: that revision of the limits (0: the current one)
  std::string reason;              // revise-limits: required
  std::int64_t base_revision = 0;  // revise-limits: must be the current one (0: any)
};
int RunModelsList(const GlobalArgs& g, const ModelsArgs& a);
int RunModelsGet(const GlobalArgs& g, const ModelsArgs& a);
int RunModelsCreate(const GlobalArgs& g, const ModelsArgs& a);
int RunModelsReviseLimits(const GlobalArgs& g, const ModelsArgs& a);

// gyrocal duts [list|get|create].
struct DutsArgs {
  ClientArgs client;
  std::string dut_id;    // get
  std::string model_id;  // list filter; create
  std::string serial;    // create
};
int RunDutsList(const GlobalArgs& g, const DutsArgs& a);
int RunDutsGet(const GlobalArgs& g, const DutsArgs& a);
int RunDutsCreate(const GlobalArgs& g, const DutsArgs& a);

// gyrocal stations [list|get|add-certificate].
struct StationsArgs {
  ClientArgs client;
  std::string station_id;             // get, add-certificate
  std::string number, issuer;         // add-certificate
  std::string calibrated_on, due_on;  // YYYY-MM-DD
  std::string uncertainty, reason;
};
int RunStationsList(const GlobalArgs& g, const StationsArgs& a);
int RunStationsGet(const GlobalArgs& g, const StationsArgs& a);
int RunStationsAddCertificate(const GlobalArgs& g, const StationsArgs& a);

// gyrocal submit: one job (--type) or a plan (--plan FILE).
struct SubmitArgs {
  ClientArgs client;
  std::string dut_id;
  std::string type;       // short name or JOB_TYPE_*
  std::string params;     // protobuf JSON of the type's params message, or @FILE
  std::string plan_file;  // {"jobs": [JobSpec, ...]}
  int priority = 0;
  std::string request_id;  // empty: a new UUID v4 (printed)
};
int RunSubmit(const GlobalArgs& g, const SubmitArgs& a);
// "multiposition, rate_scale_factor, ... or shock_delay": the job types (the registry of
// server/include/gyrocal/server/job_types.h), for --type's help.
std::string JobTypeNames();

// gyrocal jobs [list|get|cancel].
struct JobsArgs {
  ClientArgs client;
  std::string job_id;               // get, cancel
  std::vector<std::string> states;  // list filter: queued|running|...
  std::string dut_id, station_id, plan_id;
  int limit = 50;      // list: at most this many jobs (pages are followed)
  std::string reason;  // cancel
};
int RunJobsList(const GlobalArgs& g, const JobsArgs& a);
int RunJobsGet(const GlobalArgs& g, const JobsArgs& a);
int RunJobsCancel(const GlobalArgs& g, const JobsArgs& a);

// gyrocal watch: exit 0 when every job COMPLETED, kExitJobsNotCompleted when any FAILED or
// was CANCELLED.
struct WatchArgs {
  ClientArgs client;
  std::vector<std::string> job_ids;
  std::string plan_id;
  double reconnect_s = 30;  // retry an UNAVAILABLE stream every second for this long
};
int RunWatch(const GlobalArgs& g, const WatchArgs& a);

// gyrocal result RESULT_ID | --job JOB_ID | --plan PLAN_ID.
struct ResultArgs {
  ClientArgs client;
  std::string result_id, job_id, plan_id;
};
int RunResult(const GlobalArgs& g, const ResultArgs& a);

// gyrocal trend: one metric of one model over time.
struct TrendArgs {
  ClientArgs client;
  std::string model_id, metric;
  std::string since, until;  // YYYY-MM-DD[THH:MM:SSZ]
  int max_points = 0;        // 0: the server's default
  bool csv = false;
};
int RunTrend(const GlobalArgs& g, const TrendArgs& a);

// gyrocal verify against a server: true when `client.server` is set, or GYROCAL_SERVER is
// set and `data_dir` is empty.
bool VerifyUsesServer(const ClientArgs& client, const std::string& data_dir);
int RunVerifyServer(const GlobalArgs& g, const ClientArgs& a);

}  // namespace gyrocal::cli
