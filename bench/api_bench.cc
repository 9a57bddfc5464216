// Service API benchmarks (docs/performance.md, "Service API"): the real gRPC server of
// `gyrocal serve` (GrpcServer::Start over OpenSqliteStore and a JobEngine) in-process on
// 127.0.0.1:0, called over loopback TCP with a bearer token.
//
// Every load benchmark runs `clients` threads, each with its own channel and its own TCP
// connection (a local subchannel pool per channel), each issuing a fixed number of calls
// back to back; one iteration is one such burst, timed on the wall clock (manual time).
// Counters: req_per_s (calls / burst time) and the p50/p99/max latency of single calls.
//
// BM_SubmitJobBeyondTheLimits sends requests of about 4 MiB beyond the job limits (the
// 200 000-pulse shock_delay job among them), each refused before it is converted, and
// records the latency and the process's resident set across the calls.
//
// Data: the read benchmarks use a store with 10^4 jobs (1 000 completed with a result,
// 9 000 queued) and 10^5 results of one model with metric rate.scale_factor, all written
// through the Store API (durable commits, audit chain and content hashes as in service).
// Building it takes a few minutes, so it is kept in $GYROCAL_BENCH_DIR (default
// /tmp/gyrocal_api_bench)/read-v1 and reused by later runs. SubmitJob writes to a fresh
// store in the same directory (removed at exit). Both live on the disk of that directory:
// keep it off tmpfs, or the durable numbers mean nothing.
#include <benchmark/benchmark.h>
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <latch>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/server/grpc_server.h"
#include "gyrocal/server/job_engine.h"
#include "gyrocal/server/serve_config.h"
#include "gyrocal/storage/sqlite_store.h"
#include "gyrocal/v1/jobs.grpc.pb.h"
#include "gyrocal/v1/results.grpc.pb.h"

namespace gyrocal::bench {
namespace {

namespace fs = std::filesystem;
namespace v1 = ::gyrocal::v1;
using Clock = std::chrono::steady_clock;

constexpr std::int64_t kDayUs = 86'400'000'000;
constexpr int kJobs = 10'000;
constexpr int kCompletedJobs = 1'000;
constexpr int kTrendResults = 100'000;
constexpr int kDuts = 100;
constexpr const char* kModel = "bench-fog";
constexpr const char* kMetric = "rate.scale_factor";
constexpr const char* kStation = "bench_rate";
constexpr const char* kOpToken = "bench-op-token";
constexpr const char* kQaToken = "bench-qa-token";

void Die(const std::string& what, const Status& s) {
  std::fprintf(stderr, "api_bench: %s: %s\n", what.c_str(), s.ToString().c_str());
  std::abort();
}
template <class T>
T Must(Result<T> r, const std::string& what) {
  if (!r.ok()) Die(what, r.status());
  return *std::move(r);
}

std::string BenchDir() {
  const char* d = std::getenv("GYROCAL_BENCH_DIR");
  return d && *d ? d : "/tmp/gyrocal_api_bench";
}

// The station as `gyrocal serve` would configure it; its table is not running, so
// ConnectStations finds it unreachable and the engine gets no worker for it.
server::ServeConfig BenchConfig(std::int64_t now_us) {
  server::ServeConfig cfg;
  cfg.address = "127.0.0.1:0";
  cfg.tokens = {{kOpToken, "bench-operator", "operator"}, {kQaToken, "bench-qa", "qa"}};
  server::ServeStation s;
  s.id = kStation;
  s.kind = "rate_table";
  s.modbus_port = 1;  // nothing listens there
  s.job_types = {"rate_scale_factor"};
  s.certificate = server::ServeCertificate{"BENCH-CERT-1", "lab", now_us - kDayUs,
                                           now_us + 3650 * kDayUs, 1e-5};
  cfg.stations = {s};
  return cfg;
}

// One running service: store, job engine (not started) and the gRPC server.
struct Service {
  std::string dir;
  server::SystemClock clock;
  std::unique_ptr<storage::Store> store;
  std::unique_ptr<server::JobEngine> engine;
  std::unique_ptr<server::GrpcServer> server;
  std::vector<server::ApiStation> api;
  std::int64_t model_id = 0;
  std::vector<std::int64_t> duts;

