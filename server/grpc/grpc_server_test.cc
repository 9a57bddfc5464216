// The gRPC server in-process on 127.0.0.1:0 over a temp SQLite store and one simulated
// rate table (Modbus + DDS on loopback), called through the generated C++ stubs.
#include "gyrocal/server/grpc_server.h"
#include "gyrocal/testing/files.h"

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <thread>

#include "gyrocal/analysis/uncertainty.h"
#include "gyrocal/hardware/dds_samples.h"
#include "gyrocal/hardware/modbus_turntable.h"
#include "gyrocal/server/serve_config.h"
#include "gyrocal/sim/presets.h"
#include "gyrocal/sim/sim_station.h"
#include "gyrocal/storage/sqlite_store.h"
#include "gyrocal/v1/catalog.grpc.pb.h"
#include "gyrocal/v1/jobs.grpc.pb.h"
#include "gyrocal/v1/results.grpc.pb.h"
#include "server/test_rig.h"

namespace gyrocal::server {
namespace {

namespace v1 = ::gyrocal::v1;
using ::testing::HasSubstr;
constexpr std::int64_t kDayUs = 86'400'000'000;

class GrpcServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto s = storage::OpenSqliteStore(scratch_.path());
    ASSERT_TRUE(s.ok()) << s.status();
    store_ = *std::move(s);

    sim::SimStationConfig c = testing::RateTableConfig(testing::StationId("grpc"), 200, 400);
    sim::GyroErrorParams dut = *sim::GyroPreset("fog-analog");
    dut.sample_rate_hz = 200;
    auto st = sim::SimStation::Start(c, *sim::MakeSingleAxisGyroDut(dut, {}, 2, 17));
    ASSERT_TRUE(st.ok()) << st.status();
    sim_ = *std::move(st);

    ServeConfig cfg;
    cfg.retry.seed = 7;
    ServeStation ss;
    ss.id = c.id;
    ss.kind = "rate_table";
    ss.modbus_port = sim_->modbus_port();
    ss.topic = "gyrocal_samples_" + c.id;
    ss.job_types = job_types_;
    const std::int64_t now = clock_.NowUs();
    ss.certificate = ServeCertificate{"CERT-1", "lab", now - kDayUs, now + 365 * kDayUs, 1e-5};
    cfg.stations = {ss};
    cfg.limits = limits_;
    ASSERT_TRUE(ProvisionStations(*store_, cfg, clock_).ok());
    ASSERT_TRUE(ProvisionStations(*store_, cfg, clock_).ok());  // idempotent
    ServeStations stations = ConnectStations(cfg);
    ASSERT_EQ(stations.api.size(), 1u);
    ASSERT_TRUE(stations.api[0].reachable);
    api_stations_ = stations.api;
    JobEngineOptions eo;
    eo.poll_period = std::chrono::milliseconds(20);
    eo.retry = cfg.retry;
    engine_ = std::make_unique<JobEngine>(*store_, clock_, std::move(stations.entries), eo);

    GrpcServerOptions o;
    o.address = "127.0.0.1:0";
    o.tokens = {{"op-token-123", "alice", "operator"},
                {"qa-token-123", "quinn", "qa"},
                {"admin-token-123", "root", "admin"}};
    o.limits = limits_;
    auto srv = GrpcServer::Start(
        *store_, engine_.get(), clock_, [this] { return api_stations_; }, o);
    ASSERT_TRUE(srv.ok()) << srv.status();
    server_ = *std::move(srv);
    ASSERT_GT(server_->port(), 0);
    auto ch = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
    catalog_ = v1::CatalogService::NewStub(ch);
    jobs_ = v1::JobService::NewStub(ch);
    results_ = v1::ResultService::NewStub(ch);
    audit_ = v1::AuditService::NewStub(ch);
  }
  void TearDown() override {
    if (engine_) engine_->Stop();
    server_.reset();
    engine_.reset();
    sim_.reset();
    store_.reset();
  }

  std::unique_ptr<grpc::ClientContext> Ctx(const std::string& token) {
    auto c = std::make_unique<grpc::ClientContext>();
    if (!token.empty()) c->AddMetadata("authorization", "Bearer " + token);
    c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    return c;
  }

  // A single-gyro model with one channel and an upper limit on rate.scale_factor (by
  // default generous: the simulated FOG passes), and one DUT of it; returns the dut id.
  std::string MakeDut(const std::string& model_id, const std::string& serial, double sf_upper = 1e9,
                      const std::string& channel = "out", const std::string& unit = "mV") {
    v1::CreateDutModelRequest mr;
    mr.mutable_model()->set_model_id(model_id);
    mr.mutable_model()->set_kind(v1::DUT_KIND_SINGLE_AXIS_GYRO);
    auto* ch = mr.mutable_model()->add_channels();
    ch->set_name(channel);
    ch->set_unit(unit);
    auto* l = mr.mutable_model()->add_spec_limits();
    l->set_metric("rate.scale_factor");
    l->set_unit(unit + "/(deg/s)");
    l->set_upper(sf_upper);
    v1::DutModel m;
    EXPECT_TRUE(catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &m).ok());
    v1::CreateDutRequest dr;
    dr.set_model_id(model_id);
    dr.set_serial(serial);
    v1::Dut d;
    const grpc::Status s = catalog_->CreateDut(Ctx(kOp).get(), dr, &d);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return d.dut_id();
  }

  v1::SubmitJobRequest RateJob(const std::string& dut, const std::string& request_id) {
    v1::SubmitJobRequest r;
    r.set_request_id(request_id);
    r.mutable_job()->set_type(v1::JOB_TYPE_RATE_SCALE_FACTOR);
    r.mutable_job()->set_dut_id(dut);
    r.mutable_job()->mutable_rate_scale_factor()->add_rates_dps(100);
    r.mutable_job()->mutable_rate_scale_factor()->add_rates_dps(200);
    return r;
  }

  static inline const std::string kOp = "op-token-123", kQa = "qa-token-123",
                                  kAdmin = "admin-token-123";
  // The server config's [limits] and the station's job types (a derived fixture may set them
  // in its constructor).
  JobLimits limits_;
  std::vector<std::string> job_types_ = {"rate_scale_factor"};
  gyrocal::testing::ScratchDir scratch_;  // removed after the store closes (TearDown)
  SystemClock clock_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<sim::SimStation> sim_;
  std::vector<ApiStation> api_stations_;
  std::unique_ptr<JobEngine> engine_;
  std::unique_ptr<GrpcServer> server_;
  std::unique_ptr<v1::CatalogService::Stub> catalog_;
  std::unique_ptr<v1::JobService::Stub> jobs_;
  std::unique_ptr<v1::ResultService::Stub> results_;
  std::unique_ptr<v1::AuditService::Stub> audit_;
};

