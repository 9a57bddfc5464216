// CatalogService: DUT models, DUTs, stations and their reference standards.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>

#include "adapter.h"
#include "gyrocal/server/noise_models.h"
#include "gyrocal/server/spec_limits.h"
#include "gyrocal/v1/catalog.grpc.pb.h"

namespace gyrocal::server::api {
namespace {

using grpc::ServerContext;

constexpr std::string_view kDutKinds[] = {"", "single_axis_gyro", "imu", "angular_accelerometer"};

Status CheckModelId(const std::string& id) {
  const bool ok = !id.empty() && id.size() <= 64 && std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
  if (ok) return Status();
  return InvalidArgumentError(
      fmt::format("model.model_id must match [a-z0-9_-]{{1,64}}, got '{}'", id));
}

// The spec limits of a request (`where`: "model.spec_limits" or "spec_limits"), each checked
// against what the job types report for these channel units (CheckSpecLimit): the same
// checks for a new model and for a revision of its limits.
Result<std::vector<storage::SpecLimit>> SpecLimitsFromProto(
    const google::protobuf::RepeatedPtrField<v1::SpecLimit>& in,
    const std::vector<storage::DutChannel>& channels, std::string_view where) {
  std::vector<std::string> units;
  for (const storage::DutChannel& c : channels) units.push_back(c.unit);
  std::vector<storage::SpecLimit> out;
  for (int i = 0; i < in.size(); ++i) {
    const v1::SpecLimit& l = in[i];
    const std::string at = fmt::format("{}[{}]", where, i);
    if (l.metric().empty()) return InvalidArgumentError(at + ".metric is required");
    if (l.has_lower() && l.has_upper() && l.lower() > l.upper()) {
      return InvalidArgumentError(at + ": lower must be <= upper");
    }
    storage::SpecLimit s{l.metric(), l.unit(), std::nullopt, std::nullopt};
    if (l.has_lower()) s.lower = l.lower();
    if (l.has_upper()) s.upper = l.upper();
    switch (l.decision_rule()) {
      case v1::DECISION_RULE_UNSPECIFIED:
      case v1::DECISION_RULE_SIMPLE_ACCEPTANCE:
        s.rule = storage::DecisionRule::kSimpleAcceptance;
        break;
      case v1::DECISION_RULE_GUARD_BAND:
        s.rule = storage::DecisionRule::kGuardBand;
        break;
      default:
        return InvalidArgumentError(
            fmt::format("{}.decision_rule: {} is not a decision rule", at, int(l.decision_rule())));
    }
    s.guard_band_multiple = l.guard_band_multiple();
    GYROCAL_ASSIGN_OR_RETURN(s, CheckSpecLimit(std::move(s), units, at));
    out.push_back(std::move(s));
  }
  return out;
}

// The model with the limits of `rev` (one of its revisions) and the revision's record.
void ModelToProto(const storage::DutModel& m, const storage::SpecLimitRevision& rev,
                  v1::DutModel* out) {
  out->set_model_id(m.name);
  out->set_name("models/" + m.name);
  for (int k = 1; k < 4; ++k) {
    if (kDutKinds[k] == m.kind) out->set_kind(static_cast<v1::DutKind>(k));
  }
  out->set_manufacturer(m.manufacturer);
  out->set_display_name(m.display_name);
  for (const storage::DutChannel& c : m.channel_list) {
    v1::Channel* ch = out->add_channels();
    ch->set_name(c.name);
    ch->set_unit(c.unit);
  }
  // A model stored before its channels had names (schema migration 3) has the count only.
  if (m.channel_list.empty()) {
    for (int i = 0; i < m.channels; ++i) out->add_channels()->set_name(fmt::format("ch{}", i));
  }
  for (const storage::SpecLimit& l : rev.spec_limits) SpecLimitToProto(l, out->add_spec_limits());
  for (const storage::ChannelNoise& n : m.noise_model) {
    v1::ChannelNoise* c = out->mutable_noise_model()->add_channels();
    c->set_channel(n.channel);
    auto term = [](double v, const std::string& unit, v1::NoiseTerm* t) {
      t->set_value(v);
      t->set_unit(unit);
    };
    term(n.white, n.white_unit, c->mutable_white());
    term(n.bias_instability, n.bias_instability_unit, c->mutable_bias_instability());
    c->set_correlation_time_s(n.correlation_time_s);
    term(n.rate_random_walk, n.rate_random_walk_unit, c->mutable_rate_random_walk());
  }
  SetTime(out->mutable_create_time(), m.created_at_us);
  v1::SpecLimitRevision* r = out->mutable_limits_revision();
  r->set_revision(rev.revision);
  SetTime(r->mutable_create_time(), rev.created_at_us);
  r->set_actor(rev.actor);
  r->set_reason(rev.reason);
}

// The model with revision `revision` of its limits (0: the current one).
Status ModelRevisionToProto(State& st, const storage::DutModel& m, std::int64_t revision,
                            v1::DutModel* out) {
  GYROCAL_ASSIGN_OR_RETURN(const storage::SpecLimitRevision rev,
                           st.store.GetSpecLimitRevision(m.id, revision));
  ModelToProto(m, rev, out);
  return Status();
}

Status DutToProto(State& st, const storage::Dut& d, v1::Dut* out) {
  out->set_dut_id(std::to_string(d.id));
  out->set_name("duts/" + out->dut_id());
  GYROCAL_ASSIGN_OR_RETURN(std::string model, ModelName(st, d.model_id));
  out->set_model_id(model);
  out->set_serial(d.serial);
  SetTime(out->mutable_create_time(), d.created_at_us);
  return Status();
}

void RefToProto(const storage::ReferenceStandard& r, v1::ReferenceStandard* out) {
  out->set_certificate_number(r.certificate_number);
  out->set_issuer(r.issuer);
  SetTime(out->mutable_calibrated_on(), r.calibrated_on_us);
  SetTime(out->mutable_due_on(), r.due_on_us);
  const nlohmann::json u = nlohmann::json::parse(r.uncertainty_json, nullptr, false);
  if (u.is_object() && u.contains("statement") && u.at("statement").is_string()) {
    out->set_uncertainty(u.at("statement").get<std::string>());
  } else {
    out->set_uncertainty(r.uncertainty_json);
  }
}

Status StationToProto(State& st, const storage::Station& s, v1::Station* out) {
  out->set_station_id(s.id);
  out->set_name("stations/" + s.id);
  // The registry's kind names are the enum's, without the prefix (job_types_test.cc).
  if (FindStationKind(s.kind) != nullptr) {
    std::string name = "STATION_KIND_";
    for (char c : s.kind) name += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    v1::StationKind kind = v1::STATION_KIND_UNSPECIFIED;
    if (v1::StationKind_Parse(name, &kind)) out->set_kind(kind);
  }
  out->set_modbus_endpoint(s.endpoint);
  const nlohmann::json caps = nlohmann::json::parse(s.capabilities_json, nullptr, false);
  out->set_acquisition_topic(caps.is_object() ? caps.value("acquisition_topic", "") : "");
  for (const std::string& t : s.job_types) out->add_job_types(t);
  const storage::TimeUs now = st.clock.NowUs();
  if (auto cur = st.store.CurrentReference(s.id, now); cur.ok()) {
    RefToProto(*cur, out->mutable_reference());
  } else {
    GYROCAL_ASSIGN_OR_RETURN(auto refs, st.store.ListReferenceStandards(s.id));
    if (!refs.empty()) RefToProto(refs.front(), out->mutable_reference());
  }
  if (st.engine) {
    if (std::optional<StationState> live = st.engine->GetStationState(s.id)) {
      out->set_table_reachable(live->reachable);
      out->set_table_problem(live->problem);
      if (live->status) {
        out->set_table_mode(std::string(hardware::TableModeName(live->status->mode)));
        out->set_table_at_rest(hardware::IsRestMode(live->status->mode));
      }
    }
  }
  GYROCAL_ASSIGN_OR_RETURN(auto ready, st.store.Readiness(now));
  for (const storage::StationReadiness& r : ready) {
    if (r.station_id != s.id) continue;
    out->set_certified(r.certified);
    out->set_busy(!r.free);
    out->set_not_certified_reason(r.not_certified_reason);
  }
  return Status();
}

class Catalog final : public v1::CatalogService::Service {
 public:
  explicit Catalog(State& st) : st_(st) {}