  ~Service() {
    if (engine) engine->Stop();
    server.reset();
    engine.reset();
    store.reset();
  }

  // The construction of cli/serve.cc. For SubmitJob the station's capabilities, which the
  // server reads from the table over Modbus, are filled in here (a 500 deg/s rate table).
  void Start(bool reachable_station, const server::JobLimits& limits = {}) {
    store = Must(storage::OpenSqliteStore(dir), "open store " + dir);
    server::ServeConfig cfg = BenchConfig(clock.NowUs());
    cfg.limits = limits;
    if (Status s = server::ProvisionStations(*store, cfg, clock); !s.ok()) Die("provision", s);
    server::ServeStations stations = server::ConnectStations(cfg);
    api = stations.api;
    if (reachable_station) {
      for (server::ApiStation& a : api) {
        a.context.capabilities = hardware::testing::RateTable(500, 500);
        a.reachable = true;
      }
    }
    // The engine is built as in serve (handlers read its live progress) but not started:
    // its workers would claim the queued jobs (and try the absent table), so the data set
    // would change under the benchmark.
    engine = std::make_unique<server::JobEngine>(*store, clock, std::move(stations.entries));
    server::GrpcServerOptions so;
    so.address = cfg.address;
    so.tokens = cfg.tokens;
    so.limits = cfg.limits;
    const std::vector<server::ApiStation> a = api;
    server = Must(server::GrpcServer::Start(
                      *store, engine.get(), clock, [a] { return a; }, so),
                  "grpc server");
  }

  storage::Context Ctx(const char* reason) { return {"bench", reason, clock.NowUs()}; }

