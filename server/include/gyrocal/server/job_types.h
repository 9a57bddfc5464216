// The job-type registry: one entry per job type, read by everything that names, lists,
// converts, validates or runs a job type — the server config, the API adapters, the CLI,
// the job engine (docs/architecture.md "Job types"). A new type is a new entry here, its
// procedure file, its params message in api/gyrocal/v1/jobs.proto, its analysis JSON writer
// and its docs.
//
// Parameters: the params message of the type (jobs.proto) is their one definition. A
// procedure reads them as JSON, converted by protobuf's own JSON mapping with the proto
// field names; fields at their default (0, "", false, empty) are left out, so the procedure
// applies its documented default (docs/api.md "Jobs").
//
// Thread-safety: the tables are immutable after their first use; every function may be
// called from any thread.
#pragma once

#include <google/protobuf/message.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/server/job_limits.h"
#include "gyrocal/server/procedure.h"
#include "gyrocal/v1/jobs.pb.h"

namespace gyrocal::server {

// Builds a type's procedure from its JSON parameters, validated against the station
// (INVALID_ARGUMENT naming the field and the rule; FAILED_PRECONDITION when the station
// cannot run it, and why).
using ProcedureMaker = Result<std::unique_ptr<Procedure>> (*)(const nlohmann::json& params,
                                                              const StationContext& station);
// The steps a params message of the type plans, from its counts alone (job_limits.h).
using StepCounter = PlannedSteps (*)(const google::protobuf::Message& params);

struct JobTypeInfo {
  // The type's name in the store, the server config, the CLI and the analysis JSON; also
  // the name of its member of JobSpec's `params` oneof.
  std::string_view name;
  ::gyrocal::v1::JobType proto_type = ::gyrocal::v1::JOB_TYPE_UNSPECIFIED;
  int spec_field = 0;  // number of its member of JobSpec's `params` oneof
  // The params message (its default instance): the schema of the type's parameters.
  const google::protobuf::Message* params = nullptr;
  ProcedureMaker make = nullptr;
  // Counts the steps of its params message without expanding anything (`<Type>Steps` in the
  // procedure's file, beside `make`): admission's first check (CheckParamsLimits).
  StepCounter count_steps = nullptr;
  // The DUT channels the job analyses, as on the stream without "dut.": the parameter that
  // names them (a string "channel" or an array "channels") and the channels when it is
  // absent.
  std::string_view channel_param;
  std::vector<std::string_view> default_channels;
  // The metric keys its results carry, as docs/api.md "Metric keys" spells them: a key, or
  // a pattern in which "{x,y,z}" stands for one of the listed alternatives, "{ij}" for two
  // axis letters (x, y, z) and "{T_ms}" for a decimal number (MetricKeyMatches).
  std::vector<std::string_view> metric_keys;
  // The unit each metric key is reported in, aligned with metric_keys: alternatives
  // separated by "|", "{U}" standing for the unit of the analysed DUT channel (e.g.
  // "{U}/(deg/s)" for a scale factor of an "mV" channel: "mV/(deg/s)"). Spec limits are
  // checked against them (spec_limits.h).
  std::vector<std::string_view> metric_units;
  // Non-empty: the parameter that the station's configured grating_pitch_deg (its
  // reference encoder's angle per signal period, docs/server.md) sets at admission.
  std::string_view grating_pitch_param;
  // Non-empty when a station that runs this type needs [site] latitude_deg in the server
  // config: why (completes "... takes <name> jobs, whose ...").
  std::string_view needs_latitude_because;
};

// A kind of station in the server config ([[station]] kind) and the job types a station of
// that kind runs when its config lists none.
struct StationKindInfo {
  std::string_view name;
  std::vector<std::string_view> default_job_types;
};

// Every job type, in the order of their enum values.
const std::vector<JobTypeInfo>& JobTypes();
// Every station kind.
const std::vector<StationKindInfo>& StationKinds();

// The entry of a type by name or enum value; nullptr when there is none.
const JobTypeInfo* FindJobType(std::string_view name);
const JobTypeInfo* FindJobType(::gyrocal::v1::JobType type);
const StationKindInfo* FindStationKind(std::string_view name);

// "a, b, c or d" over the type names (prefix "JOB_TYPE_" and upper case when `enum_names`),
// or over the station kinds, for messages that list what is accepted.
std::string JobTypeList(bool enum_names = false);
std::string StationKindList();

// True when `key` is one of `pattern`'s keys (see JobTypeInfo::metric_keys).
bool MetricKeyMatches(std::string_view pattern, std::string_view key);
// True when `key` is a metric key of `type`.
bool IsMetricKeyOf(const JobTypeInfo& type, std::string_view key);

// The DUT channels a job of `type` analyses, from its procedure JSON parameters (the
// defaults when the parameter is absent; malformed values are the procedure's to refuse and
// are skipped here).
std::vector<std::string> DutChannels(const JobTypeInfo& type, const nlohmann::json& params);

// ---- Conversions between the params messages and the procedures' JSON ----

// The JSON parameters of a params message (protobuf's JSON mapping, proto field names,
// defaults left out).
nlohmann::json ParamsMessageToJson(const google::protobuf::Message& params);
// OK when a params message of `type` is within `limits` by its counts and sizes alone, so
// that it may be converted and its procedure built: the steps it plans (count_steps) are at
// most max_steps_per_job, no repeated field (at any depth) holds more entries than
// max_steps_per_job (no parameter list of a job is longer than its plan; a multi-position
// job's six channels), and no string holds more than kMaxParamStringChars characters.
// Otherwise INVALID_ARGUMENT "job.<type>[.<field>]: ..." naming the limit. Reads the counts
// of the message's set fields and, only once they are within the limits, its elements.
Status CheckParamsLimits(const JobTypeInfo& type, const google::protobuf::Message& params,
                         const JobLimits& limits);

// The type and JSON parameters of a JobSpec: INVALID_ARGUMENT when the type is unset or
// unknown ("job.type is required (...)"), another oneof member than the type's is set
// ("job.params: type X takes job.Y") or the params are beyond `limits` (CheckParamsLimits,
// checked before the conversion). An unset member is the type's params at their defaults.
struct SpecParams {
  const JobTypeInfo* type = nullptr;
  nlohmann::json params;
};
Result<SpecParams> ParamsFromSpec(const ::gyrocal::v1::JobSpec& spec, const JobLimits& limits);
// The type's member of spec's `params` oneof, set (and cleared) for writing.
google::protobuf::Message* MutableSpecParams(const JobTypeInfo& type, ::gyrocal::v1::JobSpec* spec);
// Sets spec's params member from stored JSON parameters. Keys the message does not have
// (a parameter an older server stored) are skipped; JSON the message cannot hold leaves the
// member at its defaults.
void SetSpecParamsFromJson(const JobTypeInfo& type, const std::string& params_json,
                           ::gyrocal::v1::JobSpec* spec);

}  // namespace gyrocal::server