TEST_F(GrpcServerTest, AuthMissingUnknownAndWrongRole) {
  v1::ListDutModelsRequest req;
  v1::ListDutModelsResponse resp;
  EXPECT_EQ(catalog_->ListDutModels(Ctx("").get(), req, &resp).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(catalog_->ListDutModels(Ctx("nope-nope-nope").get(), req, &resp).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(catalog_->ListDutModels(Ctx(kQa).get(), req, &resp).ok());
  v1::CreateDutModelRequest mr;
  v1::DutModel m;
  const grpc::Status s = catalog_->CreateDutModel(Ctx(kOp).get(), mr, &m);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_NE(s.error_message().find("admin"), std::string::npos) << s.error_message();
}

TEST_F(GrpcServerTest, ModelAndDutWithDuplicateSerial) {
  const std::string dut = MakeDut("fog-a", "SN1");
  v1::GetDutRequest g;
  g.set_dut_id(dut);
  v1::Dut d;
  ASSERT_TRUE(catalog_->GetDut(Ctx(kQa).get(), g, &d).ok());
  EXPECT_EQ(d.model_id(), "fog-a");
  EXPECT_EQ(d.serial(), "SN1");
  EXPECT_EQ(d.name(), "duts/" + dut);
  v1::CreateDutRequest dr;
  dr.set_model_id("fog-a");
  dr.set_serial("SN1");
  EXPECT_EQ(catalog_->CreateDut(Ctx(kOp).get(), dr, &d).error_code(),
            grpc::StatusCode::ALREADY_EXISTS);
  dr.set_model_id("nope");
  EXPECT_EQ(catalog_->CreateDut(Ctx(kOp).get(), dr, &d).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::ListStationsResponse ls;
  ASSERT_TRUE(catalog_->ListStations(Ctx(kOp).get(), {}, &ls).ok());
  ASSERT_EQ(ls.stations_size(), 1);
  EXPECT_TRUE(ls.stations(0).certified()) << ls.stations(0).not_certified_reason();
  EXPECT_EQ(ls.stations(0).reference().certificate_number(), "CERT-1");
}

TEST_F(GrpcServerTest, ModelManufacturerDisplayNameAndChannelsRoundTrip) {
  v1::CreateDutModelRequest mr;
  v1::DutModel* in = mr.mutable_model();
  in->set_model_id("imu-2");
  in->set_kind(v1::DUT_KIND_IMU);
  in->set_manufacturer("ACME Inertial");
  in->set_display_name("ACME two-axis IMU");
  for (const auto& [name, unit] : {std::pair{"gz", "deg/s"}, std::pair{"ax", "m/s^2"}}) {
    v1::Channel* ch = in->add_channels();
    ch->set_name(name);
    ch->set_unit(unit);
  }
  v1::DutModel created;
  const grpc::Status s = catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &created);
  ASSERT_TRUE(s.ok()) << s.error_message();
  auto expect_as_given = [](const v1::DutModel& m) {
    EXPECT_EQ(m.model_id(), "imu-2");
    EXPECT_EQ(m.manufacturer(), "ACME Inertial");
    EXPECT_EQ(m.display_name(), "ACME two-axis IMU");
    ASSERT_EQ(m.channels_size(), 2);
    EXPECT_EQ(m.channels(0).name(), "gz");
    EXPECT_EQ(m.channels(0).unit(), "deg/s");
    EXPECT_EQ(m.channels(1).name(), "ax");
    EXPECT_EQ(m.channels(1).unit(), "m/s^2");
  };
  expect_as_given(created);
  v1::GetDutModelRequest g;
  g.set_model_id("imu-2");
  v1::DutModel got;
  ASSERT_TRUE(catalog_->GetDutModel(Ctx(kQa).get(), g, &got).ok());
  expect_as_given(got);
  v1::ListDutModelsResponse list;
  ASSERT_TRUE(catalog_->ListDutModels(Ctx(kOp).get(), {}, &list).ok());
  ASSERT_EQ(list.models_size(), 1);
  expect_as_given(list.models(0));
}

// A model's noise model (docs/api.md "Noise model") is stored with its units spelt as the
// API lists them and read back; a unit of another quantity, a channel that is not a rate
// or acceleration, a negative value and an entry without a term are refused naming the
// field, and nothing is stored.
TEST_F(GrpcServerTest, NoiseModelRoundTripsAndIsChecked) {
  v1::CreateDutModelRequest mr;
  v1::DutModel* in = mr.mutable_model();
  in->set_model_id("imu-n");
  in->set_kind(v1::DUT_KIND_IMU);
  for (const auto& [name, unit] :
       {std::pair{"gz", "deg/s"}, std::pair{"ax", "m/s^2"}, std::pair{"t", "degC"}}) {
    v1::Channel* ch = in->add_channels();
    ch->set_name(name);
    ch->set_unit(unit);
  }
  v1::ChannelNoise* gz = in->mutable_noise_model()->add_channels();
  gz->set_channel("gz");
  gz->mutable_white()->set_value(0.05);
  gz->mutable_white()->set_unit("deg/rt-hr");
  gz->mutable_bias_instability()->set_value(0.5);
  gz->mutable_bias_instability()->set_unit("dph");
  gz->set_correlation_time_s(63.4);
  v1::ChannelNoise* ax = in->mutable_noise_model()->add_channels();
  ax->set_channel("ax");
  ax->mutable_white()->set_value(4.9e-4);
  ax->mutable_white()->set_unit("m/s2/sqrt(Hz)");
  ax->mutable_rate_random_walk()->set_value(1e-4);
  ax->mutable_rate_random_walk()->set_unit("m/s^2/sqrt(h)");
  v1::DutModel created;
  const grpc::Status s = catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &created);
  ASSERT_TRUE(s.ok()) << s.error_message();
  v1::GetDutModelRequest g;
  g.set_model_id("imu-n");
  v1::DutModel got;
  ASSERT_TRUE(catalog_->GetDutModel(Ctx(kQa).get(), g, &got).ok());
  ASSERT_EQ(got.noise_model().channels_size(), 2);
  const v1::ChannelNoise& n = got.noise_model().channels(0);
  EXPECT_EQ(n.channel(), "gz");
  EXPECT_EQ(n.white().value(), 0.05);
  EXPECT_EQ(n.white().unit(), "deg/sqrt(h)");
  EXPECT_EQ(n.bias_instability().unit(), "deg/h");
  EXPECT_EQ(n.correlation_time_s(), 63.4);
  EXPECT_EQ(n.rate_random_walk().value(), 0);
  EXPECT_EQ(got.noise_model().channels(1).white().unit(), "m/s^2/sqrt(Hz)");
  EXPECT_EQ(got.noise_model().channels(1).rate_random_walk().unit(), "m/s^2/sqrt(h)");

  struct Case {
    std::function<void(v1::ChannelNoise*)> spoil;
    std::string message;
  };
  const Case cases[] = {
      {[](v1::ChannelNoise* c) { c->mutable_white()->set_unit("m/s/sqrt(h)"); },
       "model.noise_model.channels[0].white.unit: 'm/s/sqrt(h)' is not one of deg/sqrt(h)"},
      {[](v1::ChannelNoise* c) { c->set_channel("t"); },
       "model.noise_model.channels[0].channel: 't' is in degC"},
      {[](v1::ChannelNoise* c) { c->set_channel("gy"); },
       "model.noise_model.channels[0].channel: 'gy' is not a channel of the model"},
      {[](v1::ChannelNoise* c) { c->mutable_bias_instability()->set_value(-1); },
       "model.noise_model.channels[0].bias_instability: must be finite and >= 0"},
      {[](v1::ChannelNoise* c) {
         c->clear_white();
         c->clear_bias_instability();
       },
       "model.noise_model.channels[0]: states no noise term"},
  };
  for (const Case& c : cases) {
    v1::CreateDutModelRequest bad = mr;
    bad.mutable_model()->set_model_id("imu-bad");
    c.spoil(bad.mutable_model()->mutable_noise_model()->mutable_channels(0));
    v1::DutModel m;
    const grpc::Status st = catalog_->CreateDutModel(Ctx(kAdmin).get(), bad, &m);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.message;
    EXPECT_THAT(st.error_message(), HasSubstr(c.message));
  }
  v1::ListDutModelsResponse list;
  ASSERT_TRUE(catalog_->ListDutModels(Ctx(kOp).get(), {}, &list).ok());
  EXPECT_EQ(list.models_size(), 1);
}

TEST_F(GrpcServerTest, BadChannelIsInvalidArgumentNamingTheField) {
  v1::CreateDutModelRequest mr;
  mr.mutable_model()->set_model_id("imu-bad");
  mr.mutable_model()->set_kind(v1::DUT_KIND_IMU);
  v1::Channel* first = mr.mutable_model()->add_channels();
  first->set_name("gx");
  first->set_unit("deg/s");
  v1::Channel* second = mr.mutable_model()->add_channels();
  v1::DutModel m;
  struct Case {
    std::string name, unit, field;
  };
  for (const Case& c :
       {Case{"", "V", "model.channels[1].name"}, Case{"G.X", "V", "model.channels[1].name"},
        Case{"gx", "V", "model.channels[1].name"},  // duplicate
        Case{"gy", "", "model.channels[1].unit"}}) {
    second->set_name(c.name);
    second->set_unit(c.unit);
    const grpc::Status s = catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &m);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.field;
    EXPECT_THAT(s.error_message(), HasSubstr(c.field));
  }
  v1::ListDutModelsResponse list;
  ASSERT_TRUE(catalog_->ListDutModels(Ctx(kOp).get(), {}, &list).ok());
  EXPECT_EQ(list.models_size(), 0);
}