  void MakeModelAndDuts(int n) {
    storage::DutModel m;
    m.name = kModel;
    m.kind = "single_axis_gyro";
    m.channels = 1;
    m.spec_limits = {{kMetric, "1", std::nullopt, 1e9}};
    model_id = Must(store->CreateDutModel(m, Ctx("setup")), "model").id;
    for (int i = 0; i < n; ++i) {
      char serial[32];
      std::snprintf(serial, sizeof serial, "SN-%05d", i);
      duts.push_back(Must(store->CreateDut(model_id, serial, Ctx("setup")), "dut").id);
    }
  }
};

storage::NewJob RateJob(std::int64_t dut, std::string request_id) {
  storage::NewJob j;
  j.request_id = std::move(request_id);
  j.job_type = "rate_scale_factor";
  j.dut_id = dut;
  j.parameters_json = R"({"rates_dps":[100,200]})";
  return j;
}

storage::NewResult RateResult(std::int64_t job, std::int64_t dut, double value, storage::TimeUs t) {
  storage::NewResult r;
  r.job_id = job;
  r.dut_id = dut;
  r.summary_json = R"({"method":"rate_scale_factor","bench":true})";
  r.software_version = "api_bench";
  r.reference_certificate = "BENCH-CERT-1";
  r.verdicts = {{kMetric, value, "1", std::nullopt, 1e9, true}};
  r.pass = true;
  r.metrics = {{kMetric, value, "1", 1e-6 * value, t}};
  return r;
}

// 10^4 jobs (the first 1 000 claimed, analysed and completed with a result, the rest
// queued) and 10^5 results (job_id 0) of one model, each through the Store API.
void Populate(Service& s) {
  s.MakeModelAndDuts(kDuts);
  std::fprintf(stderr, "api_bench: building %s (once; a few minutes)\n", s.dir.c_str());
  for (int i = 0; i < kJobs; ++i) {
    const std::int64_t dut = s.duts[i % kDuts];
    Must(s.store->SubmitJob(RateJob(dut, "setup-job-" + std::to_string(i)), s.Ctx("setup")),
         "submit");
    if (i >= kCompletedJobs) continue;
    auto c = Must(s.store->ClaimNextJob("bench-worker", 60'000'000, s.Ctx("setup")), "claim");
    if (!c) Die("claim", InternalError("nothing to claim"));
    const storage::JobFence fence = c->fence();
    Must(
        s.store->TransitionJob(c->job.id, fence, storage::JobState::kAnalyzing, "", s.Ctx("setup")),
        "analyzing");
    Must(s.store->AddResult(RateResult(c->job.id, dut, 1.0 + 1e-4 * i, s.clock.NowUs()), fence,
                            s.Ctx("setup")),
         "result");
    Must(
        s.store->TransitionJob(c->job.id, fence, storage::JobState::kCompleted, "", s.Ctx("setup")),
        "completed");
  }
  const storage::TimeUs t0 = s.clock.NowUs() - std::int64_t{kTrendResults} * 60'000'000;
  for (int i = 0; i < kTrendResults; ++i) {
    const double value = 1.0 + 1e-3 * std::sin(1e-3 * i);
    Must(s.store->AddResult(RateResult(0, s.duts[i % kDuts], value, t0 + i * 60'000'000LL),
                            std::nullopt, s.Ctx("setup")),
         "trend result");
    if (i % 10'000 == 9'999) std::fprintf(stderr, "api_bench: %d trend results\n", i + 1);
  }
}

// The read service, built once per process over the cached data directory.
Service& ReadService() {
  static Service* s = [] {
    auto* svc = new Service;
    svc->dir = BenchDir() + "/read-v1";
    const fs::path ready = fs::path(svc->dir) / "READY";
    if (!fs::exists(ready)) {
      std::error_code ec;
      fs::remove_all(svc->dir, ec);
      fs::create_directories(BenchDir());
      svc->Start(false);
      Populate(*svc);
      std::ofstream(ready) << "kJobs " << kJobs << " kTrendResults " << kTrendResults << "\n";
    } else {
      svc->Start(false);
      for (const storage::DutModel& x : Must(svc->store->ListDutModels(), "models")) {
        if (x.name == kModel) svc->model_id = x.id;
      }
    }
    return svc;
  }();
  return *s;
}

std::shared_ptr<grpc::Channel> NewChannel(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);  // own TCP connection per client
  args.SetMaxReceiveMessageSize(64 << 20);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

void Authorize(grpc::ClientContext* c, const char* token) {
  c->AddMetadata("authorization", std::string("Bearer ") + token);
  c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
}

struct Latencies {
  std::vector<double> us;
  std::int64_t calls = 0, errors = 0;
  double seconds = 0;
  std::string first_error;