  grpc::Status CreateDutModel(ServerContext* c, const v1::CreateDutModelRequest* req,
                              v1::DutModel* out) override {
    return Guard([&]() -> Status {
      GYROCAL_ASSIGN_OR_RETURN(std::string user, Authorize(st_, c, {"admin"}));
      const v1::DutModel& m = req->model();
      GYROCAL_RETURN_IF_ERROR(CheckModelId(m.model_id()));
      if (m.kind() <= v1::DUT_KIND_UNSPECIFIED || m.kind() > v1::DUT_KIND_ANGULAR_ACCELEROMETER) {
        return InvalidArgumentError("model.kind is required");
      }
      if (m.channels_size() < 1) return InvalidArgumentError("model.channels: at least one");
      storage::DutModel row;
      row.name = m.model_id();
      row.kind = std::string(kDutKinds[m.kind()]);
      row.manufacturer = m.manufacturer();
      row.display_name = m.display_name();
      for (int i = 0; i < m.channels_size(); ++i) {
        const v1::Channel& ch = m.channels(i);
        if (ch.name().empty()) {
          return InvalidArgumentError(fmt::format("model.channels[{}].name is required", i));
        }
        if (ch.unit().empty()) {
          return InvalidArgumentError(fmt::format("model.channels[{}].unit is required", i));
        }
        row.channel_list.push_back({ch.name(), ch.unit()});
      }
      row.channels = m.channels_size();
      GYROCAL_ASSIGN_OR_RETURN(
          row.spec_limits,
          SpecLimitsFromProto(m.spec_limits(), row.channel_list, "model.spec_limits"));
      std::vector<storage::ChannelNoise> noise;
      for (const v1::ChannelNoise& c : m.noise_model().channels()) {
        noise.push_back({c.channel(), c.white().value(), c.white().unit(),
                         c.bias_instability().value(), c.bias_instability().unit(),
                         c.correlation_time_s(), c.rate_random_walk().value(),
                         c.rate_random_walk().unit()});
      }
      GYROCAL_ASSIGN_OR_RETURN(row.noise_model, CheckNoiseModel(std::move(noise), row.channel_list,
                                                                "model.noise_model.channels"));
      GYROCAL_ASSIGN_OR_RETURN(storage::DutModel saved,
                               st_.store.CreateDutModel(row, Ctx(st_, user, "CreateDutModel")));
      return ModelRevisionToProto(st_, saved, saved.limits_revision, out);
    });
  }

