// The job-type registry (job_types.h): the entries, and the conversions that read them.
#include "gyrocal/server/job_types.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cctype>

#include "gyrocal/common/check.h"

namespace gyrocal::server {

// The procedures' factories, each defined in its procedure's file.
Result<std::unique_ptr<Procedure>> MakeMultiposition(const nlohmann::json& params,
                                                     const StationContext& station);
Result<std::unique_ptr<Procedure>> MakeRateScaleFactor(const nlohmann::json& params,
                                                       const StationContext& station);
Result<std::unique_ptr<Procedure>> MakeAllanVariance(const nlohmann::json& params,
                                                     const StationContext& station);
Result<std::unique_ptr<Procedure>> MakeFrequencyResponse(const nlohmann::json& params,
                                                         const StationContext& station);
Result<std::unique_ptr<Procedure>> MakeShockDelay(const nlohmann::json& params,
                                                  const StationContext& station);
// Their step counters (JobTypeInfo::count_steps), beside the factories.
PlannedSteps MultipositionSteps(const google::protobuf::Message& params);
PlannedSteps RateScaleFactorSteps(const google::protobuf::Message& params);
PlannedSteps AllanVarianceSteps(const google::protobuf::Message& params);
PlannedSteps FrequencyResponseSteps(const google::protobuf::Message& params);
PlannedSteps ShockDelaySteps(const google::protobuf::Message& params);

namespace {

namespace v1 = ::gyrocal::v1;

std::vector<JobTypeInfo> BuildJobTypes() {
  std::vector<JobTypeInfo> t;
  t.push_back({
      .name = "multiposition",
      .proto_type = v1::JOB_TYPE_MULTIPOSITION,
      .spec_field = v1::JobSpec::kMultipositionFieldNumber,
      .params = &v1::MultipositionParams::default_instance(),
      .make = MakeMultiposition,
      .count_steps = MultipositionSteps,
      .channel_param = "channels",
      .default_channels = {"ax", "ay", "az", "gx", "gy", "gz"},
      .metric_keys = {"accel.bias_{x,y,z}_mps2", "accel.scale_misalignment_{ij}",
                      "accel.k2_{x,y,z}_per_mps2", "gyro.bias_{x,y,z}_dph",
                      "gyro.g_sensitivity_{ij}_dph_per_g", "gyro.scale_misalignment_{ij}"},
      .metric_units = {"m/s^2", "1", "1/(m/s^2)", "deg/h", "deg/h/g", "1"},
      .grating_pitch_param = {},
      .needs_latitude_because = "Earth-rate reference depends on the latitude",
  });
  t.push_back({
      .name = "rate_scale_factor",
      .proto_type = v1::JOB_TYPE_RATE_SCALE_FACTOR,
      .spec_field = v1::JobSpec::kRateScaleFactorFieldNumber,
      .params = &v1::RateScaleFactorParams::default_instance(),
      .make = MakeRateScaleFactor,
      .count_steps = RateScaleFactorSteps,
      .channel_param = "channel",
      .default_channels = {"out"},
      .metric_keys = {"rate.scale_factor", "rate.bias", "rate.nonlinearity_ppm",
                      "rate.asymmetry_ppm"},
      .metric_units = {"{U}/(deg/s)", "{U}", "ppm", "ppm"},
      .grating_pitch_param = {},
      .needs_latitude_because = {},
  });
  t.push_back({
      .name = "allan_variance",
      .proto_type = v1::JOB_TYPE_ALLAN_VARIANCE,
      .spec_field = v1::JobSpec::kAllanVarianceFieldNumber,
      .params = &v1::AllanVarianceParams::default_instance(),
      .make = MakeAllanVariance,
      .count_steps = AllanVarianceSteps,
      .channel_param = "channel",
      .default_channels = {"out"},
      .metric_keys = {"allan.quantization_deg", "allan.arw_deg_per_sqrt_h",
                      "allan.bias_instability_dph", "allan.rrw_dph_per_sqrt_h",
                      "allan.rate_ramp_dph2"},
      .metric_units = {"deg", "deg/sqrt(h)", "deg/h", "deg/h/sqrt(h)", "deg/h^2"},
      .grating_pitch_param = {},
      .needs_latitude_because = {},
  });
  t.push_back({
      .name = "frequency_response",
      .proto_type = v1::JOB_TYPE_FREQUENCY_RESPONSE,
      .spec_field = v1::JobSpec::kFrequencyResponseFieldNumber,
      .params = &v1::FrequencyResponseParams::default_instance(),
      .make = MakeFrequencyResponse,
      .count_steps = FrequencyResponseSteps,
      .channel_param = "channel",
      .default_channels = {"out"},
      .metric_keys = {"response.dc_sensitivity", "response.delay_s", "response.bandwidth_3db_hz"},
      .metric_units = {"{U}/deg|{U}/(deg/s)|{U}/(deg/s^2)", "s", "Hz"},
      .grating_pitch_param = {},
      .needs_latitude_because = {},
  });
  t.push_back({
      .name = "shock_delay",
      .proto_type = v1::JOB_TYPE_SHOCK_DELAY,
      .spec_field = v1::JobSpec::kShockDelayFieldNumber,
      .params = &v1::ShockDelayParams::default_instance(),
      .make = MakeShockDelay,
      .count_steps = ShockDelaySteps,
      .channel_param = "channel",
      .default_channels = {"out"},
      .metric_keys = {"shock.sensitivity", "shock.delay_s", "shock.sensitivity_w{T_ms}ms",
                      "shock.delay_s_w{T_ms}ms"},
      .metric_units = {"{U}/(deg)|{U}/(deg/s)|{U}/(deg/s^2)", "s",
                       "{U}/(deg)|{U}/(deg/s)|{U}/(deg/s^2)", "s"},
      .grating_pitch_param = "grating_pitch_deg",
      .needs_latitude_because = {},
  });
  return t;
}

std::vector<StationKindInfo> BuildStationKinds() {
  return {
      {"rate_table", {"rate_scale_factor", "allan_variance"}},
      {"position_table", {"multiposition", "allan_variance", "rate_scale_factor"}},
      {"vibration_exciter", {"frequency_response"}},
      {"shock_table", {"shock_delay"}},
  };
}

std::string JoinOr(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) s += i + 1 == names.size() ? " or " : ", ";
    s += names[i];
  }
  return s;
}