// Spec limits are checked against what the job types report (docs/api.md "Spec limits"):
// a misspelt key, a missing unit and a unit of another quantity are refused, nothing is
// stored; an equivalent spelling is stored as the results spell it.
TEST_F(GrpcServerTest, SpecLimitsAreCheckedWhenTheModelIsCreated) {
  v1::CreateDutModelRequest mr;
  mr.mutable_model()->set_model_id("fog-limits");
  mr.mutable_model()->set_kind(v1::DUT_KIND_SINGLE_AXIS_GYRO);
  v1::Channel* ch = mr.mutable_model()->add_channels();
  ch->set_name("gz");
  ch->set_unit("deg/s");
  v1::SpecLimit* ok = mr.mutable_model()->add_spec_limits();
  ok->set_metric("allan.arw_deg_per_sqrt_h");
  ok->set_unit("deg/rt-hr");
  ok->set_upper(0.1);
  v1::SpecLimit* bad = mr.mutable_model()->add_spec_limits();
  struct Case {
    std::string metric, unit, want;
  };
  v1::DutModel m;
  for (const Case& c : {Case{"rate.scalefactor", "deg/s/(deg/s)", "model.spec_limits[1].metric"},
                        Case{"rate.scale_factor", "", "no unit"},
                        Case{"rate.scale_factor", "ppm", "model.spec_limits[1].unit"}}) {
    bad->set_metric(c.metric);
    bad->set_unit(c.unit);
    const grpc::Status s = catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &m);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.want;
    EXPECT_THAT(s.error_message(), HasSubstr(c.want));
  }
  v1::ListDutModelsResponse list;
  ASSERT_TRUE(catalog_->ListDutModels(Ctx(kOp).get(), {}, &list).ok());
  EXPECT_EQ(list.models_size(), 0);
  bad->set_metric("rate.scale_factor");
  bad->set_unit("deg/s / (deg/s)");
  ASSERT_TRUE(catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &m).ok());
  ASSERT_EQ(m.spec_limits_size(), 2);
  EXPECT_EQ(m.spec_limits(0).unit(), "deg/sqrt(h)");
  EXPECT_EQ(m.spec_limits(1).unit(), "deg/s/(deg/s)");
}

TEST_F(GrpcServerTest, BadFieldsAreInvalidArgumentNamingTheField) {
  v1::CreateDutModelRequest mr;
  mr.mutable_model()->set_model_id("Bad Id!");
  v1::DutModel m;
  grpc::Status s = catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &m);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("model.model_id"), std::string::npos) << s.error_message();
  v1::ListJobsRequest lr;
  lr.set_page_size(-1);
  v1::ListJobsResponse lresp;
  s = jobs_->ListJobs(Ctx(kOp).get(), lr, &lresp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("page_size"), std::string::npos);
  const std::string dut = MakeDut("fog-b", "SN2");
  v1::SubmitJobRequest r = RateJob(dut, "");
  v1::Job j;
  s = jobs_->SubmitJob(Ctx(kOp).get(), r, &j);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("request_id"), std::string::npos);
  r = RateJob(dut, "req-bad");
  r.mutable_job()->mutable_rate_scale_factor()->add_rates_dps(5000);  // above the table's max
  s = jobs_->SubmitJob(Ctx(kOp).get(), r, &j);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("rates_dps"), std::string::npos) << s.error_message();
  r = RateJob("abc", "req-bad2");
  s = jobs_->SubmitJob(Ctx(kOp).get(), r, &j);
  EXPECT_NE(s.error_message().find("job.dut_id"), std::string::npos) << s.error_message();
  // No station runs multiposition: FAILED_PRECONDITION saying why.
  r = RateJob(dut, "req-mp");
  r.mutable_job()->set_type(v1::JOB_TYPE_MULTIPOSITION);
  r.mutable_job()->mutable_multiposition()->set_dwell_s(10);
  s = jobs_->SubmitJob(Ctx(kOp).get(), r, &j);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << s.error_message();
  EXPECT_NE(s.error_message().find("multiposition"), std::string::npos) << s.error_message();
}

