// The job-type registry: every entry complete and consistent with the .proto and with
// docs/api.md, and the conversions between params messages and the procedures' JSON.
#include "gyrocal/server/job_types.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <cctype>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "gyrocal/hardware/testing/turntables.h"
#include "gyrocal/v1/catalog.pb.h"

namespace gyrocal::server {
namespace {

namespace v1 = ::gyrocal::v1;
using google::protobuf::FieldDescriptor;

std::string ReadDoc(const std::string& name) {
  std::ifstream in(std::string(GYROCAL_DOCS_DIR) + "/" + name);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The text of a markdown section: from its heading to the next heading of any level.
std::string Section(const std::string& doc, const std::string& heading) {
  const std::size_t at = doc.find("\n" + heading + "\n");
  if (at == std::string::npos) return "";
  const std::size_t from = at + heading.size() + 2;
  const std::size_t to = doc.find("\n#", from);
  return doc.substr(from, to == std::string::npos ? std::string::npos : to - from);
}

// The line of a markdown table that starts with "| `cell` |".
std::string TableRow(const std::string& text, const std::string& cell) {
  const std::size_t at = text.find("| `" + cell + "` |");
  if (at == std::string::npos) return "";
  return text.substr(at, text.find('\n', at) - at);
}

// "`name`", as docs/api.md marks parameters and keys.
std::string Code(std::string_view name) {
  std::string s;
  s.reserve(name.size() + 2);
  s.append(1, '`').append(name).append(1, '`');
  return s;
}

std::string Upper(std::string_view s) {
  std::string u(s);
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u;
}

TEST(JobTypesTest, EveryEntryIsCompleteAndMatchesTheProto) {
  const google::protobuf::OneofDescriptor* oneof =
      v1::JobSpec::descriptor()->FindOneofByName("params");
  ASSERT_NE(oneof, nullptr);
  std::set<int> enums;
  for (const JobTypeInfo& t : JobTypes()) {
    SCOPED_TRACE(std::string(t.name));
    EXPECT_FALSE(t.name.empty());
    EXPECT_EQ(v1::JobType_Name(t.proto_type), "JOB_TYPE_" + Upper(t.name));
    EXPECT_TRUE(enums.insert(t.proto_type).second) << "two entries share an enum value";
    const FieldDescriptor* f = v1::JobSpec::descriptor()->FindFieldByNumber(t.spec_field);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->name(), t.name);
    EXPECT_EQ(f->containing_oneof(), oneof);
    ASSERT_NE(t.params, nullptr);
    EXPECT_EQ(f->message_type(), t.params->GetDescriptor());
    EXPECT_NE(t.make, nullptr);
    EXPECT_NE(t.count_steps, nullptr);
    EXPECT_TRUE(t.channel_param == "channel" || t.channel_param == "channels") << t.channel_param;
    EXPECT_NE(t.params->GetDescriptor()->FindFieldByName(std::string(t.channel_param)), nullptr)
        << "the channel parameter is not a field of the params message";
    EXPECT_FALSE(t.default_channels.empty());
    EXPECT_FALSE(t.metric_keys.empty());
    EXPECT_EQ(FindJobType(t.name), &t);
    EXPECT_EQ(FindJobType(t.proto_type), &t);
  }
  // Every enum value but UNSPECIFIED and every member of the oneof has an entry.
  for (int i = 0; i < v1::JobType_descriptor()->value_count(); ++i) {
    const int n = v1::JobType_descriptor()->value(i)->number();
    if (n == v1::JOB_TYPE_UNSPECIFIED) continue;
    EXPECT_NE(FindJobType(static_cast<v1::JobType>(n)), nullptr)
        << v1::JobType_descriptor()->value(i)->name();
  }
  for (int i = 0; i < oneof->field_count(); ++i) {
    EXPECT_NE(FindJobType(oneof->field(i)->name()), nullptr) << oneof->field(i)->name();
  }
  EXPECT_EQ(FindJobType("warp_drive"), nullptr);
  EXPECT_EQ(FindJobType(v1::JOB_TYPE_UNSPECIFIED), nullptr);
}

TEST(JobTypesTest, EveryTypeItsParametersAndMetricKeysAreDocumentedInApiMd) {
  const std::string api = ReadDoc("api.md");
  ASSERT_FALSE(api.empty()) << "cannot read docs/api.md";
  const std::string jobs = Section(api, "### Jobs");
  const std::string metrics = Section(api, "### Metric keys");
  ASSERT_FALSE(jobs.empty());
  ASSERT_FALSE(metrics.empty());
  for (const JobTypeInfo& t : JobTypes()) {
    SCOPED_TRACE(std::string(t.name));
    const std::string row = TableRow(jobs, v1::JobType_Name(t.proto_type));
    ASSERT_FALSE(row.empty()) << "no row for the type in docs/api.md \"Jobs\"";
    const google::protobuf::Descriptor* d = t.params->GetDescriptor();
    for (int i = 0; i < d->field_count(); ++i) {
      EXPECT_NE(row.find(Code(d->field(i)->name())), std::string::npos)
          << "parameter " << d->field(i)->name() << " is not in its row: " << row;
    }
    for (std::string_view key : t.metric_keys) {
      EXPECT_NE(metrics.find(Code(key)), std::string::npos)
          << "metric key " << key << " is not in docs/api.md \"Metric keys\"";
    }
  }
}

TEST(JobTypesTest, StationKindsDefaultToRegisteredTypes) {
  ASSERT_FALSE(StationKinds().empty());
  for (const StationKindInfo& k : StationKinds()) {
    EXPECT_FALSE(k.default_job_types.empty()) << k.name;
    for (std::string_view type : k.default_job_types) {
      EXPECT_NE(FindJobType(type), nullptr) << k.name << ": " << type;
    }
    EXPECT_EQ(FindStationKind(k.name), &k);
  }
  EXPECT_EQ(FindStationKind("lathe"), nullptr);
  // The API names the kinds as its StationKind enum, after the registry's names.
  for (const StationKindInfo& k : StationKinds()) {
    v1::StationKind e = v1::STATION_KIND_UNSPECIFIED;
    EXPECT_TRUE(v1::StationKind_Parse("STATION_KIND_" + Upper(k.name), &e)) << k.name;
  }
  EXPECT_EQ(v1::StationKind_descriptor()->value_count(),
            static_cast<int>(StationKinds().size()) + 1);  // + UNSPECIFIED
  EXPECT_EQ(StationKindList(), "rate_table, position_table, vibration_exciter or shock_table");
}

TEST(JobTypesTest, ListsForMessages) {
  EXPECT_EQ(JobTypeList(),
            "multiposition, rate_scale_factor, allan_variance, frequency_response or shock_delay");
  EXPECT_EQ(JobTypeList(true),
            "JOB_TYPE_MULTIPOSITION, JOB_TYPE_RATE_SCALE_FACTOR, JOB_TYPE_ALLAN_VARIANCE, "
            "JOB_TYPE_FREQUENCY_RESPONSE or JOB_TYPE_SHOCK_DELAY");
  const auto unknown = MakeProcedure("warp_drive", nlohmann::json::object(), StationContext{});
  ASSERT_EQ(unknown.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find("available: multiposition, rate_scale_factor, "
                                            "allan_variance, frequency_response, shock_delay"),
            std::string::npos)
      << unknown.status();
}

TEST(JobTypesTest, MetricKeyPatterns) {
  EXPECT_TRUE(MetricKeyMatches("rate.bias", "rate.bias"));
  EXPECT_FALSE(MetricKeyMatches("rate.bias", "rate.bias2"));
  EXPECT_FALSE(MetricKeyMatches("rate.bias", "rate.bia"));
  EXPECT_TRUE(MetricKeyMatches("accel.bias_{x,y,z}_mps2", "accel.bias_y_mps2"));
  EXPECT_FALSE(MetricKeyMatches("accel.bias_{x,y,z}_mps2", "accel.bias_w_mps2"));
  EXPECT_TRUE(
      MetricKeyMatches("gyro.g_sensitivity_{ij}_dph_per_g", "gyro.g_sensitivity_zx_dph_per_g"));
  EXPECT_FALSE(MetricKeyMatches("accel.scale_misalignment_{ij}", "accel.scale_misalignment_x"));
  EXPECT_FALSE(MetricKeyMatches("accel.scale_misalignment_{ij}", "accel.scale_misalignment_xyz"));
  EXPECT_TRUE(MetricKeyMatches("shock.delay_s_w{T_ms}ms", "shock.delay_s_w5ms"));
  EXPECT_TRUE(MetricKeyMatches("shock.delay_s_w{T_ms}ms", "shock.delay_s_w2.5ms"));
  EXPECT_FALSE(MetricKeyMatches("shock.delay_s_w{T_ms}ms", "shock.delay_s_wms"));
  EXPECT_FALSE(MetricKeyMatches("shock.delay_s_w{T_ms}ms", "shock.delay_s_w5"));
  const JobTypeInfo& mp = *FindJobType("multiposition");
  EXPECT_TRUE(IsMetricKeyOf(mp, "gyro.scale_misalignment_xy"));
  EXPECT_FALSE(IsMetricKeyOf(mp, "rate.scale_factor"));
}

TEST(JobTypesTest, DutChannelsFromParametersOrDefaults) {
  const JobTypeInfo& rate = *FindJobType("rate_scale_factor");
  const JobTypeInfo& mp = *FindJobType("multiposition");
  EXPECT_EQ(DutChannels(rate, nlohmann::json::object()), std::vector<std::string>{"out"});
  EXPECT_EQ(DutChannels(rate, {{"channel", "gz"}}), std::vector<std::string>{"gz"});
  EXPECT_EQ(DutChannels(mp, nlohmann::json::object()),
            (std::vector<std::string>{"ax", "ay", "az", "gx", "gy", "gz"}));
  EXPECT_EQ(DutChannels(mp, {{"channels", {"a1", "a2", "a3", "g1", "g2", "g3"}}}),
            (std::vector<std::string>{"a1", "a2", "a3", "g1", "g2", "g3"}));
}

TEST(JobTypesTest, ParamsToJsonUsesProtoNamesAndLeavesDefaultsOut) {
  v1::JobSpec spec;
  spec.set_type(v1::JOB_TYPE_RATE_SCALE_FACTOR);
  v1::RateScaleFactorParams* p = spec.mutable_rate_scale_factor();
  p->add_rates_dps(10);
  p->add_rates_dps(100.5);
  p->set_min_dwell_s(36);
  Result<SpecParams> j = ParamsFromSpec(spec, JobLimits{});
  ASSERT_TRUE(j.ok()) << j.status();
  EXPECT_EQ(j->type, FindJobType("rate_scale_factor"));
  EXPECT_EQ(j->params, (nlohmann::json{{"rates_dps", {10, 100.5}}, {"min_dwell_s", 36}}));
  // An unset member is the type's parameters at their defaults.
  spec.clear_rate_scale_factor();
  j = ParamsFromSpec(spec, JobLimits{});
  ASSERT_TRUE(j.ok()) << j.status();
  EXPECT_EQ(j->params, nlohmann::json::object());
  // Nested messages keep only what is set.
  v1::JobSpec fr;
  fr.set_type(v1::JOB_TYPE_FREQUENCY_RESPONSE);
  fr.mutable_frequency_response()->add_points()->set_frequency_hz(5);
  j = ParamsFromSpec(fr, JobLimits{});
  ASSERT_TRUE(j.ok()) << j.status();
  EXPECT_EQ(j->params, (nlohmann::json{{"points", {{{"frequency_hz", 5}}}}}));
}

TEST(JobTypesTest, ParamsFromSpecRefusesAMissingTypeOrAnotherTypesParams) {
  v1::JobSpec spec;
  Result<SpecParams> j = ParamsFromSpec(spec, JobLimits{});
  ASSERT_EQ(j.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(j.status().message(),
            "job.type is required (JOB_TYPE_MULTIPOSITION, JOB_TYPE_RATE_SCALE_FACTOR, "
            "JOB_TYPE_ALLAN_VARIANCE, JOB_TYPE_FREQUENCY_RESPONSE or JOB_TYPE_SHOCK_DELAY)");
  spec.set_type(static_cast<v1::JobType>(99));
  EXPECT_EQ(ParamsFromSpec(spec, JobLimits{}).status().code(), StatusCode::kInvalidArgument);
  spec.set_type(v1::JOB_TYPE_ALLAN_VARIANCE);
  spec.mutable_shock_delay()->set_repeats(2);
  j = ParamsFromSpec(spec, JobLimits{});
  ASSERT_EQ(j.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(j.status().message(), "job.params: type allan_variance takes job.allan_variance");
}

// Every type's params message, with every field set, survives the trip to the procedure's
// JSON (as the store keeps it) and back to the message a Job carries.
TEST(JobTypesTest, StoredParametersReadBackIntoTheMessage) {
  v1::JobSpec spec;
  spec.set_type(v1::JOB_TYPE_MULTIPOSITION);
  auto* mp = spec.mutable_multiposition();
  mp->set_positions(8);
  mp->set_dwell_s(30.25);
  mp->set_settle_s(2);
  for (const char* c : {"a1", "a2", "a3", "g1", "g2", "g3"}) mp->add_channels(c);
  v1::JobSpec shock;
  shock.set_type(v1::JOB_TYPE_SHOCK_DELAY);
  auto* sd = shock.mutable_shock_delay();
  auto* pulse = sd->add_pulses();
  pulse->set_width_s(0.005);
  pulse->set_peak_dps2(15000);
  sd->set_repeats(4);
  sd->set_channel("gz");
  sd->set_dut_quantity("angle");
  sd->set_grating_pitch_deg(0.1);
  v1::JobSpec allan;
  allan.set_type(v1::JOB_TYPE_ALLAN_VARIANCE);
  auto* av = allan.mutable_allan_variance();
  av->set_duration_s(3600);
  av->set_sample_rate_hz(50);
  av->set_taus("log:100");
  av->set_channel("gx");
  for (const v1::JobSpec& in : {spec, shock, allan}) {
    Result<SpecParams> j = ParamsFromSpec(in, JobLimits{});
    ASSERT_TRUE(j.ok()) << j.status();
    v1::JobSpec out;
    out.set_type(in.type());
    SetSpecParamsFromJson(*j->type, j->params.dump(), &out);
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(in, out))
        << in.DebugString() << " vs " << out.DebugString();
  }
  // A key the message does not have (written by another server version) is skipped.
  v1::JobSpec out;
  SetSpecParamsFromJson(*FindJobType("rate_scale_factor"),
                        R"({"rates_dps": [10.0], "retired_option": 3})", &out);
  ASSERT_EQ(out.params_case(), v1::JobSpec::kRateScaleFactor);
  EXPECT_EQ(out.rate_scale_factor().rates_dps_size(), 1);
  EXPECT_EQ(out.rate_scale_factor().rates_dps(0), 10.0);
}

// A station that runs every job type: three axes with position, rate, sine and shock modes.
StationContext EveryModeStation() {
  StationContext st;
  st.station_id = "all";
  st.capabilities.mode_support = hardware::kSupportsPosition | hardware::kSupportsRate |
                                 hardware::kSupportsSine | hardware::kSupportsShock;
  hardware::AxisLimits a = hardware::testing::ExciterAxis({500, 2e6, 180, 500, 0.15});
  a.continuous = true;  // rate mode and any position
  st.capabilities.axes = {a, a, a};
  st.latitude_deg = 45;
  return st;
}

// What admission counts on the message (count_steps) is what the procedure plans.
TEST(JobTypesTest, StepCountersAgreeWithThePlans) {
  std::vector<v1::JobSpec> specs(7);
  specs[0].mutable_multiposition()->set_dwell_s(10);
  specs[1].mutable_multiposition()->set_dwell_s(10);
  specs[1].mutable_multiposition()->set_positions(8);
  for (double r : {10, 20, 50}) specs[2].mutable_rate_scale_factor()->add_rates_dps(r);
  specs[3].mutable_allan_variance()->set_duration_s(60);
  for (double f : {1, 2, 5, 10}) {
    v1::SinePoint* p = specs[4].mutable_frequency_response()->add_points();
    p->set_frequency_hz(f);
    p->set_amplitude_deg(0.5);
  }
  for (double w : {0.01, 0.02}) {
    v1::ShockPoint* p = specs[5].mutable_shock_delay()->add_pulses();
    p->set_width_s(w);
    p->set_peak_dps2(1000);
  }
  specs[6] = specs[5];
  specs[6].mutable_shock_delay()->set_repeats(5);
  const JobTypeInfo* types[] = {FindJobType("multiposition"),      FindJobType("multiposition"),
                                FindJobType("rate_scale_factor"),  FindJobType("allan_variance"),
                                FindJobType("frequency_response"), FindJobType("shock_delay"),
                                FindJobType("shock_delay")};
  for (std::size_t i = 0; i < specs.size(); ++i) {
    specs[i].set_type(types[i]->proto_type);
    Result<SpecParams> p = ParamsFromSpec(specs[i], JobLimits{});
    ASSERT_TRUE(p.ok()) << p.status();
    auto proc = MakeProcedure(p->type->name, p->params, EveryModeStation());
    ASSERT_TRUE(proc.ok()) << proc.status();
    const google::protobuf::Message& m = specs[i].GetReflection()->GetMessage(
        specs[i], v1::JobSpec::descriptor()->FindFieldByNumber(p->type->spec_field));
    EXPECT_EQ(p->type->count_steps(m).steps, (*proc)->steps().size()) << specs[i].DebugString();
  }
}

// Counts and sizes are checked on the message, before it is converted, naming the limit.
TEST(JobTypesTest, ParamsBeyondTheLimitsAreRefusedBeforeTheConversion) {
  JobLimits limits;
  limits.max_steps_per_job = 10;
  v1::JobSpec shock;
  shock.set_type(v1::JOB_TYPE_SHOCK_DELAY);
  for (int i = 0; i < 4; ++i) shock.mutable_shock_delay()->add_pulses()->set_width_s(0.01);
  Result<SpecParams> j = ParamsFromSpec(shock, limits);  // 4 × the default 3 repeats
  ASSERT_EQ(j.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(j.status().message(),
            "job.shock_delay: 4 pulses × 3 repeats make 12 steps, more than max_steps_per_job 10");
  shock.mutable_shock_delay()->set_repeats(2);
  EXPECT_TRUE(ParamsFromSpec(shock, limits).ok());

  v1::JobSpec mp;
  mp.set_type(v1::JOB_TYPE_MULTIPOSITION);
  j = ParamsFromSpec(mp, limits);  // 16 positions by default
  ASSERT_EQ(j.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(j.status().message(),
            "job.multiposition: 16 positions make 16 steps, more than max_steps_per_job 10");
  mp.mutable_multiposition()->set_positions(8);
  for (int i = 0; i < 11; ++i) mp.mutable_multiposition()->add_channels("gx");
  j = ParamsFromSpec(mp, limits);
  ASSERT_EQ(j.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(j.status().message(),
            "job.multiposition.channels: 11 entries, more than max_steps_per_job 10 (no "
            "parameter list of a job is longer than its plan)");
  mp.mutable_multiposition()->clear_channels();
  for (int i = 0; i < 6; ++i) mp.mutable_multiposition()->add_channels(i == 3 ? "g" : "a");
  mp.mutable_multiposition()->set_channels(3, std::string(kMaxParamStringChars + 1, 'g'));
  j = ParamsFromSpec(mp, limits);
  ASSERT_EQ(j.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(j.status().message(),
            "job.multiposition.channels[3]: 1025 characters, more than the 1024 a string "
            "parameter may hold");
  mp.mutable_multiposition()->set_channels(3, std::string(kMaxParamStringChars, 'g'));
  EXPECT_TRUE(ParamsFromSpec(mp, limits).ok());

  v1::JobSpec rate;
  rate.set_type(v1::JOB_TYPE_RATE_SCALE_FACTOR);
  for (int i = 0; i < 6; ++i) rate.mutable_rate_scale_factor()->add_rates_dps(10);
  j = ParamsFromSpec(rate, limits);
  ASSERT_EQ(j.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(j.status().message(),
            "job.rate_scale_factor: 6 rates × 2 directions make 12 steps, more than "
            "max_steps_per_job 10");
  v1::JobSpec fr;
  fr.set_type(v1::JOB_TYPE_FREQUENCY_RESPONSE);
  for (int i = 0; i < 11; ++i) fr.mutable_frequency_response()->add_points();
  EXPECT_EQ(ParamsFromSpec(fr, limits).status().message(),
            "job.frequency_response: 11 points make 11 steps, more than max_steps_per_job 10");
}

}  // namespace
}  // namespace gyrocal::server