std::string Upper(std::string_view s) {
  std::string u(s);
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u;
}

// Matches `key` from position `k` against `pattern` from position `p`.
bool Match(std::string_view pattern, std::size_t p, std::string_view key, std::size_t k) {
  while (p < pattern.size()) {
    if (pattern[p] != '{') {
      if (k >= key.size() || key[k] != pattern[p]) return false;
      ++p;
      ++k;
      continue;
    }
    const std::size_t close = pattern.find('}', p);
    if (close == std::string_view::npos) return false;
    const std::string_view inner = pattern.substr(p + 1, close - p - 1);
    const std::size_t rest = close + 1;
    if (inner == "ij") {
      const auto axis = [&](std::size_t i) {
        return i < key.size() && (key[i] == 'x' || key[i] == 'y' || key[i] == 'z');
      };
      return axis(k) && axis(k + 1) && Match(pattern, rest, key, k + 2);
    }
    if (inner == "T_ms") {  // a decimal number: digits, at most one '.', digits
      std::size_t e = k;
      bool digit = false, dot = false;
      for (; e < key.size(); ++e) {
        if (std::isdigit(static_cast<unsigned char>(key[e]))) {
          digit = true;
        } else if (key[e] == '.' && !dot) {
          dot = true;
        } else {
          break;
        }
      }
      // Any split point, since the text after the number may start with a digit.
      for (std::size_t end = e; end > k; --end) {
        if (digit && Match(pattern, rest, key, end)) return true;
      }
      return false;
    }
    std::size_t from = 0;  // "{a,b,c}": one of the alternatives
    while (from <= inner.size()) {
      std::size_t comma = inner.find(',', from);
      if (comma == std::string_view::npos) comma = inner.size();
      const std::string_view alt = inner.substr(from, comma - from);
      if (key.substr(k, alt.size()) == alt && Match(pattern, rest, key, k + alt.size())) {
        return true;
      }
      from = comma + 1;
    }
    return false;
  }
  return k == key.size();
}

}  // namespace

