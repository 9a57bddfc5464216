// gyrocal models | duts | stations: the CatalogService verbs.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "cli/client_common.h"
#include "gyrocal/v1/catalog.grpc.pb.h"

namespace gyrocal::cli {

namespace {

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t p = s.find(sep, start);
    out.push_back(s.substr(start, p == std::string::npos ? std::string::npos : p - start));
    if (p == std::string::npos) return out;
    start = p + 1;
  }
}

Status ParseBound(const std::string& text, const std::string& limit, double* v) {
  char* end = nullptr;
  *v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(*v)) {
    return InvalidArgumentError("--limit '" + limit + "': '" + text + "' is not a number");
  }
  return Status();
}

// "guard_band", "SIMPLE_ACCEPTANCE", "DECISION_RULE_GUARD_BAND" → the enum.
Result<v1::DecisionRule> ParseDecisionRule(const std::string& text, const std::string& what) {
  std::string upper;
  for (char c : text) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  const std::string full = upper.rfind("DECISION_RULE_", 0) == 0 ? upper : "DECISION_RULE_" + upper;
  v1::DecisionRule r = v1::DECISION_RULE_UNSPECIFIED;
  if (!v1::DecisionRule_Parse(full, &r) || r == v1::DECISION_RULE_UNSPECIFIED) {
    return InvalidArgumentError(what +
                                ": the decision rule must be simple_acceptance or "
                                "guard_band, got '" +
                                text + "'");
  }
  return r;
}

// --limit METRIC:LOWER:UPPER[:UNIT[:RULE[:R]]] into a SpecLimit.
Status ParseLimit(const std::string& l, v1::SpecLimit* s) {
  const std::vector<std::string> f = Split(l, ':');
  if (f.size() < 3 || f.size() > 6 || f[0].empty()) {
    return InvalidArgumentError("--limit must be METRIC:LOWER:UPPER[:UNIT[:RULE[:R]]], got '" + l +
                                "'");
  }
  s->set_metric(f[0]);
  double v = 0;
  if (!f[1].empty()) {
    GYROCAL_RETURN_IF_ERROR(ParseBound(f[1], l, &v));
    s->set_lower(v);
  }
  if (!f[2].empty()) {
    GYROCAL_RETURN_IF_ERROR(ParseBound(f[2], l, &v));
    s->set_upper(v);
  }
  if (f.size() >= 4) s->set_unit(f[3]);
  if (f.size() >= 5) {
    GYROCAL_ASSIGN_OR_RETURN(const v1::DecisionRule r,
                             ParseDecisionRule(f[4], "--limit '" + l + "'"));
    s->set_decision_rule(r);
  }
  if (f.size() == 6) {
    GYROCAL_RETURN_IF_ERROR(ParseBound(f[5], l, &v));
    s->set_guard_band_multiple(v);
  }
  return Status();
}

// A model or limits file with short decision-rule names ("guard_band") made the enum's.
Result<std::string> NormalizeRules(const std::string& text, const std::string& what) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return text;  // FromJson says what is wrong
  if (!j.contains("spec_limits") || !j["spec_limits"].is_array()) return text;
  for (std::size_t i = 0; i < j["spec_limits"].size(); ++i) {
    nlohmann::json& l = j["spec_limits"][i];
    if (!l.is_object() || !l.contains("decision_rule") || !l["decision_rule"].is_string()) continue;
    GYROCAL_ASSIGN_OR_RETURN(const v1::DecisionRule r,
                             ParseDecisionRule(l["decision_rule"].get<std::string>(),
                                               what + ": spec_limits[" + std::to_string(i) + "]"));
    l["decision_rule"] = v1::DecisionRule_Name(r);
  }
  return j.dump();
}

Result<v1::DutModel> ModelFromFlags(const ModelsArgs& a) {
  v1::DutModel m;
  m.set_model_id(a.model_id);
  if (a.kind == "gyro" || a.kind == "single_axis_gyro") {
    m.set_kind(v1::DUT_KIND_SINGLE_AXIS_GYRO);
  } else if (a.kind == "imu") {
    m.set_kind(v1::DUT_KIND_IMU);
  } else if (a.kind == "angular_accelerometer") {
    m.set_kind(v1::DUT_KIND_ANGULAR_ACCELEROMETER);
  } else {
    return InvalidArgumentError("--kind must be gyro, imu or angular_accelerometer, got '" +
                                a.kind + "'");
  }
  m.set_manufacturer(a.manufacturer);
  m.set_display_name(a.display_name);
  for (const std::string& c : a.channels) {
    const std::vector<std::string> f = Split(c, ':');
    if (f.size() != 2 || f[0].empty()) {
      return InvalidArgumentError("--channel must be NAME:UNIT, got '" + c + "'");
    }
    v1::Channel* ch = m.add_channels();
    ch->set_name(f[0]);
    ch->set_unit(f[1]);
  }
  for (const std::string& l : a.limits) GYROCAL_RETURN_IF_ERROR(ParseLimit(l, m.add_spec_limits()));
  return m;
}

