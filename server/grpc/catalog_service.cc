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

void ModelToProto(const storage::DutModel& m, v1::DutModel* out) {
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
  for (const storage::SpecLimit& l : m.spec_limits) {
    v1::SpecLimit* s = out->add_spec_limits();
    s->set_metric(l.metric);
    s->set_unit(l.unit);
    if (l.lower) s->set_lower(*l.lower);
    if (l.upper) s->set_upper(*l.upper);
  }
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
      for (int i = 0; i < m.spec_limits_size(); ++i) {
        const v1::SpecLimit& l = m.spec_limits(i);
        if (l.metric().empty()) {
          return InvalidArgumentError(fmt::format("model.spec_limits[{}].metric is required", i));
        }
        if (l.has_lower() && l.has_upper() && l.lower() > l.upper()) {
          return InvalidArgumentError(
              fmt::format("model.spec_limits[{}]: lower must be <= upper", i));
        }
        storage::SpecLimit s{l.metric(), l.unit(), std::nullopt, std::nullopt};
        if (l.has_lower()) s.lower = l.lower();
        if (l.has_upper()) s.upper = l.upper();
        std::vector<std::string> units;
        for (const storage::DutChannel& c : row.channel_list) units.push_back(c.unit);
        GYROCAL_ASSIGN_OR_RETURN(
            s, CheckSpecLimit(std::move(s), units, fmt::format("model.spec_limits[{}]", i)));
        row.spec_limits.push_back(s);
      }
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
      ModelToProto(saved, out);
      return Status();
    });
  }

  grpc::Status GetDutModel(ServerContext* c, const v1::GetDutModelRequest* req,
                           v1::DutModel* out) override {
    return Guard([&]() -> Status {
      GYROCAL_RETURN_IF_ERROR(Authorize(st_, c, {"operator", "qa", "admin"}).status());
      GYROCAL_ASSIGN_OR_RETURN(storage::DutModel m, FindModel(st_, req->model_id()));
      ModelToProto(m, out);
      return Status();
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
        ModelToProto(m, out->add_models());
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