TEST_F(GrpcServerTest, IdempotentSubmitRunsToCompletedWithResultAndWatch) {
  const std::string dut = MakeDut("fog-c", "SN3");
  v1::Job a, b;
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), RateJob(dut, "req-1"), &a).ok());
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), RateJob(dut, "req-1"), &b).ok());
  EXPECT_EQ(a.job_id(), b.job_id());
  EXPECT_EQ(a.submitted_by(), "alice");
  EXPECT_EQ(a.state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(a.spec().rate_scale_factor().rates_dps_size(), 2);
  engine_->Start();
  v1::WatchJobRequest w;
  w.set_job_id(a.job_id());
  auto ctx = Ctx(kQa);
  auto reader = jobs_->WatchJob(ctx.get(), w);
  v1::JobEvent ev;
  int events = 0;
  v1::JobState last = v1::JOB_STATE_UNSPECIFIED;
  while (reader->Read(&ev)) {
    ++events;
    last = ev.job().state();
  }
  const grpc::Status s = reader->Finish();
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_GE(events, 2);
  ASSERT_EQ(last, v1::JOB_STATE_COMPLETED) << ev.job().message();
  EXPECT_EQ(ev.job().verdict(), v1::VERDICT_PASS);
  v1::GetResultRequest gr;
  gr.set_result_id(ev.job().result_id());
  v1::Result r;
  ASSERT_TRUE(results_->GetResult(Ctx(kQa).get(), gr, &r).ok());
  EXPECT_EQ(r.verdict(), v1::VERDICT_PASS);
  EXPECT_EQ(r.type(), v1::JOB_TYPE_RATE_SCALE_FACTOR);
  EXPECT_EQ(r.reference_certificate(), "CERT-1");
  EXPECT_EQ(r.model_id(), "fog-c");
  // ±100, ±200 deg/s: four steps, each stating the noise of its mean, which the fits
  // propagate (docs/methods.md §5): every rate metric has an uncertainty, with the dof of
  // thousands of samples per step (Welch–Satterthwaite) and its 95 % factor k(ν_eff).
  std::map<std::string, v1::Quantity> q;
  for (const v1::Metric& m : r.metrics()) {
    q[m.metric()] = m.quantity();
    if (m.metric() == "rate.scale_factor") {
      EXPECT_EQ(m.verdict(), v1::VERDICT_PASS);
      EXPECT_GT(m.quantity().value(), 0);
    }
  }
  ASSERT_EQ(q.count("rate.scale_factor"), 1u);
  ASSERT_EQ(q.count("rate.nonlinearity_ppm"), 1u);
  ASSERT_EQ(q.count("rate.asymmetry_ppm"), 1u);
  for (const char* key : {"rate.scale_factor", "rate.nonlinearity_ppm", "rate.asymmetry_ppm"}) {
    const v1::Quantity& qq = q[key];
    EXPECT_FALSE(qq.uncertainty_not_evaluated()) << key;
    EXPECT_GT(qq.standard_uncertainty(), 0) << key;
    EXPECT_GT(qq.effective_dof(), 100) << key;
    EXPECT_DOUBLE_EQ(qq.coverage_factor(), analysis::CoverageFactor(qq.effective_dof())) << key;
    EXPECT_DOUBLE_EQ(qq.expanded_uncertainty(), qq.coverage_factor() * qq.standard_uncertainty())
        << key;
  }
  const v1::Quantity& sfq = q["rate.scale_factor"];
  EXPECT_EQ(r.raw_data_sha256_size(), 4);
  v1::ListResultsRequest lr;
  lr.set_model_id("fog-c");
  v1::ListResultsResponse lresp;
  ASSERT_TRUE(results_->ListResults(Ctx(kOp).get(), lr, &lresp).ok());
  EXPECT_EQ(lresp.results_size(), 1);
  v1::QueryTrendRequest tr;
  tr.set_model_id("fog-c");
  tr.set_metric("rate.scale_factor");
  v1::QueryTrendResponse tresp;
  ASSERT_TRUE(results_->QueryTrend(Ctx(kQa).get(), tr, &tresp).ok());
  ASSERT_EQ(tresp.points_size(), 1);
  EXPECT_EQ(tresp.points(0).serial(), "SN3");
  EXPECT_EQ(tresp.points(0).quantity().coverage_factor(), sfq.coverage_factor());
  EXPECT_EQ(tresp.points(0).quantity().effective_dof(), sfq.effective_dof());
  tr.set_metric("rate.nonlinearity_ppm");
  ASSERT_TRUE(results_->QueryTrend(Ctx(kQa).get(), tr, &tresp).ok());
  ASSERT_EQ(tresp.points_size(), 1);
  EXPECT_FALSE(tresp.points(0).quantity().uncertainty_not_evaluated());
  tr.set_metric("rate.scale_factor");
  EXPECT_EQ(results_->QueryTrend(Ctx(kOp).get(), tr, &tresp).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  v1::VerifyRecordsResponse vr;
  ASSERT_TRUE(audit_->VerifyRecords(Ctx(kQa).get(), {}, &vr).ok());
  EXPECT_TRUE(vr.ok());
  EXPECT_GE(vr.checks_size(), 1);
}

// The job's last event: WatchJob read until the stream ends (it ends after a final state).
v1::Job WatchToTheEnd(v1::JobService::Stub& jobs, const std::string& token,
                      const std::string& job_id) {
  v1::WatchJobRequest w;
  w.set_job_id(job_id);
  grpc::ClientContext c;
  c.AddMetadata("authorization", "Bearer " + token);
  auto reader = jobs.WatchJob(&c, w);
  v1::JobEvent ev;
  v1::Job last;
  while (reader->Read(&ev)) last = ev.job();
  const grpc::Status s = reader->Finish();
  EXPECT_TRUE(s.ok()) << s.error_message();
  return last;
}

const v1::Metric* FindMetric(const v1::Result& r, const std::string& key) {
  for (const v1::Metric& m : r.metrics()) {
    if (m.metric() == key) return &m;
  }
  return nullptr;
}

// Revisable limits and a guard band through the API: a result judged against revision 1
// keeps it after the limits are revised; the next result is judged against revision 2, a
// guard band whose outcome is CONDITIONAL_PASS by construction.
TEST_F(GrpcServerTest, RevisedLimitsJudgeLaterResultsWhileEarlierOnesKeepTheirRevision) {
  const std::string dut = MakeDut("fog-rev", "SN-R");  // revision 1: K <= 1e9, simple
  v1::GetDutModelRequest gm;
  gm.set_model_id("fog-rev");
  v1::DutModel model;
  ASSERT_TRUE(catalog_->GetDutModel(Ctx(kOp).get(), gm, &model).ok());
  EXPECT_EQ(model.limits_revision().revision(), 1);
  EXPECT_EQ(model.limits_revision().actor(), "root");
  ASSERT_EQ(model.spec_limits_size(), 1);
  EXPECT_EQ(model.spec_limits(0).decision_rule(), v1::DECISION_RULE_SIMPLE_ACCEPTANCE);
  engine_->Start();
  v1::Job j1;
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), RateJob(dut, "rev-1"), &j1).ok());
  j1 = WatchToTheEnd(*jobs_, kOp, j1.job_id());
  ASSERT_EQ(j1.state(), v1::JOB_STATE_COMPLETED) << j1.message();
  EXPECT_EQ(j1.verdict(), v1::VERDICT_PASS);
  v1::GetResultRequest gr;
  gr.set_result_id(j1.result_id());
  v1::Result r1;
  ASSERT_TRUE(results_->GetResult(Ctx(kQa).get(), gr, &r1).ok());
  EXPECT_EQ(r1.limits_revision(), 1);
  const v1::Metric* sf1 = FindMetric(r1, "rate.scale_factor");
  ASSERT_NE(sf1, nullptr);
  EXPECT_EQ(sf1->verdict(), v1::VERDICT_PASS);
  EXPECT_EQ(sf1->limit().decision_rule(), v1::DECISION_RULE_SIMPLE_ACCEPTANCE);
  EXPECT_EQ(sf1->guard_band(), 0);
  const double k1 = sf1->quantity().value();
  ASSERT_GT(k1, 0);

  // Revision 2: K within ±1 % of the first result, under a guard band of r = 1000. K's
  // uncertainty is never below the reference certificate's relative 1e-5 (docs/methods.md §5,
  // "Budget of K") and its k never below 1.96 (the Student-t 95 % factor is at least the
  // normal one, §10), so w = 1000·U >= 1000·1.96·1e-5·K = 1.96 % of K: wider than half the
  // tolerance (1 %), which leaves no value a PASS, while the same simulated DUT's K lies far
  // inside ±1 % (its scatter is ppm-level): CONDITIONAL_PASS.
  v1::ReviseSpecLimitsRequest rv;
  rv.set_model_id("fog-rev");
  rv.set_reason("guard band after the supplier audit");
  rv.set_base_revision(1);
  v1::SpecLimit* l = rv.add_spec_limits();
  l->set_metric("rate.scale_factor");
  l->set_unit("mV/(deg/s)");
  l->set_lower(0.99 * k1);
  l->set_upper(1.01 * k1);
  l->set_decision_rule(v1::DECISION_RULE_GUARD_BAND);
  l->set_guard_band_multiple(1000);
  v1::DutModel revised;
  // Refused: another role, no reason, a limit CreateDutModel refuses, an unknown model, a
  // stale base revision.
  EXPECT_EQ(catalog_->ReviseSpecLimits(Ctx(kOp).get(), rv, &revised).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  v1::ReviseSpecLimitsRequest bad = rv;
  bad.clear_reason();
  EXPECT_EQ(catalog_->ReviseSpecLimits(Ctx(kAdmin).get(), bad, &revised).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  bad = rv;
  bad.mutable_spec_limits(0)->set_unit("ppm");
  grpc::Status s = catalog_->ReviseSpecLimits(Ctx(kAdmin).get(), bad, &revised);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("spec_limits[0].unit"));
  bad = rv;
  bad.mutable_spec_limits(0)->set_guard_band_multiple(-1);
  s = catalog_->ReviseSpecLimits(Ctx(kAdmin).get(), bad, &revised);
  EXPECT_THAT(s.error_message(), HasSubstr("spec_limits[0].guard_band_multiple"));
  bad = rv;
  bad.set_model_id("no-such-model");
  EXPECT_EQ(catalog_->ReviseSpecLimits(Ctx(kAdmin).get(), bad, &revised).error_code(),
            grpc::StatusCode::NOT_FOUND);
  bad = rv;
  bad.set_base_revision(7);
  EXPECT_EQ(catalog_->ReviseSpecLimits(Ctx(kAdmin).get(), bad, &revised).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  s = catalog_->ReviseSpecLimits(Ctx(kAdmin).get(), rv, &revised);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(revised.limits_revision().revision(), 2);
  EXPECT_EQ(revised.limits_revision().actor(), "root");
  EXPECT_EQ(revised.limits_revision().reason(), "guard band after the supplier audit");
  ASSERT_EQ(revised.spec_limits_size(), 1);
  EXPECT_EQ(revised.spec_limits(0).decision_rule(), v1::DECISION_RULE_GUARD_BAND);
  EXPECT_EQ(revised.spec_limits(0).guard_band_multiple(), 1000);

  v1::Job j2;
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), RateJob(dut, "rev-2"), &j2).ok());
  j2 = WatchToTheEnd(*jobs_, kOp, j2.job_id());
  ASSERT_EQ(j2.state(), v1::JOB_STATE_COMPLETED) << j2.message();
  EXPECT_EQ(j2.verdict(), v1::VERDICT_CONDITIONAL_PASS) << j2.message();
  EXPECT_THAT(j2.message(), ::testing::StartsWith("CONDITIONAL_PASS: inside the spec limits by "
                                                  "less than the guard band: rate.scale_factor"));
  gr.set_result_id(j2.result_id());
  v1::Result r2;
  ASSERT_TRUE(results_->GetResult(Ctx(kQa).get(), gr, &r2).ok());
  EXPECT_EQ(r2.limits_revision(), 2);
  EXPECT_EQ(r2.verdict(), v1::VERDICT_CONDITIONAL_PASS);
  const v1::Metric* sf2 = FindMetric(r2, "rate.scale_factor");
  ASSERT_NE(sf2, nullptr);
  EXPECT_EQ(sf2->verdict(), v1::VERDICT_CONDITIONAL_PASS);
  EXPECT_EQ(sf2->limit().decision_rule(), v1::DECISION_RULE_GUARD_BAND);
  EXPECT_EQ(sf2->limit().guard_band_multiple(), 1000);
  EXPECT_EQ(sf2->limit().lower(), 0.99 * k1);
  // w = r·U of the reported quantity, the same U (ExpandedUncertainty, with the metric's own
  // k) in both places.
  EXPECT_DOUBLE_EQ(sf2->guard_band(), 1000 * sf2->quantity().expanded_uncertainty());
  EXPECT_DOUBLE_EQ(sf2->quantity().expanded_uncertainty(),
                   sf2->quantity().coverage_factor() * sf2->quantity().standard_uncertainty());
  EXPECT_GE(sf2->quantity().coverage_factor(), 1.959963984540054);  // t_0.975(∞)
  EXPECT_GE(sf2->quantity().standard_uncertainty(), 1e-5 * sf2->quantity().value());

  // The first result keeps revision 1 and its PASS.
  gr.set_result_id(j1.result_id());
  ASSERT_TRUE(results_->GetResult(Ctx(kQa).get(), gr, &r1).ok());
  EXPECT_EQ(r1.limits_revision(), 1);
  EXPECT_EQ(r1.verdict(), v1::VERDICT_PASS);
  EXPECT_EQ(FindMetric(r1, "rate.scale_factor")->limit().upper(), 1e9);
  // The model: revision 2 now, revision 1 on request, no revision 3.
  ASSERT_TRUE(catalog_->GetDutModel(Ctx(kQa).get(), gm, &model).ok());
  EXPECT_EQ(model.limits_revision().revision(), 2);
  EXPECT_EQ(model.spec_limits(0).decision_rule(), v1::DECISION_RULE_GUARD_BAND);
  gm.set_limits_revision(1);
  ASSERT_TRUE(catalog_->GetDutModel(Ctx(kQa).get(), gm, &model).ok());
  EXPECT_EQ(model.limits_revision().revision(), 1);
  EXPECT_EQ(model.spec_limits(0).upper(), 1e9);
  EXPECT_EQ(model.spec_limits(0).decision_rule(), v1::DECISION_RULE_SIMPLE_ACCEPTANCE);
  gm.set_limits_revision(3);
  EXPECT_EQ(catalog_->GetDutModel(Ctx(kQa).get(), gm, &model).error_code(),
            grpc::StatusCode::NOT_FOUND);
  // The trend shows each point's verdict in full.
  v1::QueryTrendRequest tr;
  tr.set_model_id("fog-rev");
  tr.set_metric("rate.scale_factor");
  v1::QueryTrendResponse tresp;
  ASSERT_TRUE(results_->QueryTrend(Ctx(kQa).get(), tr, &tresp).ok());
  ASSERT_EQ(tresp.points_size(), 2);
  EXPECT_EQ(tresp.points(0).verdict(), v1::VERDICT_PASS);
  EXPECT_EQ(tresp.points(1).verdict(), v1::VERDICT_CONDITIONAL_PASS);
  v1::VerifyRecordsResponse vr;
  ASSERT_TRUE(audit_->VerifyRecords(Ctx(kQa).get(), {}, &vr).ok());
  EXPECT_TRUE(vr.ok());
}