  // Appends one iteration's burst.
  void Add(const Latencies& one) {
    us.insert(us.end(), one.us.begin(), one.us.end());
    calls += one.calls;
    errors += one.errors;
    seconds += one.seconds;
    if (first_error.empty()) first_error = one.first_error;
  }
};

// `clients` threads, each calling call(client, i) `per_client` times after a common start.
template <class Call>
void Burst(int clients, int per_client, Call&& call, Latencies* out) {
  std::vector<std::vector<double>> lat(clients);
  std::atomic<std::int64_t> errors{0};
  std::vector<std::string> first(clients);
  std::latch go(clients + 1);
  std::vector<std::thread> ts;
  for (int c = 0; c < clients; ++c) {
    ts.emplace_back([&, c] {
      lat[c].reserve(per_client);
      go.arrive_and_wait();
      for (int i = 0; i < per_client; ++i) {
        const auto t = Clock::now();
        const grpc::Status s = call(c, i);
        lat[c].push_back(std::chrono::duration<double, std::micro>(Clock::now() - t).count());
        if (!s.ok()) {
          if (errors.fetch_add(1) == 0) first[c] = s.error_message();
        }
      }
    });
  }
  go.arrive_and_wait();
  const auto t0 = Clock::now();
  for (std::thread& t : ts) t.join();
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  out->seconds += secs;
  out->calls += std::int64_t{clients} * per_client;
  out->errors += errors.load();
  for (auto& v : lat) out->us.insert(out->us.end(), v.begin(), v.end());
  for (auto& f : first) {
    if (out->first_error.empty() && !f.empty()) out->first_error = f;
  }
}

void Report(benchmark::State& state, Latencies& l) {
  std::sort(l.us.begin(), l.us.end());
  const auto pct = [&](double p) {
    if (l.us.empty()) return 0.0;
    const std::size_t i =
        std::min(l.us.size() - 1, static_cast<std::size_t>(p * static_cast<double>(l.us.size())));
    return l.us[i] / 1000;
  };
  state.counters["req_per_s"] = l.seconds > 0 ? static_cast<double>(l.calls) / l.seconds : 0;
  state.counters["p50_ms"] = pct(0.50);
  state.counters["p99_ms"] = pct(0.99);
  state.counters["max_ms"] = l.us.empty() ? 0 : l.us.back() / 1000;
  state.counters["errors"] = static_cast<double>(l.errors);
  if (l.errors > 0) state.SetLabel("first error: " + l.first_error);
}

template <class Stub>
std::vector<std::unique_ptr<typename Stub::Stub>> Stubs(const std::string& address, int n) {
  std::vector<std::unique_ptr<typename Stub::Stub>> out;
  for (int i = 0; i < n; ++i) out.push_back(Stub::NewStub(NewChannel(address)));
  return out;
}

// GetJob of a random job among the 10^4 (10% completed: those also read their result).
void BM_GetJob(benchmark::State& state) {
  Service& svc = ReadService();
  const int clients = static_cast<int>(state.range(0));
  auto stubs = Stubs<v1::JobService>(svc.server->address(), clients);
  std::vector<std::mt19937> rng;
  for (int c = 0; c < clients; ++c) rng.emplace_back(c + 1);
  Latencies l;
  for (auto _ : state) {
    Latencies one;
    Burst(
        clients, (clients == 1 ? 3'000 : 20'000) / clients,
        [&](int c, int) {
          v1::GetJobRequest req;
          req.set_job_id(std::to_string(1 + rng[c]() % kJobs));
          v1::Job job;
          grpc::ClientContext ctx;
          Authorize(&ctx, kQaToken);
          return stubs[c]->GetJob(&ctx, req, &job);
        },
        &one);
    state.SetIterationTime(one.seconds);
    l.Add(one);
  }
  Report(state, l);
}
BENCHMARK(BM_GetJob)->ArgName("clients")->Arg(16)->Arg(1)->UseManualTime()->Iterations(3)->Unit(
    benchmark::kMillisecond);

// ListJobs page_size 50 at a random page of the 200 (page tokens collected once).
void BM_ListJobs(benchmark::State& state) {
  Service& svc = ReadService();
  const int clients = static_cast<int>(state.range(0));
  auto stubs = Stubs<v1::JobService>(svc.server->address(), clients);
  std::vector<std::string> tokens = {""};
  while (true) {
    v1::ListJobsRequest req;
    req.set_page_size(50);
    req.set_page_token(tokens.back());
    v1::ListJobsResponse resp;
    grpc::ClientContext ctx;
    Authorize(&ctx, kQaToken);
    const grpc::Status s = stubs[0]->ListJobs(&ctx, req, &resp);
    if (!s.ok()) {
      state.SkipWithError(("ListJobs: " + s.error_message()).c_str());
      return;
    }
    if (resp.next_page_token().empty()) break;
    tokens.push_back(resp.next_page_token());
  }
  std::vector<std::mt19937> rng;
  for (int c = 0; c < clients; ++c) rng.emplace_back(c + 1);
  Latencies l;
  for (auto _ : state) {
    Latencies one;
    Burst(
        clients, (clients == 1 ? 1'000 : 8'000) / clients,
        [&](int c, int) {
          v1::ListJobsRequest req;
          req.set_page_size(50);
          req.set_page_token(tokens[rng[c]() % tokens.size()]);
          v1::ListJobsResponse resp;
          grpc::ClientContext ctx;
          Authorize(&ctx, kQaToken);
          grpc::Status s = stubs[c]->ListJobs(&ctx, req, &resp);
          if (s.ok() && resp.jobs_size() != 50) {
            s = grpc::Status(grpc::StatusCode::INTERNAL, "short page");
          }
          return s;
        },
        &one);
    state.SetIterationTime(one.seconds);
    l.Add(one);
  }
  state.counters["pages"] = static_cast<double>(tokens.size());
  Report(state, l);
}
BENCHMARK(BM_ListJobs)
    ->ArgName("clients")
    ->Arg(16)
    ->Arg(1)
    ->UseManualTime()
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

// SubmitJob with a unique request_id per call: one durable commit (plus its audit entry)
// per call, on a fresh store.
void BM_SubmitJob(benchmark::State& state) {
  const int clients = static_cast<int>(state.range(0));
  const std::string dir =
      BenchDir() + "/submit-" + std::to_string(::getpid()) + "-" + std::to_string(clients);
  std::error_code ec;
  fs::create_directories(BenchDir());
  fs::remove_all(dir, ec);
  auto svc = std::make_unique<Service>();
  svc->dir = dir;
  svc->Start(true);
  svc->MakeModelAndDuts(1);
  const std::string dut = std::to_string(svc->duts[0]);
  auto stubs = Stubs<v1::JobService>(svc->server->address(), clients);
  Latencies l;
  int round = 0;
  for (auto _ : state) {
    Latencies one;
    ++round;
    Burst(
        clients, 1'600 / clients,
        [&](int c, int i) {
          v1::SubmitJobRequest req;
          req.set_request_id("bench-" + std::to_string(round) + "-" + std::to_string(c) + "-" +
                             std::to_string(i));
          req.mutable_job()->set_type(v1::JOB_TYPE_RATE_SCALE_FACTOR);
          req.mutable_job()->set_dut_id(dut);
          req.mutable_job()->mutable_rate_scale_factor()->add_rates_dps(100);
          req.mutable_job()->mutable_rate_scale_factor()->add_rates_dps(200);
          v1::Job job;
          grpc::ClientContext ctx;
          Authorize(&ctx, kOpToken);
          return stubs[c]->SubmitJob(&ctx, req, &job);
        },
        &one);
    state.SetIterationTime(one.seconds);
    l.Add(one);
  }
  Report(state, l);
  stubs.clear();
  svc.reset();
  fs::remove_all(dir, ec);
}
BENCHMARK(BM_SubmitJob)
    ->ArgName("clients")
    ->Arg(1)
    ->Arg(16)
    ->UseManualTime()
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond);

// The resident set of this process (server and client), MiB.
double RssMiB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024;
  }
  return 0;
}

