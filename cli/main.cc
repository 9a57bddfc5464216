// gyrocal: one binary, subcommands. This file only parses arguments (CLI11) and
// dispatches; the work is in the Run* functions (commands.h).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <string>

#include "cli/commands.h"
#include "cli/logging.h"
#include "cli/version.h"

namespace {

using gyrocal::cli::kExitBadInput;

// --server, --token, --ca-cert, --timeout and (when `json`) --json of a client verb.
void AddConnection(CLI::App* s, gyrocal::cli::ClientArgs& c, bool json = true);

// Registers the analyze subcommands; `run` gets the function to call once parsing is done.
void AddAnalyze(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  CLI::App* analyze = app.add_subcommand("analyze", "Analyse a recorded file offline");
  analyze->require_subcommand(1);

  static gyrocal::cli::AnalyzeAllanArgs allan;
  CLI::App* a = analyze->add_subcommand(
      "allan", "Overlapping Allan deviation of a static rate record, with noise terms");
  a->add_option("--input", allan.input,
                "Record file: CSV with a header row, .npy, or a step blob of the store")
      ->required();
  a->add_option("--column", allan.column,
                "Column name or 0-based index (needed when the "
                "file has several columns)");
  CLI::Option* allan_rate =
      a->add_option("--rate", allan.rate_hz,
                    "Sample rate, Hz (required for CSV and .npy; a step blob carries its own)");
  a->add_option("--taus", allan.taus, "octave (default), log:N, or seconds t1,t2,...");
  a->add_option("--units", allan.units, "Unit of the samples: dps (default), dph, radps");
  a->add_option("--confidence", allan.confidence,
                "Two-sided confidence of adev_lo/adev_hi (default 0.6827 = 1 sigma)");
  a->add_flag("--mdev", allan.modified, "Also compute the modified Allan deviation");
  a->add_flag("--hdev", allan.hadamard, "Also compute the overlapping Hadamard deviation");
  a->add_flag("--no-fit", allan.no_fit, "Skip the IEEE 952 noise-term fit");
  a->add_flag("--json", allan.json, "Print one JSON object (docs/analysis-json.md)");
  a->callback([&, allan_rate] {
    allan.rate_given = allan_rate->count() > 0;
    run = [&] { return gyrocal::cli::RunAnalyzeAllan(g, allan); };
  });

  static gyrocal::cli::AnalyzeRateArgs rate;
  CLI::App* r = analyze->add_subcommand(
      "rate", "Rate-table scale factor, nonlinearity and asymmetry from step means");
  r->add_option("--input", rate.input, "File with columns rate_dps,output (one row per step)")
      ->required();
  r->add_flag("--poly", rate.polynomial, "Also fit the polynomial model");
  r->add_option("--poly-terms", rate.poly_terms,
                "Polynomial terms beyond bias + k1: any of abs,square,cube (default all)");
  r->add_flag("--json", rate.json, "Print one JSON object (docs/analysis-json.md)");
  r->callback([&] { run = [&] { return gyrocal::cli::RunAnalyzeRate(g, rate); }; });
  static gyrocal::cli::AnalyzeSineArgs sine;
  CLI::App* sn = analyze->add_subcommand(
      "sine", "Sensitivity and phase lag at one frequency (sine fit of reference and output)");
  sn->add_option("--input", sine.input, "File with columns t,reference,output")->required();
  sn->add_option("--frequency", sine.frequency_hz, "Excitation frequency, Hz")->required();
  sn->add_option("--reference", sine.reference,
                 "Quantity of the reference channel: angle (default), rate, acceleration")
      ->check(CLI::IsMember({"angle", "rate", "acceleration"}));
  sn->add_option("--dut", sine.dut, "Quantity the DUT senses: rate (default), angle, acceleration")
      ->check(CLI::IsMember({"angle", "rate", "acceleration"}));
  sn->add_flag("--free-frequency", sine.free_frequency,
               "Fit the DUT with a free frequency (4-parameter fit; DUT on its own clock)");
  sn->add_flag("--no-drift", sine.no_drift, "Fit without the linear drift column");
  sn->add_flag("--no-trim", sine.no_trim, "Use the whole record, not whole periods");
  sn->add_option("--reference-uncertainty", sine.reference_uncertainty,
                 "Relative standard uncertainty of the reference amplitude (certificate)");
  sn->add_option("--reference-phase-uncertainty-deg", sine.reference_phase_uncertainty_deg,
                 "Standard uncertainty of the reference phase, deg (certificate)");
  sn->add_option("--timing-uncertainty-s", sine.timing_uncertainty_s,
                 "Standard uncertainty of the time skew between the channels, s");
  sn->add_flag("--json", sine.json, "Print one JSON object (docs/analysis-json.md)");
  sn->callback([&] { run = [&] { return gyrocal::cli::RunAnalyzeSine(g, sine); }; });

  static gyrocal::cli::AnalyzeResponseArgs response;
  CLI::App* rs = analyze->add_subcommand(
      "response", "Frequency-response model fit: DC sensitivity, delay, -3 dB bandwidth");
  rs->add_option("--input", response.input,
                 "File with columns frequency_hz,sensitivity,phase_lag_deg")
      ->required();
  rs->add_option("--model", response.model, "Model: auto (default), delay, lowpass2_delay")
      ->check(CLI::IsMember({"auto", "delay", "lowpass2_delay"}));
  rs->add_flag("--json", response.json, "Print one JSON object (docs/analysis-json.md)");
  rs->callback([&] { run = [&] { return gyrocal::cli::RunAnalyzeResponse(g, response); }; });

  static gyrocal::cli::AnalyzeShockArgs shock;
  CLI::App* sh = analyze->add_subcommand(
      "shock", "Half-sine angular shock: per-pulse width, peaks, sensitivity and delay");
  sh->add_option("--input", shock.input, "File with columns t,angle,output or t,ux,uy,output")
      ->required();
  sh->add_option("--reference", shock.reference,
                 "Reference channel: angle (default) or quadrature (raw ux,uy)")
      ->check(CLI::IsMember({"angle", "quadrature"}));
  sh->add_option("--grating-pitch-deg", shock.grating_pitch_deg,
                 "Angle per quadrature signal period, deg (needed with --reference quadrature)");
  sh->add_option("--dut", shock.dut, "Quantity the DUT senses: rate (default), acceleration, angle")
      ->check(CLI::IsMember({"angle", "rate", "acceleration"}));
  sh->add_option("--cutoff-factor", shock.cutoff_factor,
                 "Low-pass cut-off f_c = K/T for the pulse width T (default 10)");
  sh->add_option("--min-width-s", shock.min_width_s,
                 "Shortest pulse width to detect, s: the detection low-pass is min(3/W, fs/8) "
                 "(default 0.001; about half the pulse width keeps a noisy reference's floor low)");
  sh->add_option("--differentiator", shock.differentiator,
                 "Angle differentiation: central (differences, default) or dft")
      ->check(CLI::IsMember({"central", "dft"}));
  sh->add_flag("--json", shock.json, "Print one JSON object (docs/analysis-json.md)");
  sh->callback([&] { run = [&] { return gyrocal::cli::RunAnalyzeShock(g, shock); }; });

  static gyrocal::cli::AnalyzeMultipositionArgs mp;
  CLI::App* m = analyze->add_subcommand("multiposition",
                                        "8/16-position calibration with Earth rate and gravity");
  m->add_option(
       "--input", mp.input,
       "File with one row per position: position,ax_mps2,ay_mps2,az_mps2,gx_dph,gy_dph,gz_dph")
      ->required();
  m->add_option("--scheme", mp.scheme, "Position scheme: 8 or 16")
      ->required()
      ->check(CLI::IsMember({8, 16}));
  CLI::Option* lat = m->add_option("--latitude-deg", mp.latitude_deg, "Site latitude, deg")
                         ->required()
                         ->check(CLI::Range(-90.0, 90.0));
  m->add_option("--height-m", mp.height_m, "Site height above the ellipsoid, m (default 0)");
  m->add_option("--heading-deg", mp.heading_deg,
                "Table heading, deg clockwise from North seen from above (default 0)");
  m->add_option("--gravity-mps2", mp.gravity_mps2,
                "Measured local gravity, m/s^2 (default: WGS-84 normal gravity)");
  m->add_flag("--json", mp.json, "Print one JSON object (docs/analysis-json.md)");
  m->callback([&, lat] {
    mp.latitude_given = lat->count() > 0;
    run = [&] { return gyrocal::cli::RunAnalyzeMultiposition(g, mp); };
  });
}

void AddSynth(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  CLI::App* synth =
      app.add_subcommand("synth", "Write a simulated gyro record with known error parameters");
  synth->require_subcommand(1);

  static gyrocal::cli::SynthStaticArgs st;
  CLI::App* s = synth->add_subcommand("static", "A static rate record (for analyze allan)");
  s->add_option("--preset", st.preset,
                "Gyro preset (fog-analog, tactical, consumer-mems, "
                "navigation)");
  s->add_option("--duration", st.duration_s, "Record length, s");
  s->add_option("--rate", st.rate_hz, "Sample rate, Hz");
  s->add_option("--input-rate-dps", st.input_rate_dps, "True input rate, deg/s (default 0)");
  s->add_option("--seed", st.seed, "Random seed");
  s->add_option("--output", st.output, "Output file (.npy or .csv), rate in deg/s")->required();
  s->add_option("--truth", st.truth, "Write the true parameters to this JSON file");
  s->callback([&] { run = [&] { return gyrocal::cli::RunSynthStatic(g, st); }; });

  static gyrocal::cli::SynthRateArgs rt;
  CLI::App* r = synth->add_subcommand("rate", "Rate-table step means (for analyze rate)");
  r->add_option("--preset", rt.preset, "Gyro preset");
  r->add_option("--rates", rt.rates_dps, "Rates, deg/s; each is applied in both directions");
  r->add_option("--dwell", rt.dwell_s, "Averaging time per step, s");
  r->add_option("--rate", rt.rate_hz, "Sample rate, Hz");
  r->add_option("--seed", rt.seed, "Random seed");
  r->add_option("--output", rt.output, "Output file (.csv or .npy)")->required();
  r->add_option("--truth", rt.truth, "Write the true parameters to this JSON file");
  r->callback([&] { run = [&] { return gyrocal::cli::RunSynthRate(g, rt); }; });
}

void AddSim(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  static gyrocal::cli::SimArgs sim;
  CLI::App* s = app.add_subcommand(
      "sim", "Run the simulated lab: turntables over Modbus TCP and samples over DDS, on loopback");
  s->add_option("--config", sim.config, "Lab file (TOML), e.g. deploy/lab-sim.toml")->required();
  s->add_option("--speed", sim.speed, "Simulated seconds per wall second (default 1)")
      ->check(CLI::PositiveNumber);
  s->add_option("--seed", sim.seed, "Lab seed for DUT truths and noise (default 1)");
  s->add_option("--truth-dir", sim.truth_dir,
                "Write each station's true parameters to DIR/<station>.json");
  s->add_option("--duration", sim.duration_s,
                "Stop after this many wall seconds (default: run until SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  s->callback([&] { run = [&] { return gyrocal::cli::RunSim(g, sim); }; });
}

void AddRecord(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  static gyrocal::cli::RecordArgs rec;
  CLI::App* r = app.add_subcommand(
      "record", "Command one station over Modbus and record its DDS sample stream to a file");
  r->add_option("--station", rec.station, "Station id (DDS topic gyrocal_samples_<id>)")
      ->required();
  r->add_option("--port", rec.port, "The station's Modbus TCP port")->required();
  r->add_option("--host", rec.host, "The station's Modbus host (default 127.0.0.1)");
  r->add_option("--domain", rec.domain, "DDS domain (default 0)");
  r->add_option("--axis", rec.axis, "Table axis of the command (default 0)");
  r->add_option("--move-deg", rec.move_deg, "Command: move to this angle, deg");
  r->add_option("--hold-rate-dps", rec.hold_rate_dps, "Command: hold this rate, deg/s");
  r->add_option("--sine", rec.sine, "Command: sine HZ:AMPLITUDE_DEG");
  r->add_option("--shock", rec.shock, "Command: half-sine shock PEAK_DPS2:WIDTH_S");
  r->add_flag("--wait-settled", rec.wait_settled, "Start recording when the table reports settled");
  r->add_option("--pre", rec.pre_s, "Station seconds to record before the command (default 0)");
  r->add_option("--duration", rec.duration_s, "Station seconds to record")->required();
  r->add_option("--select", rec.select,
                "Columns to write as NAME=CHANNEL,... (default: every channel)");
  r->add_option("--output", rec.output, "Output file (.csv or .npy); first column t")->required();
  r->add_option("--connect-timeout", rec.connect_timeout_s,
                "Seconds to keep retrying the first connection to the station (default 5)");
  r->callback([&] { run = [&] { return gyrocal::cli::RunRecord(g, rec); }; });
}

void AddVerify(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  static gyrocal::cli::VerifyArgs verify;
  CLI::App* v = app.add_subcommand(
      "verify",
      "Check the store: database integrity, audit chain, blob hashes, results (--server: the "
      "server's store)");
  v->add_option("--data-dir", verify.data_dir,
                "Data directory (default: $GYROCAL_DATA_DIR, else ./gyrocal-data)");
  // With --server (or $GYROCAL_SERVER and no --data-dir): the server's VerifyRecords.
  static gyrocal::cli::ClientArgs remote;
  AddConnection(v, remote, /*json=*/false);
  v->callback([&] {
    run = [&] {
      return gyrocal::cli::VerifyUsesServer(remote, verify.data_dir)
                 ? gyrocal::cli::RunVerifyServer(g, remote)
                 : gyrocal::cli::RunVerify(g, verify);
    };
  });
}

void AddValidate(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  static gyrocal::cli::ValidateArgs val;
  CLI::App* v = app.add_subcommand(
      "validate",
      "Run a procedure M times against the simulated lab and compare every metric with the "
      "truth (docs/validation.md)");
  v->add_option("--procedure", val.procedure,
                "multiposition|rate_scale_factor|allan_variance|frequency_response|shock_delay")
      ->required();
  v->add_option("--runs", val.runs, "Runs M (default 20)")->check(CLI::PositiveNumber);
  v->add_option("--seed", val.seed, "Seed of the first run; run i uses S + i (default 1)");
  v->add_option("--speed", val.speed,
                "Simulated seconds per clock second of the stations (default: the procedure's)")
      ->check(CLI::NonNegativeNumber);
  v->add_flag("--json", val.json, "Print JSON");
  v->callback([&] { run = [&] { return gyrocal::cli::RunValidate(g, val); }; });
}

void AddServe(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  static gyrocal::cli::ServeArgs serve;
  CLI::App* v =
      app.add_subcommand("serve", "Run the gRPC server (docs/server.md) until SIGINT/SIGTERM");
  v->add_option("--config", serve.config, "Server file (TOML), e.g. deploy/gyrocal-server.toml")
      ->required();
  v->add_option("--data-dir", serve.data_dir, "Data directory (overrides server.data_dir)");
  v->callback([&] { run = [&] { return gyrocal::cli::RunServe(g, serve); }; });
}

// The client verbs (docs/cli.md): connection options on every verb and verb group.
void AddConnection(CLI::App* s, gyrocal::cli::ClientArgs& c, bool json) {
  s->add_option("--server", c.server,
                "Server HOST:PORT (default: $GYROCAL_SERVER, else 127.0.0.1:50051)");
  s->add_option("--token", c.token, "Bearer token (default: $GYROCAL_TOKEN)");
  s->add_option("--ca-cert", c.ca_cert,
                "CA certificate (PEM) for TLS (default: $GYROCAL_CA_CERT; none: plaintext)");
  s->add_option("--timeout", c.timeout_s, "Deadline of each call, s (default 10)")
      ->check(CLI::PositiveNumber);
  if (json) s->add_flag("--json", c.json, "Print protobuf JSON (one object)");
}

void AddCatalogVerbs(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  using namespace gyrocal::cli;  // NOLINT: the Run* functions
  static ModelsArgs models;
  CLI::App* m =
      app.add_subcommand("models", "DUT models: list (default), get, create, revise-limits");
  AddConnection(m, models.client);
  CLI::App* ml = m->add_subcommand("list", "List the DUT models");
  AddConnection(ml, models.client);
  ml->callback([&] { run = [&] { return RunModelsList(g, models); }; });
  CLI::App* mg = m->add_subcommand("get", "Show one DUT model");
  mg->add_option("MODEL_ID", models.model_id, "Model id")->required();
  mg->add_option("--revision", models.revision,
                 "Show that revision of the spec limits (default: the current one)")
      ->check(CLI::PositiveNumber);
  AddConnection(mg, models.client);
  mg->callback([&] { run = [&] { return RunModelsGet(g, models); }; });
  CLI::App* mc = m->add_subcommand("create", "Create a DUT model (admin); prints it");
  mc->add_option("--file", models.file, "A DutModel in protobuf JSON");
  mc->add_option("--model-id", models.model_id, "Model id, [a-z0-9_-]{1,64}");
  mc->add_option("--kind", models.kind, "gyro, imu or angular_accelerometer");
  mc->add_option("--channel", models.channels, "Output channel NAME:UNIT (repeatable)");
  mc->add_option("--manufacturer", models.manufacturer, "Manufacturer");
  mc->add_option("--display-name", models.display_name, "Display name");
  constexpr const char* kLimitHelp =
      "Spec limit METRIC:LOWER:UPPER[:UNIT[:RULE[:R]]] (repeatable; empty LOWER/UPPER: "
      "unbounded; RULE simple_acceptance or guard_band, R its multiple, default 1)";
  mc->add_option("--limit", models.limits, kLimitHelp);
  AddConnection(mc, models.client);
  mc->callback([&] { run = [&] { return RunModelsCreate(g, models); }; });
  CLI::App* mr = m->add_subcommand(
      "revise-limits", "Replace a model's spec limits by a new revision (admin); prints the model");
  mr->add_option("MODEL_ID", models.model_id, "Model id")->required();
  mr->add_option("--limit", models.limits, kLimitHelp);
  mr->add_option("--file", models.file,
                 "The new limits as protobuf JSON {\"spec_limits\": [...]} (instead of --limit)");
  mr->add_option("--reason", models.reason, "Why (required; goes to the audit log)");
  mr->add_option("--base-revision", models.base_revision,
                 "Refuse unless this is the current revision (someone revised it meanwhile)")
      ->check(CLI::PositiveNumber);
  AddConnection(mr, models.client);
  mr->callback([&] { run = [&] { return RunModelsReviseLimits(g, models); }; });
  m->callback([&, m] {
    if (m->get_subcommands().empty()) run = [&] { return RunModelsList(g, models); };
  });

  static DutsArgs duts;
  CLI::App* d = app.add_subcommand("duts", "Devices under test: list (default), get, create");
  d->add_option("--model", duts.model_id, "Only the DUTs of this model");
  AddConnection(d, duts.client);
  CLI::App* dl = d->add_subcommand("list", "List the DUTs");
  dl->add_option("--model", duts.model_id, "Only the DUTs of this model");
  AddConnection(dl, duts.client);
  dl->callback([&] { run = [&] { return RunDutsList(g, duts); }; });
  CLI::App* dg = d->add_subcommand("get", "Show one DUT");
  dg->add_option("DUT_ID", duts.dut_id, "DUT id")->required();
  AddConnection(dg, duts.client);
  dg->callback([&] { run = [&] { return RunDutsGet(g, duts); }; });
  CLI::App* dc = d->add_subcommand("create", "Register a DUT; prints 'dut_id: N'");
  dc->add_option("--model", duts.model_id, "Model id")->required();
  dc->add_option("--serial", duts.serial, "Serial number (unique within the model)")->required();
  AddConnection(dc, duts.client);
  dc->callback([&] { run = [&] { return RunDutsCreate(g, duts); }; });
  d->callback([&, d] {
    if (d->get_subcommands().empty()) run = [&] { return RunDutsList(g, duts); };
  });

  static StationsArgs st;
  CLI::App* s = app.add_subcommand("stations", "Stations: list (default), get, add-certificate");
  AddConnection(s, st.client);
  CLI::App* sl = s->add_subcommand("list", "List the stations with certificate and state");
  AddConnection(sl, st.client);
  sl->callback([&] { run = [&] { return RunStationsList(g, st); }; });
  CLI::App* sg = s->add_subcommand("get", "Show one station");
  sg->add_option("STATION_ID", st.station_id, "Station id")->required();
  AddConnection(sg, st.client);
  sg->callback([&] { run = [&] { return RunStationsGet(g, st); }; });
  CLI::App* sc = s->add_subcommand("add-certificate",
                                   "Add a reference-standard certificate to a station (admin)");
  sc->add_option("--station", st.station_id, "Station id")->required();
  sc->add_option("--number", st.number, "Certificate number")->required();
  sc->add_option("--issuer", st.issuer, "Issuing laboratory")->required();
  sc->add_option("--calibrated-on", st.calibrated_on, "YYYY-MM-DD")->required();
  sc->add_option("--due-on", st.due_on, "YYYY-MM-DD")->required();
  sc->add_option("--uncertainty", st.uncertainty, "What the certificate states");
  sc->add_option("--reason", st.reason, "Reason, for the audit log");
  AddConnection(sc, st.client);
  sc->callback([&] { run = [&] { return RunStationsAddCertificate(g, st); }; });
  s->callback([&, s] {
    if (s->get_subcommands().empty()) run = [&] { return RunStationsList(g, st); };
  });
}

void AddJobVerbs(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  using namespace gyrocal::cli;  // NOLINT: the Run* functions
  static SubmitArgs sub;
  CLI::App* s = app.add_subcommand(
      "submit", "Submit a job (--type) or a plan (--plan FILE) for a DUT; prints job_id: N");
  s->add_option("--dut", sub.dut_id, "DUT id")->required();
  s->add_option("--type", sub.type, JobTypeNames());
  s->add_option("--params", sub.params,
                "The type's params message in protobuf JSON, or @FILE "
                "(e.g. {\"rates_dps\":[10,100],\"min_revolutions\":1})");
  s->add_option("--priority", sub.priority, "Higher runs first (default 0)");
  s->add_option("--plan", sub.plan_file, "Plan file {\"jobs\": [JobSpec JSON, ...]}");
  s->add_option("--request-id", sub.request_id,
                "Idempotency key (default: a new UUID, printed as request_id: ...)");
  AddConnection(s, sub.client);
  s->callback([&] { run = [&] { return RunSubmit(g, sub); }; });

  static JobsArgs jobs;
  CLI::App* j = app.add_subcommand("jobs", "Jobs: list (default), get, cancel");
  auto list_options = [&](CLI::App* l) {
    l->add_option("--state", jobs.states,
                  "queued, running, analyzing, completed, failed, cancelled, interrupted "
                  "(repeatable)");
    l->add_option("--dut", jobs.dut_id, "Only this DUT's jobs");
    l->add_option("--station", jobs.station_id, "Only this station's jobs");
    l->add_option("--plan", jobs.plan_id, "Only this plan's jobs");
    l->add_option("--limit", jobs.limit, "At most this many jobs (default 50)");
    AddConnection(l, jobs.client);
  };
  list_options(j);
  CLI::App* jl = j->add_subcommand("list", "List jobs, oldest first");
  list_options(jl);
  jl->callback([&] { run = [&] { return RunJobsList(g, jobs); }; });
  CLI::App* jg = j->add_subcommand("get", "Show one job");
  jg->add_option("JOB_ID", jobs.job_id, "Job id")->required();
  AddConnection(jg, jobs.client);
  jg->callback([&] { run = [&] { return RunJobsGet(g, jobs); }; });
  CLI::App* jc = j->add_subcommand("cancel", "Cancel a job");
  jc->add_option("JOB_ID", jobs.job_id, "Job id")->required();
  jc->add_option("--reason", jobs.reason, "Reason, for the audit log");
  AddConnection(jc, jobs.client);
  jc->callback([&] { run = [&] { return RunJobsCancel(g, jobs); }; });
  j->callback([&, j] {
    if (j->get_subcommands().empty()) run = [&] { return RunJobsList(g, jobs); };
  });

  static WatchArgs watch;
  CLI::App* w = app.add_subcommand("watch", "Follow jobs live, one line per event");
  w->add_option("JOB_ID", watch.job_ids, "Job ids");
  w->add_option("--plan", watch.plan_id, "Watch every job of this plan, then print its verdict");
  w->add_option("--reconnect-s", watch.reconnect_s,
                "Reopen a stream lost to a server restart every second for this long (default 30)");
  AddConnection(w, watch.client, /*json=*/false);
  w->footer(
      "Exit status: 0 when every job COMPLETED (whatever its verdict), 3 when any job FAILED "
      "or was CANCELLED, 2 or 1 on an error.");
  w->callback([&] { run = [&] { return RunWatch(g, watch); }; });
}

void AddResultVerbs(CLI::App& app, gyrocal::cli::GlobalArgs& g, std::function<int()>& run) {
  using namespace gyrocal::cli;  // NOLINT: the Run* functions
  static ResultArgs res;
  CLI::App* r = app.add_subcommand(
      "result", "Show a result with its traceability and metrics (RESULT_ID, --job or --plan)");
  r->add_option("RESULT_ID", res.result_id, "Result id");
  r->add_option("--job", res.job_id, "The result of this job");
  r->add_option("--plan", res.plan_id, "Every result of this plan and the plan's verdict");
  AddConnection(r, res.client);
  r->callback([&] { run = [&] { return RunResult(g, res); }; });

  static TrendArgs trend;
  CLI::App* t = app.add_subcommand("trend", "One metric of one model over time, with statistics");
  t->add_option("--model", trend.model_id, "Model id")->required();
  t->add_option("--metric", trend.metric, "Metric key, e.g. rate.scale_factor")->required();
  t->add_option("--since", trend.since, "From YYYY-MM-DD[THH:MM:SSZ] (UTC)");
  t->add_option("--until", trend.until, "Before YYYY-MM-DD[THH:MM:SSZ] (UTC)");
  t->add_option("--max-points", trend.max_points, "At most this many points (default 10000)")
      ->check(CLI::NonNegativeNumber);
  t->add_flag("--csv", trend.csv,
              "CSV: time,dut_id,serial,result_id,value,unit,standard_uncertainty,verdict");
  AddConnection(t, trend.client);
  t->callback([&] { run = [&] { return RunTrend(g, trend); }; });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gyrocal — gyro/IMU characterization"};
  app.set_version_flag("--version", std::string(gyrocal::cli::kVersion));
  app.require_subcommand(1);
  gyrocal::cli::GlobalArgs g;
  std::string log_level = "warning";
  app.add_option("--threads", g.threads, "Worker threads, 1-1024 (default: one per core)")
      ->check(CLI::Range(0, 1024));
  app.add_option("--log-level", log_level, "trace, debug, info, warning, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warning", "warn", "error", "off"}));
  // Global options are accepted after the subcommand too.
  app.fallthrough();
  std::function<int()> run;
  AddAnalyze(app, g, run);
  AddSynth(app, g, run);
  AddSim(app, g, run);
  AddRecord(app, g, run);
  AddVerify(app, g, run);
  AddValidate(app, g, run);
  AddServe(app, g, run);
  AddCatalogVerbs(app, g, run);
  AddJobVerbs(app, g, run);
  AddResultVerbs(app, g, run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, exit 2, like every other bad input.
    std::fprintf(stderr, "gyrocal: error: %s (see --help)\n", e.what());
    return kExitBadInput;
  }
  gyrocal::cli::SetupLogging(log_level);
  return run ? run() : kExitBadInput;
}
