#include "tests/service_harness.h"

#include <fmt/format.h>
#include <grpcpp/grpcpp.h>
#include <modbus.h>
#include <signal.h>
#include <stdlib.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "gyrocal/common/clock.h"
#include "gyrocal/hardware/modbus_registers.h"
#include "gyrocal/storage/sqlite_store.h"

#ifndef GYROCAL_BINARY
#error "GYROCAL_BINARY must be defined (tests/CMakeLists.txt)"
#endif

namespace gyrocal::testing {

namespace rm = hardware::regmap;

namespace {

constexpr auto kStartTimeout = std::chrono::seconds(20);
// How long a first connection to a freshly started child is retried.
constexpr auto kConnectTimeout = std::chrono::seconds(10);

Status WriteFile(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) return InternalError("cannot write " + path);
  return Status();
}

Status GrpcError(const std::string& what, const grpc::Status& s) {
  return UnavailableError(
      fmt::format("{}: gRPC {} {}", what, static_cast<int>(s.error_code()), s.error_message()));
}

// A Modbus TCP connection to the table, closed on destruction; a refused connection is
// retried for kConnectTimeout (a simulator that was just restarted may not listen yet).
class ModbusConn {
 public:
  explicit ModbusConn(int port) : ctx_(nullptr) {
    SystemClock::Instance().WaitFor(
        [&] {
          ctx_ = modbus_new_tcp("127.0.0.1", port);
          if (ctx_ && modbus_connect(ctx_) != 0) {
            modbus_free(ctx_);
            ctx_ = nullptr;
          }
          return ctx_ != nullptr;
        },
        kConnectTimeout, {}, std::chrono::milliseconds(20));
    if (ctx_) modbus_set_response_timeout(ctx_, 2, 0);
  }
  ~ModbusConn() {
    if (ctx_) {
      modbus_close(ctx_);
      modbus_free(ctx_);
    }
  }
  modbus_t* get() const { return ctx_; }

 private:
  modbus_t* ctx_;
};

}  // namespace

bool IsFinal(v1::JobState s) {
  return s == v1::JOB_STATE_COMPLETED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}

ServiceHarness::ServiceHarness() {
  char tmpl[] = "/tmp/gyrocal_svc_XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) {
    error_ = std::string("mkdtemp: ") + std::strerror(errno);
    return;
  }
  dir_ = tmpl;
  static std::atomic<int> counter{0};
  station_ = fmt::format("svc_{}_{}", ::getpid(), counter++);
}