  grpc::Status GetDutModel(ServerContext* c, const v1::GetDutModelRequest* req,
                           v1::DutModel* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa", "admin"}).status());
      if (req->limits_revision() < 0) {
        return InvalidArgumentError("limits_revision must be >= 0 (0: the current limits)");
      }
      GYROCAL_ASSIGN_OR_RETURN(storage::DutModel m, FindModel(st_, req->model_id()));
      return ModelRevisionToProto(st_, m, req->limits_revision(), out);
    });
  }

  // A new revision of the model's limits, checked as CreateDutModel checks them (against the
  // model's channels), audited with the token's user and the request's reason.
  grpc::Status ReviseSpecLimits(ServerContext* c, const v1::ReviseSpecLimitsRequest* req,
                                v1::DutModel* out) override {
    return Guard([&]() -> Status {
      GYROCAL_ASSIGN_OR_RETURN(std::string user, Authorize(st_, c, {"admin"}));
      if (req->reason().empty()) {
        return InvalidArgumentError("reason is required: a revision of the spec limits says why");
      }
      if (req->base_revision() < 0) {
        return InvalidArgumentError("base_revision must be >= 0 (0: whatever is current)");
      }
      GYROCAL_ASSIGN_OR_RETURN(storage::DutModel m, FindModel(st_, req->model_id()));
      GYROCAL_ASSIGN_OR_RETURN(
          std::vector<storage::SpecLimit> limits,
          SpecLimitsFromProto(req->spec_limits(), m.channel_list, "spec_limits"));
      GYROCAL_ASSIGN_OR_RETURN(storage::DutModel saved,
                               st_.store.ReviseSpecLimits(m.id, limits, req->base_revision(),
                                                          Ctx(st_, user, req->reason())));
      return ModelRevisionToProto(st_, saved, saved.limits_revision, out);
    });
  }

