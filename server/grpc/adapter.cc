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
  switch (t) {
    case v1::JOB_TYPE_MULTIPOSITION:
      return "multiposition";
    case v1::JOB_TYPE_RATE_SCALE_FACTOR:
      return "rate_scale_factor";
    case v1::JOB_TYPE_ALLAN_VARIANCE:
      return "allan_variance";
    case v1::JOB_TYPE_FREQUENCY_RESPONSE:
      return "frequency_response";
    case v1::JOB_TYPE_SHOCK_DELAY:
      return "shock_delay";
    default:
      return "";
  }
}

v1::JobType JobTypeFromName(std::string_view n) {
  for (int t = 1; t <= 5; ++t) {
    if (JobTypeName(static_cast<v1::JobType>(t)) == n) return static_cast<v1::JobType>(t);
  }
  return v1::JOB_TYPE_UNSPECIFIED;
}

Result<nlohmann::json> ParamsToJson(const v1::JobSpec& spec) {
  nlohmann::json j = nlohmann::json::object();
  const v1::JobType t = spec.type();
  const auto want = [&](v1::JobSpec::ParamsCase c, const char* field) -> Status {
    if (spec.params_case() == c || spec.params_case() == v1::JobSpec::PARAMS_NOT_SET) {
      return Status();
    }
    return InvalidArgumentError(
        fmt::format("job.params: type {} takes job.{}", JobTypeName(t), field));
  };
  switch (t) {
    case v1::JOB_TYPE_MULTIPOSITION: {
      GYROCAL_RETURN_IF_ERROR(want(v1::JobSpec::kMultiposition, "multiposition"));
      const auto& p = spec.multiposition();
      if (p.positions() != 0) j["positions"] = p.positions();
      if (p.dwell_s() != 0) j["dwell_s"] = p.dwell_s();
      if (p.settle_s() != 0) j["settle_s"] = p.settle_s();
      break;
    }
    case v1::JOB_TYPE_RATE_SCALE_FACTOR: {
      GYROCAL_RETURN_IF_ERROR(want(v1::JobSpec::kRateScaleFactor, "rate_scale_factor"));
      const auto& p = spec.rate_scale_factor();
      j["rates_dps"] = std::vector<double>(p.rates_dps().begin(), p.rates_dps().end());
      if (p.min_revolutions() != 0) j["min_revolutions"] = p.min_revolutions();
      if (p.polynomial()) j["polynomial"] = true;
      if (!p.channel().empty()) j["channel"] = p.channel();
      break;
    }
    case v1::JOB_TYPE_ALLAN_VARIANCE: {
      GYROCAL_RETURN_IF_ERROR(want(v1::JobSpec::kAllanVariance, "allan_variance"));
      const auto& p = spec.allan_variance();
      if (p.sample_rate_hz() != 0) j["sample_rate_hz"] = p.sample_rate_hz();
      if (p.duration_s() != 0) j["duration_s"] = p.duration_s();
      if (!p.taus().empty()) j["taus"] = p.taus();
      if (!p.channel().empty()) j["channel"] = p.channel();
      break;
    }
    case v1::JOB_TYPE_FREQUENCY_RESPONSE: {
      GYROCAL_RETURN_IF_ERROR(want(v1::JobSpec::kFrequencyResponse, "frequency_response"));
      const auto& p = spec.frequency_response();
      j["points"] = nlohmann::json::array();
      for (const auto& pt : p.points()) {
        j["points"].push_back(
            {{"frequency_hz", pt.frequency_hz()}, {"amplitude_deg", pt.amplitude_deg()}});
      }
      if (p.periods() != 0) j["periods"] = p.periods();
      if (!p.channel().empty()) j["channel"] = p.channel();
      break;
    }
    case v1::JOB_TYPE_SHOCK_DELAY: {
      GYROCAL_RETURN_IF_ERROR(want(v1::JobSpec::kShockDelay, "shock_delay"));
      const auto& p = spec.shock_delay();
      j["pulses"] = nlohmann::json::array();
      for (const auto& pt : p.pulses()) {
        j["pulses"].push_back({{"width_s", pt.width_s()}, {"peak_dps2", pt.peak_dps2()}});
      }
      if (p.repeats() != 0) j["repeats"] = p.repeats();
      if (!p.channel().empty()) j["channel"] = p.channel();
      break;
    }
    default:
      return InvalidArgumentError(
          "job.type is required (JOB_TYPE_MULTIPOSITION, JOB_TYPE_RATE_SCALE_FACTOR, "
          "JOB_TYPE_ALLAN_VARIANCE, JOB_TYPE_FREQUENCY_RESPONSE or JOB_TYPE_SHOCK_DELAY)");
  }
  return j;
}

