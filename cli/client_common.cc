// Channel, contexts, errors, JSON, names, times and tables for the client verbs.
#include "cli/client_common.h"

#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/time_util.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <random>
#include <sstream>

#include "gyrocal/server/job_types.h"
#include "gyrocal/server/verdicts.h"
#include "gyrocal/v1/jobs.grpc.pb.h"

namespace gyrocal::cli {

namespace {

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// The enum value name without `prefix`, lower-cased ("" for *_UNSPECIFIED).
template <class E>
std::string ShortName(const google::protobuf::EnumDescriptor* d, E v, std::string_view prefix) {
  const google::protobuf::EnumValueDescriptor* e = d->FindValueByNumber(static_cast<int>(v));
  if (e == nullptr) return std::to_string(static_cast<int>(v));
  std::string n = e->name();
  if (n.rfind(prefix, 0) == 0) n = n.substr(prefix.size());
  return n == "UNSPECIFIED" ? "" : Lower(n);
}

}  // namespace

Result<std::unique_ptr<Connection>> Connection::Open(const ClientArgs& a) {
  auto c = std::unique_ptr<Connection>(new Connection());
  c->address_ = !a.server.empty() ? a.server : Env("GYROCAL_SERVER");
  if (c->address_.empty()) c->address_ = "127.0.0.1:50051";
  c->token_ = !a.token.empty() ? a.token : Env("GYROCAL_TOKEN");
  if (!(a.timeout_s > 0) || !std::isfinite(a.timeout_s)) {
    return InvalidArgumentError("--timeout must be a positive number of seconds");
  }
  c->timeout_s_ = a.timeout_s;
  const std::string ca = !a.ca_cert.empty() ? a.ca_cert : Env("GYROCAL_CA_CERT");
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (ca.empty()) {
    creds = grpc::InsecureChannelCredentials();
  } else {
    std::ifstream in(ca, std::ios::binary);
    std::stringstream pem;
    pem << in.rdbuf();
    if (!in || pem.str().empty()) {
      return InvalidArgumentError("--ca-cert: cannot read '" + ca + "'");
    }
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = pem.str();
    creds = grpc::SslCredentials(o);
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(4 << 20);
  c->channel_ = grpc::CreateCustomChannel(c->address_, creds, args);
  return c;
}

std::unique_ptr<grpc::ClientContext> Connection::NewContext(bool deadline) const {
  auto ctx = std::make_unique<grpc::ClientContext>();
  if (!token_.empty()) ctx->AddMetadata("authorization", "Bearer " + token_);
  if (deadline) {
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::microseconds(static_cast<std::int64_t>(timeout_s_ * 1e6)));
  }
  return ctx;
}

Status Connection::Check(const grpc::Status& s) const {
  if (s.ok()) return Status();
  std::string msg = std::string(GrpcCodeName(s.error_code())) + ": ";
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
    msg += "cannot reach the server at " + address_;
    if (!s.error_message().empty()) msg += " (" + s.error_message() + ")";
  } else {
    msg += s.error_message();
  }
  return Status(static_cast<StatusCode>(s.error_code()), msg);
}

int ReportClientError(const Status& s) {
  std::string msg = s.message();
  for (char& ch : msg) {
    if (ch == '\n' || ch == '\r') ch = ' ';
  }
  std::fprintf(stderr, "gyrocal: error: %s\n", msg.c_str());
  switch (s.code()) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kNotFound:
    case StatusCode::kAlreadyExists:
    case StatusCode::kPermissionDenied:
    case StatusCode::kUnauthenticated:
    case StatusCode::kFailedPrecondition:
    case StatusCode::kOutOfRange:
      return kExitBadInput;
    default:
      return kExitFailure;
  }
}

std::string_view GrpcCodeName(grpc::StatusCode code) {
  static constexpr std::string_view kNames[] = {"OK",
                                                "CANCELLED",
                                                "UNKNOWN",
                                                "INVALID_ARGUMENT",
                                                "DEADLINE_EXCEEDED",
                                                "NOT_FOUND",
                                                "ALREADY_EXISTS",
                                                "PERMISSION_DENIED",
                                                "RESOURCE_EXHAUSTED",
                                                "FAILED_PRECONDITION",
                                                "ABORTED",
                                                "OUT_OF_RANGE",
                                                "UNIMPLEMENTED",
                                                "INTERNAL",
                                                "UNAVAILABLE",
                                                "DATA_LOSS",
                                                "UNAUTHENTICATED"};
  const int i = static_cast<int>(code);
  return i >= 0 && i < 17 ? kNames[i] : "UNKNOWN";
}

std::string ToJson(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  std::string out;
  // Printing a well-formed message cannot fail; an empty object would hide a bug.
  const auto st = google::protobuf::util::MessageToJsonString(m, &out, o);
  GYROCAL_CHECK(st.ok(), "protobuf JSON printing failed");
  return out;
}