void PrintModel(const v1::DutModel& m) {
  std::printf("model_id: %s\nkind: %s\n", m.model_id().c_str(), DutKindShort(m.kind()).c_str());
  if (!m.manufacturer().empty()) std::printf("manufacturer: %s\n", m.manufacturer().c_str());
  if (!m.display_name().empty()) std::printf("display_name: %s\n", m.display_name().c_str());
  for (const v1::Channel& c : m.channels()) {
    std::printf("channel: %s%s\n", c.name().c_str(),
                c.unit().empty() ? "" : (" [" + c.unit() + "]").c_str());
  }
  for (const v1::SpecLimit& l : m.spec_limits()) {
    // The rule follows a guard-banded limit only: a simple one prints as it always did.
    const bool guard = l.decision_rule() == v1::DECISION_RULE_GUARD_BAND;
    std::printf("limit: %s %s%s%s%s%s\n", l.metric().c_str(), LimitText(l).c_str(),
                l.unit().empty() ? "" : " ", l.unit().c_str(), guard ? " " : "",
                guard ? RuleText(l).c_str() : "");
  }
  std::printf("created: %s\n", FormatTime(m.create_time()).c_str());
  if (m.has_limits_revision()) {
    const v1::SpecLimitRevision& r = m.limits_revision();
    std::printf("limits_revision: %lld (%s%s%s%s%s)\n", static_cast<long long>(r.revision()),
                FormatTime(r.create_time()).c_str(), r.actor().empty() ? "" : " by ",
                r.actor().c_str(), r.reason().empty() ? "" : ": ", r.reason().c_str());
  }
}

void PrintDut(const v1::Dut& d) {
  std::printf("dut_id: %s\nmodel_id: %s\nserial: %s\ncreated: %s\n", d.dut_id().c_str(),
              d.model_id().c_str(), d.serial().c_str(), FormatTime(d.create_time()).c_str());
}

std::string CertText(const v1::Station& s) {
  if (!s.has_reference()) return "-";
  return s.reference().certificate_number() + " due " + FormatDate(s.reference().due_on());
}

std::string Join(const google::protobuf::RepeatedPtrField<std::string>& v) {
  std::string out;
  for (const std::string& s : v) out += (out.empty() ? "" : ",") + s;
  return out.empty() ? "-" : out;
}

void PrintStation(const v1::Station& s) {
  std::printf("station_id: %s\nkind: %s\nendpoint: %s\ntopic: %s\njob_types: %s\n",
              s.station_id().c_str(), StationKindShort(s.kind()).c_str(),
              s.modbus_endpoint().c_str(), s.acquisition_topic().c_str(),
              Join(s.job_types()).c_str());
  if (s.has_reference()) {
    const v1::ReferenceStandard& r = s.reference();
    std::printf("certificate: %s\nissuer: %s\ncalibrated_on: %s\ndue_on: %s\nuncertainty: %s\n",
                r.certificate_number().c_str(), r.issuer().c_str(),
                FormatDate(r.calibrated_on()).c_str(), FormatDate(r.due_on()).c_str(),
                r.uncertainty().c_str());
  }
  std::printf("certified: %s\n",
              s.certified() ? "yes" : ("no (" + s.not_certified_reason() + ")").c_str());
  std::printf("busy: %s\n", s.busy() ? "yes" : "no");
  if (s.table_reachable()) {
    std::printf("table: %s (%s)\n", s.table_mode().c_str(),
                s.table_at_rest() ? "at rest" : "moving");
  } else {
    std::printf("table: not reachable\n");
  }
  if (!s.table_problem().empty()) std::printf("table_problem: %s\n", s.table_problem().c_str());
}

// The connection and a CatalogService stub on it.
struct Catalog {
  std::unique_ptr<Connection> conn;
  std::unique_ptr<v1::CatalogService::Stub> stub;
};
Result<Catalog> OpenCatalog(const ClientArgs& a) {
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<Connection> c, Connection::Open(a));
  Catalog out;
  out.stub = v1::CatalogService::NewStub(c->channel());
  out.conn = std::move(c);
  return out;
}