  grpc::Status ListDutModels(ServerContext* c, const v1::ListDutModelsRequest* req,
                             v1::ListDutModelsResponse* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa", "admin"}).status());
      GYROCAL_ASSIGN_OR_RETURN(int size, PageSize(req->page_size()));
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t after, DecodePageToken(req->page_token(), "models"));
      GYROCAL_ASSIGN_OR_RETURN(auto all, st_.store.ListDutModels());
      std::sort(all.begin(), all.end(), [](auto& a, auto& b) { return a.id < b.id; });
      for (const storage::DutModel& m : all) {
        if (m.id <= after) continue;
        if (out->models_size() == size) {
          out->set_next_page_token(EncodePageToken(after, "models"));
          break;
        }
        GYROCAL_RETURN_IF_ERROR(ModelRevisionToProto(st_, m, m.limits_revision, out->add_models()));
        after = m.id;
      }
      return Status();
    });
  }

  grpc::Status CreateDut(ServerContext* c, const v1::CreateDutRequest* req, v1::Dut* out) override {
    return Guard([&]() -> Status {
      GYROCAL_ASSIGN_OR_RETURN(std::string user, Authorize(st_, c, {"operator", "admin"}));
      if (req->serial().empty() || req->serial().size() > 128) {
        return InvalidArgumentError("serial is required (1 to 128 characters)");
      }
      GYROCAL_ASSIGN_OR_RETURN(storage::DutModel m, FindModel(st_, req->model_id()));
      GYROCAL_ASSIGN_OR_RETURN(
          storage::Dut d, st_.store.CreateDut(m.id, req->serial(), Ctx(st_, user, "CreateDut")));
      return DutToProto(st_, d, out);
    });
  }

  grpc::Status GetDut(ServerContext* c, const v1::GetDutRequest* req, v1::Dut* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa", "admin"}).status());
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t id, ParseId("dut_id", req->dut_id()));
      GYROCAL_ASSIGN_OR_RETURN(storage::Dut d, st_.store.GetDut(id));
      return DutToProto(st_, d, out);
    });
  }

  // The store has no DUT listing: ids are dense and increasing, so a page probes GetDut
  // from the token's id on until NOT_FOUND.
  grpc::Status ListDuts(ServerContext* c, const v1::ListDutsRequest* req,
                        v1::ListDutsResponse* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa", "admin"}).status());
      GYROCAL_ASSIGN_OR_RETURN(int size, PageSize(req->page_size()));
      const std::string filters = "duts|" + req->model_id();
      GYROCAL_ASSIGN_OR_RETURN(std::int64_t after, DecodePageToken(req->page_token(), filters));
      std::int64_t model = 0;
      if (!req->model_id().empty()) {
        GYROCAL_ASSIGN_OR_RETURN(storage::DutModel m, FindModel(st_, req->model_id()));
        model = m.id;
      }
      storage::DutFilter f;
      f.model_id = model;
      f.after_id = after;
      f.limit = size + 1;  // one more than the page: is there a next page?
      GYROCAL_ASSIGN_OR_RETURN(std::vector<storage::Dut> duts, st_.store.ListDuts(f));
      for (std::size_t i = 0; i < duts.size() && out->duts_size() < size; ++i) {
        GYROCAL_RETURN_IF_ERROR(DutToProto(st_, duts[i], out->add_duts()));
      }
      if (static_cast<int>(duts.size()) > size) {
        out->set_next_page_token(EncodePageToken(duts[size - 1].id, filters));
      }
      return Status();
    });
  }

  grpc::Status GetStation(ServerContext* c, const v1::GetStationRequest* req,
                          v1::Station* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa", "admin"}).status());
      if (req->station_id().empty()) return InvalidArgumentError("station_id is required");
      GYROCAL_ASSIGN_OR_RETURN(storage::Station s, st_.store.GetStation(req->station_id()));
      return StationToProto(st_, s, out);
    });
  }

  grpc::Status ListStations(ServerContext* c, const v1::ListStationsRequest*,
                            v1::ListStationsResponse* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa", "admin"}).status());
      GYROCAL_ASSIGN_OR_RETURN(auto all, st_.store.ListStations());
      for (const storage::Station& s : all) {
        GYROCAL_RETURN_IF_ERROR(StationToProto(st_, s, out->add_stations()));
      }
      return Status();
    });
  }

  grpc::Status AddReferenceStandard(ServerContext* c, const v1::AddReferenceStandardRequest* req,
                                    v1::Station* out) override {
    return Guard([&]() -> Status {
      GYROCAL_ASSIGN_OR_RETURN(std::string user, Authorize(st_, c, {"admin"}));
      if (req->station_id().empty()) return InvalidArgumentError("station_id is required");
      const v1::ReferenceStandard& r = req->reference();
      if (r.certificate_number().empty()) {
        return InvalidArgumentError("reference.certificate_number is required");
      }
      if (!r.has_calibrated_on() || !r.has_due_on()) {
        return InvalidArgumentError("reference.calibrated_on and reference.due_on are required");
      }
      if (FromTime(r.due_on()) <= FromTime(r.calibrated_on())) {
        return InvalidArgumentError("reference.due_on must be after reference.calibrated_on");
      }
      storage::ReferenceStandard row;
      row.station_id = req->station_id();
      row.certificate_number = r.certificate_number();
      row.issuer = r.issuer();
      row.calibrated_on_us = FromTime(r.calibrated_on());
      row.due_on_us = FromTime(r.due_on());
      row.uncertainty_json = nlohmann::json{{"statement", r.uncertainty()}}.dump();
      GYROCAL_RETURN_IF_ERROR(
          st_.store.AddReferenceStandard(row, Ctx(st_, user, req->reason())).status());
      GYROCAL_ASSIGN_OR_RETURN(storage::Station s, st_.store.GetStation(req->station_id()));
      return StationToProto(st_, s, out);
    });
  }

 private:
  State& st_;
};

}  // namespace

std::unique_ptr<grpc::Service> MakeCatalogService(State& st) {
  return std::make_unique<Catalog>(st);
}

}  // namespace gyrocal::server::api