// Requests of about 4 MiB (the message limit) beyond the job limits, by shape: 0: shock_delay
// with 200 000 pulses (× the default 3 repeats); 1: rate_scale_factor with 500 000 rates;
// 2: allan_variance with a 4·10^6-character taus string; 3: multiposition with 10^6
// channel names.
v1::SubmitJobRequest OversizedRequest(int shape, const std::string& dut) {
  v1::SubmitJobRequest req;
  v1::JobSpec* j = req.mutable_job();
  j->set_dut_id(dut);
  switch (shape) {
    case 0:
      j->set_type(v1::JOB_TYPE_SHOCK_DELAY);
      for (int i = 0; i < 200'000; ++i) {
        v1::ShockPoint* p = j->mutable_shock_delay()->add_pulses();
        p->set_width_s(0.01 + 1e-9 * i);
        p->set_peak_dps2(1000);
      }
      break;
    case 1:
      j->set_type(v1::JOB_TYPE_RATE_SCALE_FACTOR);
      for (int i = 0; i < 500'000; ++i) j->mutable_rate_scale_factor()->add_rates_dps(1 + i % 400);
      break;
    case 2:
      j->set_type(v1::JOB_TYPE_ALLAN_VARIANCE);
      j->mutable_allan_variance()->set_duration_s(60);
      j->mutable_allan_variance()->set_taus(std::string(4'000'000, '1'));
      break;
    default:
      j->set_type(v1::JOB_TYPE_MULTIPOSITION);
      j->mutable_multiposition()->set_dwell_s(10);
      for (int i = 0; i < 1'000'000; ++i) j->mutable_multiposition()->add_channels("gz");
      break;
  }
  return req;
}

// SubmitJob of an oversized request (OversizedRequest, argument `shape`), refused
// INVALID_ARGUMENT by the job limits (docs/server.md, [limits]) before anything is converted
// or expanded: 100 calls per iteration, one after another. `limits:0` raises
// max_steps_per_job out of the way, so that the same request is converted (and the rates'
// plan expanded) as before the limits existed (shapes 0 and 1; one call per iteration).
// Counters: the request's size, p50/p99/max latency, and the process's resident set (server
// and client) after 20 warm-up calls, at its peak and at the end: a refused request leaves
// nothing behind, so it stays flat once the allocator holds the buffers of one call.
void BM_SubmitJobBeyondTheLimits(benchmark::State& state) {
  const int shape = static_cast<int>(state.range(0));
  const bool limited = state.range(1) != 0;
  const std::string dir = BenchDir() + "/limits-" + std::to_string(::getpid());
  std::error_code ec;
  fs::create_directories(BenchDir());
  fs::remove_all(dir, ec);
  server::JobLimits limits;
  if (!limited) limits.max_steps_per_job = std::numeric_limits<std::int32_t>::max();
  auto svc = std::make_unique<Service>();
  svc->dir = dir;
  svc->Start(true, limits);
  svc->MakeModelAndDuts(1);
  auto stub = v1::JobService::NewStub(NewChannel(svc->server->address()));
  v1::SubmitJobRequest req = OversizedRequest(shape, std::to_string(svc->duts[0]));
  int n = 0;
  grpc::Status last;
  // Refused: INVALID_ARGUMENT; with the step limit raised, any refusal (no station runs
  // shock_delay here; the rates' plan is beyond max_job_duration_s).
  const auto call = [&] {
    req.set_request_id("oversized-" + std::to_string(n++));
    v1::Job job;
    grpc::ClientContext ctx;
    Authorize(&ctx, kOpToken);
    last = stub->SubmitJob(&ctx, req, &job);
    const bool refused =
        limited ? last.error_code() == grpc::StatusCode::INVALID_ARGUMENT : !last.ok();
    return refused ? grpc::Status::OK
                   : grpc::Status(grpc::StatusCode::INTERNAL,
                                  "not refused: " + last.error_message().substr(0, 200));
  };
  for (int i = 0; i < (limited ? 20 : 1); ++i) call();  // channel, buffers, allocator arenas
  const double rss0 = RssMiB();
  double peak = rss0;
  Latencies l;
  for (auto _ : state) {
    Latencies one;
    Burst(
        1, limited ? 100 : 1, [&](int, int) { return call(); }, &one);
    state.SetIterationTime(one.seconds);
    l.Add(one);
    peak = std::max(peak, RssMiB());
  }
  state.counters["request_mib"] = static_cast<double>(req.ByteSizeLong()) / (1 << 20);
  state.counters["rss_warm_mib"] = rss0;
  state.counters["rss_peak_mib"] = peak;
  state.counters["rss_end_mib"] = RssMiB();
  state.SetLabel(last.error_message().substr(0, 100));
  Report(state, l);
  stub.reset();
  svc.reset();
  fs::remove_all(dir, ec);
}
BENCHMARK(BM_SubmitJobBeyondTheLimits)
    ->ArgNames({"shape", "limits"})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Args({3, 1})
    ->Args({0, 0})
    ->Args({1, 0})
    ->UseManualTime()
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

// Protobuf's parse of the same requests alone (no gRPC, no handler): the floor under
// BM_SubmitJobBeyondTheLimits, paid before any check can run.
void BM_ParseOversizedRequest(benchmark::State& state) {
  const std::string wire =
      OversizedRequest(static_cast<int>(state.range(0)), "1").SerializeAsString();
  for (auto _ : state) {
    v1::SubmitJobRequest r;
    if (!r.ParseFromString(wire)) {
      state.SkipWithError("parse failed");
      return;
    }
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_ParseOversizedRequest)
    ->ArgName("shape")
    ->DenseRange(0, 3)
    ->Unit(benchmark::kMillisecond);

// QueryTrend through the API: one model, one metric, 10^5 stored points; max_points as
// the argument (the server's default is 10 000, its maximum 100 000).
void BM_QueryTrendApi(benchmark::State& state) {
  Service& svc = ReadService();
  auto stub = v1::ResultService::NewStub(NewChannel(svc.server->address()));
  const int max_points = static_cast<int>(state.range(0));
  std::int64_t points = 0;
  for (auto _ : state) {
    v1::QueryTrendRequest req;
    req.set_model_id(kModel);
    req.set_metric(kMetric);
    req.set_max_points(max_points);
    v1::QueryTrendResponse resp;
    grpc::ClientContext ctx;
    Authorize(&ctx, kQaToken);
    const grpc::Status s = stub->QueryTrend(&ctx, req, &resp);
    if (!s.ok()) {
      state.SkipWithError(("QueryTrend: " + s.error_message()).c_str());
      return;
    }
    points = resp.points_size();
  }
  state.counters["points"] = static_cast<double>(points);
}
BENCHMARK(BM_QueryTrendApi)
    ->ArgName("max_points")
    ->Arg(1'000)
    ->Arg(10'000)
    ->Arg(100'000)
    ->Unit(benchmark::kMillisecond);

// Store::ListJobs alone (no gRPC) from a random offset: `limit` rows. The API's ListJobs
// reads 500 rows for a page of 50 (server/grpc/job_service.cc); 51 is what a page needs.
void BM_StoreListJobs(benchmark::State& state) {
  Service& svc = ReadService();
  std::mt19937 rng(1);
  storage::JobFilter f;
  f.limit = static_cast<int>(state.range(0));
  for (auto _ : state) {
    f.after_id = rng() % (kJobs - 500);
    auto r = svc.store->ListJobs(f);
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      return;
    }
    benchmark::DoNotOptimize(r->data());
  }
  state.counters["calls_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StoreListJobs)
    ->ArgName("limit")
    ->Arg(51)
    ->Arg(500)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

// Store::QueryTrend alone (no gRPC): all 10^5 points.
void BM_QueryTrendStore(benchmark::State& state) {
  Service& svc = ReadService();
  std::int64_t points = 0;
  for (auto _ : state) {
    auto r = svc.store->QueryTrend(svc.model_id, kMetric, std::numeric_limits<std::int64_t>::min(),
                                   std::numeric_limits<std::int64_t>::max(), kTrendResults);
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      return;
    }
    points = static_cast<std::int64_t>(r->size());
  }
  state.counters["points"] = static_cast<double>(points);
}
BENCHMARK(BM_QueryTrendStore)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gyrocal::bench

BENCHMARK_MAIN();