const std::vector<JobTypeInfo>& JobTypes() {
  static const std::vector<JobTypeInfo> types = BuildJobTypes();
  return types;
}

const std::vector<StationKindInfo>& StationKinds() {
  static const std::vector<StationKindInfo> kinds = BuildStationKinds();
  return kinds;
}

const JobTypeInfo* FindJobType(std::string_view name) {
  for (const JobTypeInfo& t : JobTypes()) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

const JobTypeInfo* FindJobType(v1::JobType type) {
  for (const JobTypeInfo& t : JobTypes()) {
    if (t.proto_type == type) return &t;
  }
  return nullptr;
}

const StationKindInfo* FindStationKind(std::string_view name) {
  for (const StationKindInfo& k : StationKinds()) {
    if (k.name == name) return &k;
  }
  return nullptr;
}

std::string JobTypeList(bool enum_names) {
  std::vector<std::string> names;
  for (const JobTypeInfo& t : JobTypes()) {
    names.push_back(enum_names ? "JOB_TYPE_" + Upper(t.name) : std::string(t.name));
  }
  return JoinOr(names);
}

std::string StationKindList() {
  std::vector<std::string> names;
  for (const StationKindInfo& k : StationKinds()) names.emplace_back(k.name);
  return JoinOr(names);
}

Result<std::unique_ptr<Procedure>> MakeProcedure(std::string_view type,
                                                 const nlohmann::json& params,
                                                 const StationContext& station) {
  const JobTypeInfo* t = FindJobType(type);
  if (!t) {
    std::vector<std::string_view> names;
    for (const JobTypeInfo& e : JobTypes()) names.push_back(e.name);
    return InvalidArgumentError(
        fmt::format("unknown job type '{}' (available: {})", type, fmt::join(names, ", ")));
  }
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<Procedure> p, t->make(params, station));
  GYROCAL_RETURN_IF_ERROR(CheckPlanLimits(t->name, p->steps(), station));
  return p;
}

bool MetricKeyMatches(std::string_view pattern, std::string_view key) {
  return Match(pattern, 0, key, 0);
}

bool IsMetricKeyOf(const JobTypeInfo& type, std::string_view key) {
  return std::any_of(type.metric_keys.begin(), type.metric_keys.end(),
                     [&](std::string_view p) { return MetricKeyMatches(p, key); });
}

std::vector<std::string> DutChannels(const JobTypeInfo& type, const nlohmann::json& params) {
  std::vector<std::string> out;
  const auto it = params.is_object() ? params.find(type.channel_param) : params.end();
  if (params.is_object() && it != params.end()) {
    if (it->is_string()) out.push_back(it->get<std::string>());
    if (it->is_array()) {
      for (const nlohmann::json& c : *it) {
        if (c.is_string()) out.push_back(c.get<std::string>());
      }
    }
    return out;
  }
  for (std::string_view c : type.default_channels) out.emplace_back(c);
  return out;
}

nlohmann::json ParamsMessageToJson(const google::protobuf::Message& params) {
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  std::string text;
  // Printing a well-formed message cannot fail; an empty object would hide a bug.
  const auto st = google::protobuf::util::MessageToJsonString(params, &text, o);
  GYROCAL_CHECK(st.ok(), "protobuf JSON printing of a params message failed");
  return nlohmann::json::parse(text);
}