// One unary CatalogService call; the response printed as JSON (--json) or by `print`.
template <typename Request, typename Response>
int CallAndPrint(const ClientArgs& args,
                 grpc::Status (v1::CatalogService::Stub::*method)(grpc::ClientContext*,
                                                                  const Request&, Response*),
                 const Request& req, void (*print)(const Response&)) {
  Result<Catalog> cat = OpenCatalog(args);
  if (!cat.ok()) return ReportClientError(cat.status());
  Result<Response> resp = Call(*cat->conn, *cat->stub, method, req);
  if (!resp.ok()) return ReportClientError(resp.status());
  args.json ? PrintJson(*resp) : print(*resp);
  return kExitOk;
}

}  // namespace

int RunModelsList(const GlobalArgs&, const ModelsArgs& a) {
  Result<Catalog> cat = OpenCatalog(a.client);
  if (!cat.ok()) return ReportClientError(cat.status());
  v1::ListDutModelsRequest req;
  req.set_page_size(500);
  v1::ListDutModelsResponse all;
  Status s = ForEachPage(*cat->conn, *cat->stub, &v1::CatalogService::Stub::ListDutModels, req,
                         [&](const v1::ListDutModelsResponse& resp) {
                           for (const v1::DutModel& m : resp.models()) *all.add_models() = m;
                           return true;
                         });
  if (!s.ok()) return ReportClientError(s);
  if (a.client.json) {
    PrintJson(all);
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows;
  for (const v1::DutModel& m : all.models()) {
    rows.push_back({m.model_id(), DutKindShort(m.kind()), std::to_string(m.channels_size()),
                    std::to_string(m.spec_limits_size()), FormatTime(m.create_time())});
  }
  PrintTable({"model_id", "kind", "channels", "limits", "created"}, rows);
  return kExitOk;
}

int RunModelsGet(const GlobalArgs&, const ModelsArgs& a) {
  v1::GetDutModelRequest req;
  req.set_model_id(a.model_id);
  req.set_limits_revision(a.revision);
  return CallAndPrint(a.client, &v1::CatalogService::Stub::GetDutModel, req, PrintModel);
}

int RunModelsReviseLimits(const GlobalArgs&, const ModelsArgs& a) {
  v1::ReviseSpecLimitsRequest req;
  if (!a.file.empty()) {
    if (!a.limits.empty()) {
      return ReportClientError(InvalidArgumentError(
          "--file and --limit cannot be combined (put every limit in the file)"));
    }
    Result<std::string> text = TextOrFile("@" + a.file, "--file");
    if (text.ok()) text = NormalizeRules(*text, "--file " + a.file);
    if (!text.ok()) return ReportClientError(text.status());
    Status s = FromJson(*text, "--file " + a.file, &req);
    if (!s.ok()) return ReportClientError(s);
  } else if (a.limits.empty()) {
    return ReportClientError(InvalidArgumentError(
        "revise-limits needs --limit (repeatable) or --file (whose spec_limits may be [] to "
        "remove every limit)"));
  }
  for (const std::string& l : a.limits) {
    Status s = ParseLimit(l, req.add_spec_limits());
    if (!s.ok()) return ReportClientError(s);
  }
  req.set_model_id(a.model_id);
  if (!a.reason.empty()) req.set_reason(a.reason);
  if (req.reason().empty()) {
    return ReportClientError(InvalidArgumentError(
        "revise-limits needs --reason: a revision of the spec limits says why"));
  }
  if (a.base_revision != 0) req.set_base_revision(a.base_revision);
  return CallAndPrint(a.client, &v1::CatalogService::Stub::ReviseSpecLimits, req, PrintModel);
}

int RunModelsCreate(const GlobalArgs&, const ModelsArgs& a) {
  v1::CreateDutModelRequest req;
  if (!a.file.empty()) {
    if (!a.kind.empty() || !a.channels.empty() || !a.limits.empty() || !a.manufacturer.empty() ||
        !a.display_name.empty()) {
      return ReportClientError(InvalidArgumentError(
          "--file and --kind/--channel/--limit/--manufacturer/--display-name cannot be "
          "combined (put them in the file; --model-id may override its model_id)"));
    }
    Result<std::string> text = TextOrFile("@" + a.file, "--file");
    if (text.ok()) text = NormalizeRules(*text, "--file " + a.file);
    if (!text.ok()) return ReportClientError(text.status());
    Status s = FromJson(*text, "--file " + a.file, req.mutable_model());
    if (!s.ok()) return ReportClientError(s);
    if (!a.model_id.empty()) req.mutable_model()->set_model_id(a.model_id);
  } else {
    if (a.model_id.empty() || a.kind.empty()) {
      return ReportClientError(
          InvalidArgumentError("models create needs --file, or --model-id, --kind and --channel"));
    }
    Result<v1::DutModel> m = ModelFromFlags(a);
    if (!m.ok()) return ReportClientError(m.status());
    *req.mutable_model() = std::move(*m);
  }
  return CallAndPrint(a.client, &v1::CatalogService::Stub::CreateDutModel, req, PrintModel);
}

int RunDutsList(const GlobalArgs&, const DutsArgs& a) {
  Result<Catalog> cat = OpenCatalog(a.client);
  if (!cat.ok()) return ReportClientError(cat.status());
  v1::ListDutsRequest req;
  req.set_model_id(a.model_id);
  req.set_page_size(500);
  v1::ListDutsResponse all;
  Status s = ForEachPage(*cat->conn, *cat->stub, &v1::CatalogService::Stub::ListDuts, req,
                         [&](const v1::ListDutsResponse& resp) {
                           for (const v1::Dut& d : resp.duts()) *all.add_duts() = d;
                           return true;
                         });
  if (!s.ok()) return ReportClientError(s);
  if (a.client.json) {
    PrintJson(all);
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows;
  for (const v1::Dut& d : all.duts()) {
    rows.push_back({d.dut_id(), d.model_id(), d.serial(), FormatTime(d.create_time())});
  }
  PrintTable({"dut_id", "model_id", "serial", "created"}, rows);
  return kExitOk;
}

int RunDutsGet(const GlobalArgs&, const DutsArgs& a) {
  v1::GetDutRequest req;
  req.set_dut_id(a.dut_id);
  return CallAndPrint(a.client, &v1::CatalogService::Stub::GetDut, req, PrintDut);
}

int RunDutsCreate(const GlobalArgs&, const DutsArgs& a) {
  v1::CreateDutRequest req;
  req.set_model_id(a.model_id);
  req.set_serial(a.serial);
  return CallAndPrint(a.client, &v1::CatalogService::Stub::CreateDut, req, PrintDut);
}

int RunStationsList(const GlobalArgs&, const StationsArgs& a) {
  Result<Catalog> cat = OpenCatalog(a.client);
  if (!cat.ok()) return ReportClientError(cat.status());
  Result<v1::ListStationsResponse> listed = Call(
      *cat->conn, *cat->stub, &v1::CatalogService::Stub::ListStations, v1::ListStationsRequest());
  if (!listed.ok()) return ReportClientError(listed.status());
  const v1::ListStationsResponse& resp = *listed;
  if (a.client.json) {
    PrintJson(resp);
    return kExitOk;
  }
  std::vector<std::vector<std::string>> rows;
  for (const v1::Station& st : resp.stations()) {
    rows.push_back({st.station_id(), StationKindShort(st.kind()), st.modbus_endpoint(),
                    Join(st.job_types()), CertText(st),
                    st.certified() ? "yes" : "no: " + st.not_certified_reason(),
                    st.busy() ? "yes" : "no"});
  }
  PrintTable({"station_id", "kind", "endpoint", "job_types", "certificate", "certified", "busy"},
             rows);
  return kExitOk;
}

int RunStationsGet(const GlobalArgs&, const StationsArgs& a) {
  v1::GetStationRequest req;
  req.set_station_id(a.station_id);
  return CallAndPrint(a.client, &v1::CatalogService::Stub::GetStation, req, PrintStation);
}

int RunStationsAddCertificate(const GlobalArgs&, const StationsArgs& a) {
  v1::AddReferenceStandardRequest req;
  req.set_station_id(a.station_id);
  req.set_reason(a.reason);
  v1::ReferenceStandard* r = req.mutable_reference();
  r->set_certificate_number(a.number);
  r->set_issuer(a.issuer);
  r->set_uncertainty(a.uncertainty);
  Status s = ParseTime(a.calibrated_on, "--calibrated-on", r->mutable_calibrated_on());
  if (s.ok()) s = ParseTime(a.due_on, "--due-on", r->mutable_due_on());
  if (!s.ok()) return ReportClientError(s);
  return CallAndPrint(a.client, &v1::CatalogService::Stub::AddReferenceStandard, req, PrintStation);
}

}  // namespace gyrocal::cli