void JsonToParams(const std::string& type, const std::string& params_json, v1::JobSpec* spec) {
  const nlohmann::json p = nlohmann::json::parse(params_json, nullptr, false);
  if (!p.is_object()) return;
  const auto num = [&](const nlohmann::json& o, const char* k) {
    return o.contains(k) && o.at(k).is_number() ? o.at(k).get<double>() : 0.0;
  };
  if (type == "multiposition") {
    auto* m = spec->mutable_multiposition();
    m->set_positions(static_cast<int>(num(p, "positions")));
    m->set_dwell_s(num(p, "dwell_s"));
    m->set_settle_s(num(p, "settle_s"));
  } else if (type == "rate_scale_factor") {
    auto* m = spec->mutable_rate_scale_factor();
    if (p.contains("rates_dps") && p.at("rates_dps").is_array()) {
      for (const auto& v : p.at("rates_dps")) {
        if (v.is_number()) m->add_rates_dps(v.get<double>());
      }
    }
    m->set_min_revolutions(static_cast<int>(num(p, "min_revolutions")));
    m->set_polynomial(p.value("polynomial", false));
    m->set_channel(p.value("channel", std::string()));
  } else if (type == "allan_variance") {
    auto* m = spec->mutable_allan_variance();
    m->set_duration_s(num(p, "duration_s"));
    m->set_sample_rate_hz(num(p, "sample_rate_hz"));
    m->set_taus(p.value("taus", std::string()));
    m->set_channel(p.value("channel", std::string()));
  } else if (type == "frequency_response") {
    auto* m = spec->mutable_frequency_response();
    if (p.contains("points") && p.at("points").is_array()) {
      for (const auto& e : p.at("points")) {
        auto* pt = m->add_points();
        pt->set_frequency_hz(num(e, "frequency_hz"));
        pt->set_amplitude_deg(num(e, "amplitude_deg"));
      }
    }
    m->set_periods(num(p, "periods"));
    m->set_channel(p.value("channel", std::string()));
  } else if (type == "shock_delay") {
    auto* m = spec->mutable_shock_delay();
    if (p.contains("pulses") && p.at("pulses").is_array()) {
      for (const auto& e : p.at("pulses")) {
        auto* pt = m->add_pulses();
        pt->set_width_s(num(e, "width_s"));
        pt->set_peak_dps2(num(e, "peak_dps2"));
      }
    }
    m->set_repeats(static_cast<int>(num(p, "repeats")));
    m->set_channel(p.value("channel", std::string()));
  }
}