ServiceHarness::~ServiceHarness() {
  catalog_.reset();
  jobs_.reset();
  results_.reset();
  if (server_) {
    server_->Signal(SIGTERM);
    server_->WaitExit(std::chrono::seconds(10));
  }
  server_.reset();  // SIGKILL when still running
  if (sim_) {
    sim_->Signal(SIGTERM);
    sim_->WaitExit(std::chrono::seconds(10));
  }
  sim_.reset();
  if (!dir_.empty() && std::getenv("GYROCAL_KEEP_TEST_DIR") == nullptr) {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
}

Status ServiceHarness::StartSim(double speed, int port) {
  const std::string lab = dir_ + "/lab.toml";
  GYROCAL_RETURN_IF_ERROR(WriteFile(
      lab, fmt::format("[lab]\nname = \"svc\"\n\n[[station]]\nid = \"{}\"\nkind = \"rate_table\"\n"
                       "port = {}\nsample_rate_hz = 200\nblock_samples = 50\n[station.dut]\n"
                       "model = \"gyro\"\npreset = \"fog-analog\"\n",
                       station_, port)));
  sim_.reset();  // BackgroundProcess's destructor kills a running one
  sim_ = std::make_unique<BackgroundProcess>(
      GYROCAL_BINARY, std::vector<std::string>{"sim", "--config", lab, "--speed",
                                               fmt::format("{}", speed), "--seed", "3"});
  if (!sim_->started()) return InternalError("gyrocal sim: " + sim_->error());
  auto listening = sim_->WaitForLine(R"(modbus 127\.0\.0\.1:(\d+))", kStartTimeout);
  if (!listening || !sim_->WaitForLine("gyrocal sim: ready", kStartTimeout)) {
    return UnavailableError("gyrocal sim did not start: " + sim_->err());
  }
  modbus_port_ = std::stoi((*listening)[1]);
  return Status();
}

Status ServiceHarness::StartServer(const ServerSettings& s) {
  const std::string cfg = dir_ + "/server.toml";
  GYROCAL_RETURN_IF_ERROR(WriteFile(
      cfg,
      fmt::format("[server]\naddress = \"127.0.0.1:0\"\ndata_dir = \"{}\"\nlease_s = {}\n\n"
                  "[[token]]\ntoken = \"{}\"\nuser = \"operator:svc\"\nrole = \"operator\"\n"
                  "[[token]]\ntoken = \"{}\"\nuser = \"qa:svc\"\nrole = \"qa\"\n"
                  "[[token]]\ntoken = \"{}\"\nuser = \"admin:svc\"\nrole = \"admin\"\n\n"
                  "[retry]\nmax_attempts = {}\ninitial_backoff_s = {}\nmax_backoff_s = {}\n\n"
                  "[[station]]\nid = \"{}\"\nkind = \"rate_table\"\nmodbus = \"127.0.0.1:{}\"\n"
                  "job_types = [\"rate_scale_factor\"]\n[station.certificate]\nnumber = \"SVC-1\"\n"
                  "issuer = \"lab\"\ncalibrated_on = 2020-01-01\ndue_on = 2100-01-01\n"
                  "relative_uncertainty = 1e-5\n",
                  data_dir(), s.lease_s, kOp, kQa, kAdmin, s.max_attempts, s.initial_backoff_s,
                  s.max_backoff_s, station_, modbus_port_)));
  server_ = std::make_unique<BackgroundProcess>(GYROCAL_BINARY,
                                                std::vector<std::string>{"serve", "--config", cfg});
  if (!server_->started()) return InternalError("gyrocal serve: " + server_->error());
  auto m = server_->WaitForLine(R"(gyrocal serve: listening on (\S+))", kStartTimeout);
  if (!m) return UnavailableError("gyrocal serve did not start: " + server_->err());
  address_ = (*m)[1];
  auto ch = grpc::CreateChannel(address_, grpc::InsecureChannelCredentials());
  // The first RPCs must not fail fast on a channel still connecting: wait until it is up.
  if (!ch->WaitForConnected(std::chrono::system_clock::now() + kConnectTimeout)) {
    return UnavailableError("cannot connect to gyrocal serve at " + address_);
  }
  catalog_ = v1::CatalogService::NewStub(ch);
  jobs_ = v1::JobService::NewStub(ch);
  results_ = v1::ResultService::NewStub(ch);
  return Status();
}

Result<ExitInfo> ServiceHarness::StopServer(int sig, std::chrono::milliseconds timeout) {
  if (!server_) return FailedPreconditionError("no server running");
  catalog_.reset();
  jobs_.reset();
  results_.reset();
  if (!server_->Signal(sig)) return FailedPreconditionError("the server already exited");
  std::optional<ExitInfo> e = server_->WaitExit(timeout);
  if (!e)
    return DeadlineExceededError(fmt::format("gyrocal serve still runs after signal {}", sig));
  return *e;
}

std::unique_ptr<grpc::ClientContext> ServiceHarness::Ctx(const std::string& token) const {
  auto c = std::make_unique<grpc::ClientContext>();
  c->AddMetadata("authorization", "Bearer " + token);
  c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  return c;
}

Result<std::string> ServiceHarness::MakeDut(const std::string& model_id,
                                            const std::string& serial) {
  v1::CreateDutModelRequest mr;
  mr.mutable_model()->set_model_id(model_id);
  mr.mutable_model()->set_kind(v1::DUT_KIND_SINGLE_AXIS_GYRO);
  auto* ch = mr.mutable_model()->add_channels();
  ch->set_name("out");
  ch->set_unit("mV");
  auto* l = mr.mutable_model()->add_spec_limits();
  l->set_metric("rate.scale_factor");
  l->set_unit("mV/(deg/s)");
  l->set_upper(1e9);
  v1::DutModel m;
  grpc::Status s = catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &m);
  if (!s.ok()) return GrpcError("CreateDutModel", s);
  v1::CreateDutRequest dr;
  dr.set_model_id(model_id);
  dr.set_serial(serial);
  v1::Dut d;
  s = catalog_->CreateDut(Ctx(kOp).get(), dr, &d);
  if (!s.ok()) return GrpcError("CreateDut", s);
  return d.dut_id();
}

