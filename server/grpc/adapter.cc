// Shared helpers of the gRPC adapter (adapter.h).
#include "adapter.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>

namespace gyrocal::server::api {

grpc::Status ToGrpc(const Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(static_cast<int>(s.code())), s.message());
}

Result<std::string> Authorize(const State& st, const grpc::ServerContext* ctx,
                              std::initializer_list<std::string_view> roles) {
  const auto& md = ctx->client_metadata();
  auto it = md.find("authorization");
  if (it == md.end()) {
    return Status(StatusCode::kUnauthenticated, "missing metadata 'authorization: Bearer <token>'");
  }
  const std::string value(it->second.data(), it->second.size());
  constexpr std::string_view kBearer = "Bearer ";
  if (value.rfind(kBearer, 0) != 0) {
    return Status(StatusCode::kUnauthenticated, "authorization must be 'Bearer <token>'");
  }
  const std::string token = value.substr(kBearer.size());
  for (const ApiToken& t : st.options.tokens) {
    if (t.token != token) continue;
    for (std::string_view r : roles) {
      if (r == t.role) return t.user;
    }
    std::string need;
    for (std::string_view r : roles) need += (need.empty() ? "" : " or ") + std::string(r);
    return Status(StatusCode::kPermissionDenied,
                  fmt::format("user {} has role {}; this call needs {}", t.user, t.role, need));
  }
  return Status(StatusCode::kUnauthenticated, "unknown token");
}

storage::Context Ctx(State& st, const std::string& user, std::string reason) {
  return storage::Context{user, std::move(reason), st.clock.NowUs()};
}

Result<int> PageSize(std::int32_t page_size) {
  if (page_size < 0) return InvalidArgumentError("page_size must be >= 0 (0: 50, at most 500)");
  if (page_size == 0) return 50;
  return page_size > 500 ? 500 : page_size;
}

namespace {
std::uint64_t FilterHash(const std::string& filters) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : filters) h = (h ^ c) * 1099511628211ull;
  return h;
}
}  // namespace

std::string EncodePageToken(std::int64_t after_id, const std::string& filters) {
  return fmt::format("{:x}.{:x}", after_id, FilterHash(filters));
}

Result<std::int64_t> DecodePageToken(const std::string& token, const std::string& filters) {
  if (token.empty()) return std::int64_t{0};
  const std::size_t dot = token.find('.');
  std::int64_t after = 0;
  std::uint64_t hash = 0;
  const Status bad = InvalidArgumentError("page_token is not a token this call returned");
  if (dot == std::string::npos) return bad;
  auto a = std::from_chars(token.data(), token.data() + dot, after, 16);
  auto b = std::from_chars(token.data() + dot + 1, token.data() + token.size(), hash, 16);
  if (a.ec != std::errc() || a.ptr != token.data() + dot || b.ec != std::errc() ||
      b.ptr != token.data() + token.size() || after < 0) {
    return bad;
  }
  if (hash != FilterHash(filters)) {
    return InvalidArgumentError("page_token: the filters changed while paging");
  }
  return after;
}

Result<std::int64_t> ParseId(std::string_view field, const std::string& text) {
  std::int64_t id = 0;
  auto r = std::from_chars(text.data(), text.data() + text.size(), id);
  if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size() || id <= 0) {
    return InvalidArgumentError(
        fmt::format("{} must be a positive decimal id, got '{}'", field, text));
  }
  return id;
}

void SetTime(google::protobuf::Timestamp* t, storage::TimeUs us) {
  std::int64_t s = us / 1'000'000, rem = us % 1'000'000;
  if (rem < 0) {
    rem += 1'000'000;
    --s;
  }
  t->set_seconds(s);
  t->set_nanos(static_cast<std::int32_t>(rem * 1000));
}

storage::TimeUs FromTime(const google::protobuf::Timestamp& t) {
  return t.seconds() * 1'000'000 + t.nanos() / 1000;
}

Result<storage::DutModel> FindModel(State& st, const std::string& model_id) {
  if (model_id.empty()) return InvalidArgumentError("model_id is required");
  GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::DutModel> all, st.store.ListDutModels());
  for (storage::DutModel& m : all) {
    if (m.name == model_id) return std::move(m);
  }
  return NotFoundError(fmt::format("model_id {}: no such model", model_id));
}

Result<std::string> ModelName(State& st, std::int64_t id) {
  GYROCAL_ASSIGN_OR_RETURN(storage::DutModel m, st.store.GetDutModel(id));
  return m.name;
}

std::string JobTypeName(v1::JobType t) {
  const JobTypeInfo* info = FindJobType(t);
  return info ? std::string(info->name) : "";
}

v1::JobType JobTypeFromName(std::string_view n) {
  const JobTypeInfo* info = FindJobType(n);
  return info ? info->proto_type : v1::JOB_TYPE_UNSPECIFIED;
}

v1::Verdict ToProto(Verdict v) { return static_cast<v1::Verdict>(static_cast<int>(v)); }

void SpecLimitToProto(const storage::SpecLimit& l, v1::SpecLimit* out) {
  out->set_metric(l.metric);
  out->set_unit(l.unit);
  if (l.lower) out->set_lower(*l.lower);
  if (l.upper) out->set_upper(*l.upper);
  const bool guard = l.rule == storage::DecisionRule::kGuardBand;
  out->set_decision_rule(guard ? v1::DECISION_RULE_GUARD_BAND
                               : v1::DECISION_RULE_SIMPLE_ACCEPTANCE);
  out->set_guard_band_multiple(l.guard_band_multiple);
}

Status JobToProto(State& st, const storage::Job& j, v1::Job* out) {
  out->Clear();
  out->set_job_id(std::to_string(j.id));
  out->set_name("jobs/" + out->job_id());
  v1::JobSpec* spec = out->mutable_spec();
  spec->set_dut_id(std::to_string(j.dut_id));
  spec->set_priority(j.priority);
  if (const JobTypeInfo* type = FindJobType(j.job_type)) {
    spec->set_type(type->proto_type);
    SetSpecParamsFromJson(*type, j.parameters_json, spec);
  }
  out->set_state(static_cast<v1::JobState>(static_cast<int>(j.state)));
  out->set_station_id(j.station_id);
  out->set_attempts(j.attempts);
  out->set_submitted_by(j.submitted_by);
  out->set_plan_id(j.plan_id);
  out->set_message(j.message);
  if (j.state == storage::JobState::kQueued && j.message.empty()) {
    out->set_message(st.waiting.For(j, st.clock.NowUs()));
  }
  SetTime(out->mutable_create_time(), j.submitted_at_us);
  SetTime(out->mutable_update_time(), j.updated_at_us);
  v1::JobProgress* pr = out->mutable_progress();
  pr->set_eta_s(std::nan(""));
  if (st.engine && !storage::IsTerminal(j.state)) {
    if (auto p = st.engine->Progress(j.id)) {
      pr->set_step(p->step);
      pr->set_steps(p->steps);
      pr->set_activity(p->activity);
      pr->set_eta_s(p->eta_s);
      pr->set_attempt(p->attempt);
    }
  }
  if (j.state == storage::JobState::kCompleted) {
    GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::StoredResult> rs,
                             st.store.ListResultsForJob(j.id));
    if (!rs.empty()) {
      out->set_result_id(std::to_string(rs.back().id));
      out->set_verdict(ToProto(ResultVerdict(rs.back().r)));
    }
  }
  return Status();
}

}  // namespace gyrocal::server::api