namespace {

// Why a queued job is not running yet (its DUT is busy, or no station can take it now), for
// an operator; empty when a store read fails (the message is informative only).
// The snapshot of State (refreshed when older than State::kStationSnapshotUs); null when a
// store read fails.
std::shared_ptr<const State::StationSnapshot> Snapshot(State& st) {
  const std::int64_t now = st.clock.NowUs();
  {
    std::lock_guard l(st.snapshot_mu);
    if (st.snapshot && now - st.snapshot->read_at_us <= State::kStationSnapshotUs &&
        now >= st.snapshot->read_at_us) {
      return st.snapshot;
    }
  }
  auto fresh = std::make_shared<State::StationSnapshot>();
  fresh->read_at_us = now;
  for (storage::JobState s : {storage::JobState::kRunning, storage::JobState::kAnalyzing,
                              storage::JobState::kInterrupted}) {
    storage::JobFilter f;
    f.state = s;
    f.limit = 1000;  // at most one per station each
    Result<std::vector<storage::Job>> jobs = st.store.ListJobs(f);
    if (!jobs.ok()) return nullptr;
    fresh->active.insert(fresh->active.end(), jobs->begin(), jobs->end());
  }
  Result<std::vector<storage::Station>> stations = st.store.ListStations();
  Result<std::vector<storage::StationReadiness>> ready = st.store.Readiness(now);
  if (!stations.ok() || !ready.ok()) return nullptr;
  fresh->stations = *std::move(stations);
  fresh->ready = *std::move(ready);
  std::lock_guard l(st.snapshot_mu);
  st.snapshot = fresh;
  return fresh;
}

// Why a queued job is not running yet (its DUT is busy, or no station can take it now), for
// an operator; empty when a store read fails (the message is informative only).
std::string WaitingReason(State& st, const storage::Job& j) {
  std::shared_ptr<const State::StationSnapshot> snap = Snapshot(st);
  if (!snap) return "";
  for (const storage::Job& b : snap->active) {
    if (b.dut_id != j.dut_id || b.id == j.id) continue;
    return fmt::format("waiting for its DUT: job {} ({}) is {} on station {}", b.id, b.job_type,
                       storage::JobStateName(b.state), b.station_id);
  }
  const std::vector<storage::StationReadiness>* ready = &snap->ready;
  std::vector<std::string> why;
  for (const storage::Station& s : snap->stations) {
    if (std::find(s.job_types.begin(), s.job_types.end(), j.job_type) == s.job_types.end()) {
      continue;
    }
    if (!j.station_id.empty() && s.id != j.station_id) continue;  // resumes on its station
    auto r = std::find_if(ready->begin(), ready->end(),
                          [&](const storage::StationReadiness& x) { return x.station_id == s.id; });
    if (r == ready->end()) continue;
    if (r->free && r->certified) return fmt::format("next: station {} is free", s.id);
    why.push_back(fmt::format("{} {}", s.id, r->reason));
  }
  if (why.empty()) return "waiting: no station runs " + j.job_type + " jobs";
  return fmt::format("waiting for a station: {}", fmt::join(why, "; "));
}

}  // namespace

v1::Verdict ResultVerdict(const storage::NewResult& r) {
  if (r.verdicts.empty()) return v1::VERDICT_NOT_EVALUATED;
  return r.pass ? v1::VERDICT_PASS : v1::VERDICT_FAIL;
}

Status JobToProto(State& st, const storage::Job& j, v1::Job* out) {
  out->Clear();
  out->set_job_id(std::to_string(j.id));
  out->set_name("jobs/" + out->job_id());
  v1::JobSpec* spec = out->mutable_spec();
  spec->set_type(JobTypeFromName(j.job_type));
  spec->set_dut_id(std::to_string(j.dut_id));
  spec->set_priority(j.priority);
  JsonToParams(j.job_type, j.parameters_json, spec);
  out->set_state(static_cast<v1::JobState>(static_cast<int>(j.state)));
  out->set_station_id(j.station_id);
  out->set_attempts(j.attempts);
  out->set_submitted_by(j.submitted_by);
  out->set_plan_id(j.plan_id);
  out->set_message(j.message);
  if (j.state == storage::JobState::kQueued && j.message.empty()) {
    out->set_message(WaitingReason(st, j));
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
      out->set_verdict(ResultVerdict(rs.back().r));
    }
  }
  return Status();
}

}  // namespace gyrocal::server::api