void PrintJson(const google::protobuf::Message& m) { std::printf("%s\n", ToJson(m).c_str()); }

Status FromJson(const std::string& json, const std::string& what, google::protobuf::Message* m) {
  google::protobuf::util::JsonParseOptions o;
  const auto st = google::protobuf::util::JsonStringToMessage(json, m, o);
  if (st.ok()) return Status();
  return InvalidArgumentError(what + ": not a " + m->GetDescriptor()->full_name() +
                              " in protobuf JSON: " + st.ToString());
}

Result<std::string> TextOrFile(const std::string& arg, const std::string& what) {
  if (arg.empty() || arg[0] != '@') return arg;
  std::ifstream in(arg.substr(1), std::ios::binary);
  if (!in) return InvalidArgumentError(what + ": cannot read '" + arg.substr(1) + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string JobTypeShort(v1::JobType t) {
  // The registry's name; a type this client does not know (a newer server's) by its enum.
  if (const server::JobTypeInfo* info = server::FindJobType(t)) return std::string(info->name);
  return ShortName(v1::JobType_descriptor(), t, "JOB_TYPE_");
}

Result<v1::JobType> ParseJobType(const std::string& name) {
  const std::string full = name.rfind("JOB_TYPE_", 0) == 0 ? name : "JOB_TYPE_" + Upper(name);
  for (const server::JobTypeInfo& t : server::JobTypes()) {
    if (full == v1::JobType_Name(t.proto_type)) return t.proto_type;
  }
  return InvalidArgumentError("job type must be " + server::JobTypeList() + ", got '" + name + "'");
}

std::string JobStateShort(v1::JobState s) {
  return Upper(ShortName(v1::JobState_descriptor(), s, "JOB_STATE_"));
}

Result<v1::JobState> ParseJobState(const std::string& name) {
  v1::JobState s;
  if (!v1::JobState_Parse("JOB_STATE_" + Upper(name), &s) || s == v1::JOB_STATE_UNSPECIFIED) {
    return InvalidArgumentError(
        "--state must be queued, running, analyzing, completed, failed, cancelled or "
        "interrupted, got '" +
        name + "'");
  }
  return s;
}

bool IsFinal(v1::JobState s) {
  return s == v1::JOB_STATE_COMPLETED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}

std::string VerdictShort(v1::Verdict v) {
  const std::string n = Upper(ShortName(v1::Verdict_descriptor(), v, "VERDICT_"));
  return n.empty() ? "-" : n;
}

std::string DutKindShort(v1::DutKind k) {
  if (k == v1::DUT_KIND_SINGLE_AXIS_GYRO) return "gyro";
  return ShortName(v1::DutKind_descriptor(), k, "DUT_KIND_");
}

std::string StationKindShort(v1::StationKind k) {
  return ShortName(v1::StationKind_descriptor(), k, "STATION_KIND_");
}

std::string FormatTime(const google::protobuf::Timestamp& t) {
  if (t.seconds() == 0 && t.nanos() == 0) return "";
  const std::time_t s = static_cast<std::time_t>(t.seconds());
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string FormatDate(const google::protobuf::Timestamp& t) {
  const std::string s = FormatTime(t);
  return s.substr(0, std::min<std::size_t>(s.size(), 10));
}

Status ParseTime(const std::string& text, const std::string& flag, google::protobuf::Timestamp* t) {
  std::tm tm{};
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, s = 0;
  char tail = 0;
  const bool date_only =
      text.size() == 10 && std::sscanf(text.c_str(), "%4d-%2d-%2d%c", &y, &mo, &d, &tail) == 3;
  const bool full = !date_only && text.size() == 20 &&
                    std::sscanf(text.c_str(), "%4d-%2d-%2dT%2d:%2d:%2dZ%c", &y, &mo, &d, &h, &mi,
                                &s, &tail) == 6 &&
                    text.back() == 'Z';
  if ((!date_only && !full) || mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 ||
      s > 60) {
    return InvalidArgumentError(flag + " must be YYYY-MM-DD or YYYY-MM-DDTHH:MM:SSZ (UTC), got '" +
                                text + "'");
  }
  tm.tm_year = y - 1900;
  tm.tm_mon = mo - 1;
  tm.tm_mday = d;
  tm.tm_hour = h;
  tm.tm_min = mi;
  tm.tm_sec = s;
  t->set_seconds(static_cast<std::int64_t>(timegm(&tm)));
  t->set_nanos(0);
  return Status();
}

std::string Num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string Short(double v) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string LimitText(const v1::SpecLimit& l) {
  std::string out = "[";
  out += l.has_lower() ? Short(l.lower()) : "-inf";
  out += ", ";
  out += l.has_upper() ? Short(l.upper()) : "inf";
  out += ']';
  return out;
}

std::string RuleText(const v1::SpecLimit& l) {
  if (l.decision_rule() != v1::DECISION_RULE_GUARD_BAND) return "simple_acceptance";
  // The server returns the multiple it applies; 0 is the API's "1" for a request.
  return "guard_band r=" + Short(l.guard_band_multiple() == 0 ? 1 : l.guard_band_multiple());
}

void PrintTable(const std::vector<std::string>& header,
                const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::size_t> w(header.size());
  for (std::size_t i = 0; i < header.size(); ++i) w[i] = header[i].size();
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < r.size() && i < w.size(); ++i) w[i] = std::max(w[i], r[i].size());
  }
  auto line = [&](const std::vector<std::string>& r) {
    std::string out;
    for (std::size_t i = 0; i < w.size(); ++i) {
      const std::string cell = i < r.size() ? r[i] : "";
      out += cell;
      if (i + 1 < w.size()) out += std::string(w[i] - cell.size() + 2, ' ');
    }
    while (!out.empty() && out.back() == ' ') out.pop_back();
    std::printf("%s\n", out.c_str());
  };
  line(header);
  for (const auto& r : rows) line(r);
}

std::string NewUuid() {
  std::random_device rd;
  std::mt19937_64 gen((static_cast<std::uint64_t>(rd()) << 32) ^ rd());
  std::uint64_t hi = gen(), lo = gen();
  hi = (hi & ~0xF000ULL) | 0x4000ULL;                         // version 4
  lo = (lo & 0x3FFFFFFFFFFFFFFFULL) | 0x8000000000000000ULL;  // variant 10
  char buf[40];
  std::snprintf(buf, sizeof buf, "%08llx-%04llx-%04llx-%04llx-%012llx",
                static_cast<unsigned long long>(hi >> 32),
                static_cast<unsigned long long>((hi >> 16) & 0xFFFF),
                static_cast<unsigned long long>(hi & 0xFFFF),
                static_cast<unsigned long long>(lo >> 48),
                static_cast<unsigned long long>(lo & 0xFFFFFFFFFFFFULL));
  return buf;
}

Result<std::vector<v1::Job>> ListPlanJobs(const Connection& c, const std::string& plan_id) {
  auto stub = v1::JobService::NewStub(c.channel());
  std::vector<v1::Job> jobs;
  v1::ListJobsRequest req;
  req.set_plan_id(plan_id);
  req.set_page_size(500);
  GYROCAL_RETURN_IF_ERROR(ForEachPage(c, *stub, &v1::JobService::Stub::ListJobs, req,
                                      [&](const v1::ListJobsResponse& resp) {
                                        for (const v1::Job& j : resp.jobs()) jobs.push_back(j);
                                        return true;
                                      }));
  if (jobs.empty()) return NotFoundError("NOT_FOUND: no jobs with plan_id '" + plan_id + "'");
  return jobs;
}

Result<v1::Plan> FetchPlan(const Connection& c, const std::string& plan_id) {
  auto stub = v1::JobService::NewStub(c.channel());
  v1::GetPlanRequest req;
  req.set_plan_id(plan_id);
  v1::Plan plan;
  auto ctx = c.NewContext();
  const grpc::Status s = stub->GetPlan(ctx.get(), req, &plan);
  if (s.error_code() != grpc::StatusCode::UNIMPLEMENTED) {
    GYROCAL_RETURN_IF_ERROR(c.Check(s));
    return plan;
  }
  // An older server: the plan verdict from the plan's jobs, by the server's own rules
  // (server::SummarizePlan, the one place they are written), without what only the results
  // say (the limits a job left unchecked).
  GYROCAL_ASSIGN_OR_RETURN(std::vector<v1::Job> jobs, ListPlanJobs(c, plan_id));
  plan.set_plan_id(plan_id);
  plan.set_dut_id(jobs.front().spec().dut_id());
  std::vector<server::PlanJob> summary;
  for (const v1::Job& j : jobs) {
    *plan.add_jobs() = j;
    summary.push_back({"job " + j.job_id() + " (" + JobTypeShort(j.spec().type()) + ")",
                       static_cast<storage::JobState>(static_cast<int>(j.state())),
                       static_cast<server::Verdict>(static_cast<int>(j.verdict())),
                       j.message(),
                       {}});
  }
  const server::PlanVerdict v = server::SummarizePlan(summary);
  plan.set_done(v.done);
  plan.set_jobs_completed(v.jobs_completed);
  plan.set_jobs_failed(v.jobs_failed);
  plan.set_verdict(static_cast<v1::Verdict>(static_cast<int>(v.verdict)));
  plan.set_message(v.message);
  return plan;
}

}  // namespace gyrocal::cli