TEST_F(GrpcServerTest, ListJobsPaginationAndCancel) {
  const std::string dut = MakeDut("fog-d", "SN4");
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    v1::Job j;
    ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), RateJob(dut, "p-" + std::to_string(i)), &j).ok());
    ids.push_back(j.job_id());
  }
  std::vector<std::string> seen;
  v1::ListJobsRequest lr;
  lr.set_page_size(2);
  lr.set_dut_id(dut);
  int pages = 0;
  do {
    v1::ListJobsResponse resp;
    ASSERT_TRUE(jobs_->ListJobs(Ctx(kQa).get(), lr, &resp).ok());
    for (const v1::Job& j : resp.jobs()) seen.push_back(j.job_id());
    lr.set_page_token(resp.next_page_token());
    ++pages;
  } while (!lr.page_token().empty() && pages < 10);
  EXPECT_EQ(seen, ids);
  EXPECT_EQ(pages, 3);
  lr.set_page_token("zz");
  v1::ListJobsResponse resp;
  EXPECT_EQ(jobs_->ListJobs(Ctx(kQa).get(), lr, &resp).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::CancelJobRequest cr;
  cr.set_job_id(ids[0]);
  cr.set_reason("wrong DUT");
  v1::Job j;
  ASSERT_TRUE(jobs_->CancelJob(Ctx(kOp).get(), cr, &j).ok());
  EXPECT_EQ(j.state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(jobs_->CancelJob(Ctx(kOp).get(), cr, &j).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  cr.set_job_id("999999");
  EXPECT_EQ(jobs_->CancelJob(Ctx(kOp).get(), cr, &j).error_code(), grpc::StatusCode::NOT_FOUND);
  lr.clear_page_token();
  lr.add_states(v1::JOB_STATE_CANCELLED);
  lr.set_page_size(0);
  ASSERT_TRUE(jobs_->ListJobs(Ctx(kQa).get(), lr, &resp).ok());
  ASSERT_EQ(resp.jobs_size(), 1);
  EXPECT_TRUE(resp.next_page_token().empty());
  // A plan: two jobs, idempotent, listed by plan id.
  v1::SubmitPlanRequest pr;
  pr.set_dut_id(dut);
  pr.set_request_id("plan-1");
  *pr.add_jobs() = RateJob("", "").job();
  *pr.add_jobs() = RateJob(dut, "").job();
  v1::Plan plan, again;
  ASSERT_TRUE(jobs_->SubmitPlan(Ctx(kOp).get(), pr, &plan).ok());
  ASSERT_TRUE(jobs_->SubmitPlan(Ctx(kOp).get(), pr, &again).ok());
  ASSERT_EQ(plan.jobs_size(), 2);
  EXPECT_EQ(again.jobs(1).job_id(), plan.jobs(1).job_id());
  v1::ListJobsRequest byplan;
  byplan.set_plan_id(plan.plan_id());
  ASSERT_TRUE(jobs_->ListJobs(Ctx(kQa).get(), byplan, &resp).ok());
  EXPECT_EQ(resp.jobs_size(), 2);
}

TEST_F(GrpcServerTest, AQueuedJobSaysWhatItWaitsFor) {
  const std::string dut = MakeDut("fog-w", "SN-W");
  v1::SubmitJobRequest long_job = RateJob(dut, "w-1");
  long_job.mutable_job()->mutable_rate_scale_factor()->set_min_revolutions(200);
  v1::Job first, second;
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), long_job, &first).ok());
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), RateJob(dut, "w-2"), &second).ok());
  EXPECT_EQ(second.message(), "next: station " + api_stations_[0].context.station_id + " is free");
  engine_->Start();
  v1::GetJobRequest g;
  g.set_job_id(second.job_id());
  v1::Job got;
  const std::string want = "waiting for its DUT: job " + first.job_id() +
                           " (rate_scale_factor) is running on station " +
                           api_stations_[0].context.station_id;
  for (int i = 0; i < 200 && got.message() != want; ++i) {  // the first job runs for minutes
    ASSERT_TRUE(jobs_->GetJob(Ctx(kQa).get(), g, &got).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(got.message(), want);
  EXPECT_EQ(got.state(), v1::JOB_STATE_QUEUED);
  v1::CancelJobRequest cr;
  cr.set_job_id(first.job_id());
  v1::Job c;
  ASSERT_TRUE(jobs_->CancelJob(Ctx(kOp).get(), cr, &c).ok());
}

TEST_F(GrpcServerTest, TheChannelAnalysedMustBeOneOfTheModels) {
  const std::string dut = MakeDut("fog-rate", "SN-R", 1e9, "rate", "deg/s");
  ASSERT_FALSE(dut.empty());
  v1::Job j;
  // No channel named: the default "out" is not one of this model's.
  grpc::Status s = jobs_->SubmitJob(Ctx(kOp).get(), RateJob(dut, "rch-1"), &j);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(),
              HasSubstr("job.rate_scale_factor.channel: 'out' is not a channel of model "
                        "fog-rate (its channels: rate); name the channel to analyse"));
  v1::SubmitJobRequest named = RateJob(dut, "rch-2");
  named.mutable_job()->mutable_rate_scale_factor()->set_channel("rate");
  s = jobs_->SubmitJob(Ctx(kOp).get(), named, &j);
  EXPECT_TRUE(s.ok()) << s.error_message();
  // In a plan the error names the job.
  v1::SubmitPlanRequest pr;
  pr.set_dut_id(dut);
  pr.set_request_id("rch-plan");
  *pr.add_jobs() = named.job();
  *pr.add_jobs() = RateJob("", "").job();
  v1::Plan plan;
  s = jobs_->SubmitPlan(Ctx(kOp).get(), pr, &plan);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("jobs[1]"));
}