namespace {

// The sizes of `m`'s set fields, at `where` ("job.<type>"), against the limits of
// CheckParamsLimits; a repeated field's elements are read only once its count is within them.
Status CheckSizes(const google::protobuf::Message& m, const std::string& where,
                  const JobLimits& limits) {
  const google::protobuf::Reflection* r = m.GetReflection();
  std::vector<const google::protobuf::FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const google::protobuf::FieldDescriptor* f : fields) {
    const std::string at = where + "." + f->name();
    const int n = f->is_repeated() ? r->FieldSize(m, f) : 1;
    if (f->is_repeated() && n > limits.max_steps_per_job) {
      return InvalidArgumentError(
          fmt::format("{}: {} entries, more than max_steps_per_job {} (no parameter list of a "
                      "job is longer than its plan)",
                      at, n, limits.max_steps_per_job));
    }
    const bool is_string = f->type() == google::protobuf::FieldDescriptor::TYPE_STRING;
    if (!is_string && f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) {
      continue;  // numbers have no size
    }
    for (int i = 0; i < n; ++i) {
      const std::string item = f->is_repeated() ? fmt::format("{}[{}]", at, i) : at;
      if (is_string) {
        std::string scratch;
        const std::string& v = f->is_repeated() ? r->GetRepeatedStringReference(m, f, i, &scratch)
                                                : r->GetStringReference(m, f, &scratch);
        if (v.size() > kMaxParamStringChars) {
          return InvalidArgumentError(
              fmt::format("{}: {} characters, more than the {} a string parameter may hold", item,
                          v.size(), kMaxParamStringChars));
        }
      } else {
        GYROCAL_RETURN_IF_ERROR(CheckSizes(
            f->is_repeated() ? r->GetRepeatedMessage(m, f, i) : r->GetMessage(m, f), item, limits));
      }
    }
  }
  return Status();
}

}  // namespace

Status CheckParamsLimits(const JobTypeInfo& type, const google::protobuf::Message& params,
                         const JobLimits& limits) {
  const std::string where = fmt::format("job.{}", type.name);
  const PlannedSteps n = type.count_steps(params);
  GYROCAL_RETURN_IF_ERROR(CheckStepCount(where, n.steps, n.how, limits));
  return CheckSizes(params, where, limits);
}

Result<SpecParams> ParamsFromSpec(const v1::JobSpec& spec, const JobLimits& limits) {
  const JobTypeInfo* t = FindJobType(spec.type());
  if (!t) {
    return InvalidArgumentError(fmt::format("job.type is required ({})", JobTypeList(true)));
  }
  const google::protobuf::FieldDescriptor* field =
      v1::JobSpec::descriptor()->FindFieldByNumber(t->spec_field);
  GYROCAL_CHECK(field != nullptr, "job-type registry: no JobSpec field for a type");
  const google::protobuf::Reflection* r = spec.GetReflection();
  if (spec.params_case() != v1::JobSpec::PARAMS_NOT_SET && !r->HasField(spec, field)) {
    return InvalidArgumentError(
        fmt::format("job.params: type {} takes job.{}", t->name, field->name()));
  }
  const google::protobuf::Message& params = r->GetMessage(spec, field);
  GYROCAL_RETURN_IF_ERROR(CheckParamsLimits(*t, params, limits));
  return SpecParams{t, ParamsMessageToJson(params)};
}

google::protobuf::Message* MutableSpecParams(const JobTypeInfo& type, v1::JobSpec* spec) {
  const google::protobuf::FieldDescriptor* field =
      v1::JobSpec::descriptor()->FindFieldByNumber(type.spec_field);
  GYROCAL_CHECK(field != nullptr, "job-type registry: no JobSpec field for a type");
  google::protobuf::Message* m = spec->GetReflection()->MutableMessage(spec, field);
  m->Clear();
  return m;
}

void SetSpecParamsFromJson(const JobTypeInfo& type, const std::string& params_json,
                           v1::JobSpec* spec) {
  google::protobuf::Message* m = MutableSpecParams(type, spec);
  google::protobuf::util::JsonParseOptions o;
  o.ignore_unknown_fields = true;
  if (!google::protobuf::util::JsonStringToMessage(params_json, m, o).ok()) m->Clear();
}

}  // namespace gyrocal::server