Result<v1::Job> ServiceHarness::SubmitRateJob(const std::string& dut_id,
                                              const std::string& request_id,
                                              const std::vector<double>& rates_dps,
                                              int min_revolutions) {
  v1::SubmitJobRequest r;
  r.set_request_id(request_id);
  r.mutable_job()->set_type(v1::JOB_TYPE_RATE_SCALE_FACTOR);
  r.mutable_job()->set_dut_id(dut_id);
  for (double rate : rates_dps) r.mutable_job()->mutable_rate_scale_factor()->add_rates_dps(rate);
  r.mutable_job()->mutable_rate_scale_factor()->set_min_revolutions(min_revolutions);
  v1::Job j;
  const grpc::Status s = jobs_->SubmitJob(Ctx(kOp).get(), r, &j);
  if (!s.ok()) return GrpcError("SubmitJob", s);
  return j;
}

Result<v1::Job> ServiceHarness::GetJob(const std::string& job_id) {
  v1::GetJobRequest g;
  g.set_job_id(job_id);
  v1::Job j;
  const grpc::Status s = jobs_->GetJob(Ctx(kQa).get(), g, &j);
  if (!s.ok()) return GrpcError("GetJob", s);
  return j;
}

Result<v1::Job> ServiceHarness::WaitFinal(const std::string& job_id,
                                          std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(v1::Job j, GetJob(job_id));
    if (IsFinal(j.state())) return j;
    if (std::chrono::steady_clock::now() >= deadline) {
      return DeadlineExceededError(fmt::format("job {} still {} ({}) at the deadline", job_id,
                                               v1::JobState_Name(j.state()), j.message()));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

Result<hardware::TableStatus> ServiceHarness::ReadTableStatus() {
  ModbusConn c(modbus_port_);
  if (!c.get())
    return UnavailableError(fmt::format("cannot connect to 127.0.0.1:{}", modbus_port_));
  std::array<std::uint16_t, rm::kStatusCount> st{};
  if (modbus_read_input_registers(c.get(), rm::kInStatusBase, rm::kStatusCount, st.data()) !=
      rm::kStatusCount) {
    return UnavailableError(std::string("reading the status: ") + modbus_strerror(errno));
  }
  return rm::DecodeStatus(st, 1);
}

Status ServiceHarness::WriteAdmin(int address, const std::vector<std::uint16_t>& values) {
  ModbusConn c(modbus_port_);
  if (!c.get())
    return UnavailableError(fmt::format("cannot connect to 127.0.0.1:{}", modbus_port_));
  const int n = static_cast<int>(values.size());
  if (modbus_write_registers(c.get(), address, n, values.data()) != n) {
    return UnavailableError(
        fmt::format("writing admin register {}: {}", address, modbus_strerror(errno)));
  }
  return Status();
}

Result<std::unique_ptr<storage::Store>> ServiceHarness::OpenStore() {
  return storage::OpenSqliteStore(data_dir());
}

std::vector<std::string> JobStateHistory(storage::Store& store, std::int64_t job_id) {
  std::vector<std::string> out;
  std::int64_t after = 0;
  while (true) {
    auto page = store.ListAudit(after, 500);
    if (!page.ok() || page->empty()) break;
    for (const storage::AuditEntry& e : *page) {
      after = e.id;
      if (e.entity_type != "job" || e.entity_id != std::to_string(job_id)) continue;
      const nlohmann::json d = nlohmann::json::parse(e.details_json, nullptr, false);
      if (d.is_object() && d.contains("to") && d["to"].is_string()) {
        out.push_back(d["to"].get<std::string>());
      }
    }
  }
  return out;
}

}  // namespace gyrocal::testing