TEST_F(GrpcServerTest, ChannelParameterRoundTrips) {
  const std::string dut = MakeDut("fog-ch", "SN-CH");
  v1::SubmitJobRequest r = RateJob(dut, "ch-1");
  r.mutable_job()->mutable_rate_scale_factor()->set_channel("out");
  v1::Job j, got;
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), r, &j).ok());
  v1::GetJobRequest g;
  g.set_job_id(j.job_id());
  ASSERT_TRUE(jobs_->GetJob(Ctx(kQa).get(), g, &got).ok());
  EXPECT_EQ(got.spec().rate_scale_factor().channel(), "out");
  // An empty channel stays empty (the procedure's default, "out").
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), RateJob(dut, "ch-2"), &j).ok());
  EXPECT_EQ(j.spec().rate_scale_factor().channel(), "");
}

// GetPlan polled until every job of the plan is final (the engine is running).
v1::Plan WaitForPlan(v1::JobService::Stub& jobs, const std::string& token,
                     const std::string& plan_id) {
  v1::GetPlanRequest req;
  req.set_plan_id(plan_id);
  v1::Plan plan;
  for (int i = 0; i < 1200; ++i) {
    grpc::ClientContext c;
    c.AddMetadata("authorization", "Bearer " + token);
    const grpc::Status s = jobs.GetPlan(&c, req, &plan);
    EXPECT_TRUE(s.ok()) << s.error_message();
    if (!s.ok() || plan.done()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return plan;
}

TEST_F(GrpcServerTest, PlanVerdictCombinesItsJobs) {
  const std::string dut = MakeDut("fog-p", "SN-P");
  v1::GetPlanRequest gp;
  gp.set_plan_id("no-such-plan");
  v1::Plan plan;
  EXPECT_EQ(jobs_->GetPlan(Ctx(kQa).get(), gp, &plan).error_code(), grpc::StatusCode::NOT_FOUND);
  // Plan 1: two jobs, the second cancelled before it runs: the DUT is not fully tested.
  v1::SubmitPlanRequest pr;
  pr.set_dut_id(dut);
  pr.set_request_id("plan-v1");
  *pr.add_jobs() = RateJob("", "").job();
  *pr.add_jobs() = RateJob("", "").job();
  ASSERT_TRUE(jobs_->SubmitPlan(Ctx(kOp).get(), pr, &plan).ok());
  EXPECT_FALSE(plan.done());
  EXPECT_EQ(plan.verdict(), v1::VERDICT_UNSPECIFIED);
  EXPECT_THAT(plan.message(), HasSubstr("2 of 2 jobs still to finish"));
  v1::CancelJobRequest cr;
  cr.set_job_id(plan.jobs(1).job_id());
  cr.set_reason("fixture damaged");
  v1::Job cancelled;
  ASSERT_TRUE(jobs_->CancelJob(Ctx(kOp).get(), cr, &cancelled).ok());
  // Plan 2: one job on a model whose scale-factor limit no gyro meets: FAIL.
  const std::string tight = MakeDut("fog-tight", "SN-T", 1e-12);
  ASSERT_FALSE(tight.empty());
  v1::SubmitPlanRequest pr2;
  pr2.set_dut_id(tight);
  pr2.set_request_id("plan-v2");
  *pr2.add_jobs() = RateJob("", "").job();
  v1::Plan plan2;
  ASSERT_TRUE(jobs_->SubmitPlan(Ctx(kOp).get(), pr2, &plan2).ok());
  // Plan 3: one job within the generous limit: PASS.
  v1::SubmitPlanRequest pr3 = pr;
  pr3.set_request_id("plan-v3");
  pr3.mutable_jobs()->RemoveLast();
  v1::Plan plan3;
  ASSERT_TRUE(jobs_->SubmitPlan(Ctx(kOp).get(), pr3, &plan3).ok());
  // Plan 4: the model's only limit is on a metric a rate job does not produce: nothing is
  // checked, so neither the job, its result nor the plan is PASS.
  v1::CreateDutModelRequest mr;
  mr.mutable_model()->set_model_id("fog-unchecked");
  mr.mutable_model()->set_kind(v1::DUT_KIND_SINGLE_AXIS_GYRO);
  auto* ch = mr.mutable_model()->add_channels();
  ch->set_name("out");
  ch->set_unit("mV");
  auto* lim = mr.mutable_model()->add_spec_limits();
  lim->set_metric("allan.arw_deg_per_sqrt_h");
  lim->set_unit("deg/sqrt(h)");
  lim->set_upper(1);
  v1::DutModel unchecked_model;
  ASSERT_TRUE(catalog_->CreateDutModel(Ctx(kAdmin).get(), mr, &unchecked_model).ok());
  v1::CreateDutRequest dr;
  dr.set_model_id("fog-unchecked");
  dr.set_serial("SN-U");
  v1::Dut unchecked;
  ASSERT_TRUE(catalog_->CreateDut(Ctx(kOp).get(), dr, &unchecked).ok());
  v1::SubmitPlanRequest pr4 = pr3;
  pr4.set_request_id("plan-v4");
  pr4.set_dut_id(unchecked.dut_id());
  v1::Plan plan4;
  ASSERT_TRUE(jobs_->SubmitPlan(Ctx(kOp).get(), pr4, &plan4).ok());
  // Plan 5: a limit on the asymmetry, and a rate job at one rate (±100 deg/s), which cannot
  // identify it: the limit goes unchecked, so the job and the plan are NOT_EVALUATED.
  v1::CreateDutModelRequest ma = mr;
  ma.mutable_model()->set_model_id("fog-asym");
  ma.mutable_model()->mutable_spec_limits(0)->set_metric("rate.asymmetry_ppm");
  ma.mutable_model()->mutable_spec_limits(0)->set_unit("ppm");
  ma.mutable_model()->mutable_spec_limits(0)->set_lower(-1e6);
  ma.mutable_model()->mutable_spec_limits(0)->set_upper(1e6);
  v1::DutModel asym_model;
  ASSERT_TRUE(catalog_->CreateDutModel(Ctx(kAdmin).get(), ma, &asym_model).ok());
  dr.set_model_id("fog-asym");
  dr.set_serial("SN-A");
  v1::Dut asym;
  ASSERT_TRUE(catalog_->CreateDut(Ctx(kOp).get(), dr, &asym).ok());
  v1::SubmitPlanRequest pr5 = pr3;
  pr5.set_request_id("plan-v5");
  pr5.set_dut_id(asym.dut_id());
  pr5.mutable_jobs(0)->mutable_rate_scale_factor()->clear_rates_dps();
  pr5.mutable_jobs(0)->mutable_rate_scale_factor()->add_rates_dps(100);
  v1::Plan plan5;
  ASSERT_TRUE(jobs_->SubmitPlan(Ctx(kOp).get(), pr5, &plan5).ok());
  engine_->Start();

  plan = WaitForPlan(*jobs_, kQa, "plan-v1");
  ASSERT_TRUE(plan.done()) << plan.message();
  EXPECT_EQ(plan.jobs(0).state(), v1::JOB_STATE_COMPLETED) << plan.jobs(0).message();
  EXPECT_EQ(plan.jobs_completed(), 1);
  EXPECT_EQ(plan.jobs_failed(), 1);
  EXPECT_EQ(plan.verdict(), v1::VERDICT_NOT_EVALUATED);
  EXPECT_THAT(plan.message(), HasSubstr("job " + plan.jobs(1).job_id() +
                                        " (rate_scale_factor) was cancelled: fixture damaged"));
  EXPECT_EQ(plan.dut_id(), dut);

  plan2 = WaitForPlan(*jobs_, kOp, "plan-v2");
  ASSERT_TRUE(plan2.done());
  EXPECT_EQ(plan2.jobs(0).state(), v1::JOB_STATE_COMPLETED) << plan2.jobs(0).message();
  EXPECT_EQ(plan2.verdict(), v1::VERDICT_FAIL);
  EXPECT_THAT(plan2.message(),
              HasSubstr("out of spec: job " + plan2.jobs(0).job_id() + " (rate_scale_factor)"));

  plan3 = WaitForPlan(*jobs_, kOp, "plan-v3");
  ASSERT_TRUE(plan3.done());
  EXPECT_EQ(plan3.verdict(), v1::VERDICT_PASS) << plan3.message();
  EXPECT_EQ(plan3.message(), "all 1 jobs passed");

  plan4 = WaitForPlan(*jobs_, kOp, "plan-v4");
  ASSERT_TRUE(plan4.done());
  ASSERT_EQ(plan4.jobs(0).state(), v1::JOB_STATE_COMPLETED) << plan4.jobs(0).message();
  EXPECT_EQ(plan4.jobs(0).verdict(), v1::VERDICT_NOT_EVALUATED);
  EXPECT_EQ(plan4.verdict(), v1::VERDICT_NOT_EVALUATED);
  EXPECT_EQ(plan4.message(), "no job had a spec limit to check");
  v1::GetResultRequest gr;
  gr.set_result_id(plan4.jobs(0).result_id());
  v1::Result res;
  ASSERT_TRUE(results_->GetResult(Ctx(kQa).get(), gr, &res).ok());
  EXPECT_EQ(res.verdict(), v1::VERDICT_NOT_EVALUATED);
  ASSERT_GT(res.metrics_size(), 0);
  for (const v1::Metric& m : res.metrics()) {
    EXPECT_EQ(m.verdict(), v1::VERDICT_NOT_EVALUATED) << m.metric();
  }

  plan5 = WaitForPlan(*jobs_, kOp, "plan-v5");
  ASSERT_TRUE(plan5.done());
  ASSERT_EQ(plan5.jobs(0).state(), v1::JOB_STATE_COMPLETED) << plan5.jobs(0).message();
  EXPECT_EQ(plan5.jobs(0).verdict(), v1::VERDICT_NOT_EVALUATED);
  EXPECT_THAT(plan5.jobs(0).message(), HasSubstr("not evaluated"));
  EXPECT_THAT(plan5.jobs(0).message(), HasSubstr("rate.asymmetry_ppm"));
  EXPECT_EQ(plan5.verdict(), v1::VERDICT_NOT_EVALUATED);
  EXPECT_THAT(plan5.message(), HasSubstr("(rate_scale_factor): rate.asymmetry_ppm"));
  gr.set_result_id(plan5.jobs(0).result_id());
  v1::Result res5;
  ASSERT_TRUE(results_->GetResult(Ctx(kQa).get(), gr, &res5).ok());
  EXPECT_EQ(res5.verdict(), v1::VERDICT_NOT_EVALUATED);
  const v1::Metric* row = nullptr;
  for (const v1::Metric& m : res5.metrics()) {
    if (m.metric() == "rate.asymmetry_ppm") row = &m;
  }
  ASSERT_NE(row, nullptr);
  EXPECT_FALSE(row->has_quantity());  // nothing was measured
  EXPECT_EQ(row->verdict(), v1::VERDICT_NOT_EVALUATED);
  EXPECT_EQ(row->limit().unit(), "ppm");
  EXPECT_EQ(row->limit().upper(), 1e6);
}

TEST_F(GrpcServerTest, CancelRunningJobAndWatchClientCancel) {
  const std::string dut = MakeDut("fog-e", "SN5");
  v1::SubmitJobRequest r = RateJob(dut, "long-1");
  r.mutable_job()->mutable_rate_scale_factor()->set_min_revolutions(200);
  v1::Job j;
  ASSERT_TRUE(jobs_->SubmitJob(Ctx(kOp).get(), r, &j).ok());
  // A watch the client cancels ends CANCELLED.
  {
    v1::WatchJobRequest w;
    w.set_job_id(j.job_id());
    auto ctx = Ctx(kOp);
    auto reader = jobs_->WatchJob(ctx.get(), w);
    v1::JobEvent ev;
    ASSERT_TRUE(reader->Read(&ev));
    EXPECT_EQ(ev.job().state(), v1::JOB_STATE_QUEUED);
    ctx->TryCancel();
    while (reader->Read(&ev)) {
    }
    EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::CANCELLED);
  }
  engine_->Start();
  v1::GetJobRequest g;
  g.set_job_id(j.job_id());
  for (int i = 0; i < 200 && j.state() != v1::JOB_STATE_RUNNING; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_TRUE(jobs_->GetJob(Ctx(kOp).get(), g, &j).ok());
  }
  ASSERT_EQ(j.state(), v1::JOB_STATE_RUNNING);
  v1::CancelJobRequest cr;
  cr.set_job_id(j.job_id());
  cr.set_reason("operator stop");
  ASSERT_TRUE(jobs_->CancelJob(Ctx(kOp).get(), cr, &j).ok());
  v1::WatchJobRequest w;
  w.set_job_id(j.job_id());
  auto ctx = Ctx(kOp);
  auto reader = jobs_->WatchJob(ctx.get(), w);
  v1::JobEvent ev;
  while (reader->Read(&ev)) {
  }
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_EQ(ev.job().state(), v1::JOB_STATE_CANCELLED) << ev.job().message();
}

// The request of the job that once took the server down: 200 000 pulses (≈ 4 MB, inside the
// 4 MiB message limit) × 3 repeats. It is refused by its counts alone, before any conversion
// and before any station is asked, naming the limit (docs/server.md, [limits]).
TEST_F(GrpcServerTest, A200000PulseShockJobIsRefusedNamingMaxStepsPerJob) {
  const std::string dut = MakeDut("fog-shock", "SN-S");
  v1::SubmitJobRequest r;
  r.set_request_id("shock-200k");
  r.mutable_job()->set_type(v1::JOB_TYPE_SHOCK_DELAY);
  r.mutable_job()->set_dut_id(dut);
  for (int i = 0; i < 200'000; ++i) {
    v1::ShockPoint* p = r.mutable_job()->mutable_shock_delay()->add_pulses();
    p->set_width_s(0.01 + 1e-9 * i);
    p->set_peak_dps2(1000);
  }
  ASSERT_GT(r.ByteSizeLong(), 3'900'000u);
  ASSERT_LT(r.ByteSizeLong(), 4u << 20);
  v1::Job j;
  const grpc::Status s = jobs_->SubmitJob(Ctx(kOp).get(), r, &j);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
  EXPECT_EQ(s.error_message(),
            "job.shock_delay: 200000 pulses × 3 repeats make 600000 steps, more than "
            "max_steps_per_job 2000");
  // With repeats set, and inside a plan (which names the spec).
  r.mutable_job()->mutable_shock_delay()->set_repeats(1000);
  v1::SubmitPlanRequest plan;
  plan.set_request_id("plan-200k");
  plan.set_dut_id(dut);
  *plan.add_jobs() = RateJob(dut, "").job();
  *plan.add_jobs() = r.job();
  v1::Plan out;
  const grpc::Status ps = jobs_->SubmitPlan(Ctx(kOp).get(), plan, &out);
  EXPECT_EQ(ps.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << ps.error_message();
  EXPECT_THAT(ps.error_message(),
              HasSubstr("jobs[1]: job.shock_delay: 200000 pulses × 1000 repeats make 200000000 "
                        "steps, more than max_steps_per_job 2000"));
  v1::ListJobsResponse listed;
  ASSERT_TRUE(jobs_->ListJobs(Ctx(kOp).get(), v1::ListJobsRequest(), &listed).ok());
  EXPECT_EQ(listed.jobs_size(), 0);  // nothing was stored
}

// Each limit of [limits] through the real server, with max_record_samples lowered so that a
// record within the duration limit can exceed it; the station's sample rate (200 Hz) is the
// one the server read from its stream when it reached the station (ConnectStations).
class GrpcServerLimitsTest : public GrpcServerTest {
 protected:
  GrpcServerLimitsTest() {
    limits_.max_record_samples = 100'000;
    job_types_ = {"rate_scale_factor", "allan_variance"};
  }
  grpc::Status Submit(const v1::SubmitJobRequest& r) {
    v1::Job j;
    return jobs_->SubmitJob(Ctx(kOp).get(), r, &j);
  }
  v1::SubmitJobRequest AllanJob(const std::string& dut, const std::string& request_id,
                                double duration_s, double sample_rate_hz) {
    v1::SubmitJobRequest r;
    r.set_request_id(request_id);
    r.mutable_job()->set_type(v1::JOB_TYPE_ALLAN_VARIANCE);
    r.mutable_job()->set_dut_id(dut);
    r.mutable_job()->mutable_allan_variance()->set_duration_s(duration_s);
    r.mutable_job()->mutable_allan_variance()->set_sample_rate_hz(sample_rate_hz);
    return r;
  }
};

TEST_F(GrpcServerLimitsTest, EveryLimitIsInvalidArgumentNamingIt) {
  ASSERT_EQ(api_stations_.size(), 1u);
  EXPECT_DOUBLE_EQ(api_stations_[0].context.sample_rate_hz, 200);
  const std::string dut = MakeDut("fog-lim", "SN-L");

  // max_steps_per_job: 1001 rates, each in both directions.
  v1::SubmitJobRequest r = RateJob(dut, "lim-steps");
  for (int i = 2; i < 1001; ++i) r.mutable_job()->mutable_rate_scale_factor()->add_rates_dps(1);
  grpc::Status s = Submit(r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message(),
            "job.rate_scale_factor: 1001 rates × 2 directions make 2002 steps, more than "
            "max_steps_per_job 2000");

  // max_job_duration_s: 1000 revolutions at 1 deg/s are 100 h in each direction.
  r = RateJob(dut, "lim-duration");
  r.mutable_job()->mutable_rate_scale_factor()->clear_rates_dps();
  r.mutable_job()->mutable_rate_scale_factor()->add_rates_dps(1);
  r.mutable_job()->mutable_rate_scale_factor()->set_min_revolutions(1000);
  s = Submit(r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("more than max_job_duration_s 172800"));
  EXPECT_THAT(s.error_message(), HasSubstr("job: rate_scale_factor: the plan takes 720"));
  // ... and an Allan record of 7 days.
  s = Submit(AllanJob(dut, "lim-allan-7d", 7 * 86400, 0));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("more than max_job_duration_s 172800"));

  // max_record_samples: 2 revolutions at 1 deg/s are 720 s, 144 000 samples at 200 Hz.
  r.mutable_job()->mutable_rate_scale_factor()->set_min_revolutions(2);
  r.set_request_id("lim-samples");
  s = Submit(r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("records 144000 samples (720 s at station " +
                                           api_stations_[0].context.station_id +
                                           "'s 200 Hz), more than max_record_samples 100000"));
  s = Submit(AllanJob(dut, "lim-allan-samples", 600, 0));  // 120 000 samples
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("max_record_samples 100000"));
  r.mutable_job()->mutable_rate_scale_factor()->set_min_revolutions(1);  // 72 000: accepted
  r.set_request_id("lim-samples-ok");
  EXPECT_TRUE(Submit(r).ok());

  // A parameter list longer than a job's plan can be, and a string beyond its size.
  r = RateJob(dut, "lim-channels");
  r.mutable_job()->set_type(v1::JOB_TYPE_MULTIPOSITION);
  r.mutable_job()->mutable_multiposition()->set_dwell_s(10);
  for (int i = 0; i < 2001; ++i) r.mutable_job()->mutable_multiposition()->add_channels("gz");
  s = Submit(r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(),
              HasSubstr("job.multiposition.channels: 2001 entries, more than max_steps_per_job "
                        "2000"));
  r = AllanJob(dut, "lim-taus", 60, 0);
  r.mutable_job()->mutable_allan_variance()->set_taus(std::string(4'000'000, '1'));
  s = Submit(r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message(),
            "job.allan_variance.taus: 4000000 characters, more than the 1024 a string parameter "
            "may hold");
}

// The station's rate is known at submit: a sample_rate_hz that does not divide it is a bad
// request naming both rates, not a job that fails when it runs.
TEST_F(GrpcServerLimitsTest, AllanSampleRateMustDivideTheStationsRate) {
  const std::string dut = MakeDut("fog-dec", "SN-D");
  const grpc::Status s = Submit(AllanJob(dut, "dec-70", 60, 70));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message(),
            "job: allan_variance: sample_rate_hz 70 is not the station's 200 Hz divided by a "
            "whole number (e.g. 200, 100, 20 Hz)");
  EXPECT_TRUE(Submit(AllanJob(dut, "dec-50", 60, 50)).ok());
}

}  // namespace
}  // namespace gyrocal::server
