// Parsing of the `gyrocal serve` TOML config (serve_config.h), in the style of
// hardware/sim/lab_config.cc: typed readers that refuse unknown keys and name file:line.
#include "gyrocal/server/serve_config.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include "gyrocal/io/toml_reader.h"
#include "gyrocal/server/job_types.h"

namespace gyrocal::server {
namespace {

using Reader = io::TomlReader;

storage::TimeUs DayUs(int y, int m, int d) {
  std::tm t{};
  t.tm_year = y - 1900;
  t.tm_mon = m - 1;
  t.tm_mday = d;
  return static_cast<storage::TimeUs>(timegm(&t)) * 1'000'000;
}

// An ISO date: a TOML date (2027-01-15) or a string "2027-01-15".
Status ReadDate(Reader& r, std::string_view key, storage::TimeUs* out, bool required) {
  const toml::node* n = r.Node(key);
  if (!n) return required ? r.Missing(key) : Status();
  if (auto d = n->value<toml::date>()) {
    *out = DayUs(d->year, d->month, d->day);
    return Status();
  }
  int y = 0, m = 0, d = 0;
  char tail = 0;
  if (auto s = n->value_exact<std::string>();
      s && std::sscanf(s->c_str(), "%4d-%2d-%2d%c", &y, &m, &d, &tail) == 3 && m >= 1 && m <= 12 &&
      d >= 1 && d <= 31) {
    *out = DayUs(y, m, d);
    return Status();
  }
  return r.Bad(*n, key, "an ISO date (YYYY-MM-DD)");
}

Status ReadStation(const toml::table& t, std::string_view src, int i, ServeStation* s) {
  Reader r(t, src, fmt::format("station[{}]", i));
  GYROCAL_RETURN_IF_ERROR(r.String("id", &s->id));
  GYROCAL_RETURN_IF_ERROR(r.Require(!s->id.empty(), "id", "is required"));
  GYROCAL_RETURN_IF_ERROR(r.String("kind", &s->kind));
  GYROCAL_RETURN_IF_ERROR(
      r.Require(FindStationKind(s->kind) != nullptr, "kind", "must be " + StationKindList()));
  std::string modbus;
  GYROCAL_RETURN_IF_ERROR(r.String("modbus", &modbus));
  const std::size_t colon = modbus.rfind(':');
  int port = 0;
  const bool ok_ep = colon != std::string::npos && colon > 0 &&
                     std::sscanf(modbus.c_str() + colon + 1, "%d", &port) == 1 && port > 0 &&
                     port < 65536;
  GYROCAL_RETURN_IF_ERROR(r.Require(ok_ep, "modbus", "must be \"host:port\""));
  s->modbus_host = modbus.substr(0, colon);
  s->modbus_port = port;
  s->topic = "gyrocal_samples_" + s->id;
  GYROCAL_RETURN_IF_ERROR(r.String("topic", &s->topic));
  s->job_types = DefaultJobTypes(s->kind);
  GYROCAL_RETURN_IF_ERROR(r.Strings("job_types", &s->job_types));
  for (const std::string& type : s->job_types) {
    std::vector<std::string_view> names;
    for (const JobTypeInfo& t : JobTypes()) names.push_back(t.name);
    GYROCAL_RETURN_IF_ERROR(
        r.Require(FindJobType(type) != nullptr, "job_types",
                  fmt::format("has '{}', not a job type ({})", type, fmt::join(names, ", "))));
  }
  GYROCAL_RETURN_IF_ERROR(r.Number("grating_pitch_deg", &s->grating_pitch_deg));
  GYROCAL_RETURN_IF_ERROR(
      r.Require(s->grating_pitch_deg >= 0, "grating_pitch_deg", "must be >= 0"));
  if (const toml::table* c = r.Table("certificate")) {
    Reader cr(*c, src, fmt::format("station[{}].certificate", i));
    ServeCertificate cert;
    GYROCAL_RETURN_IF_ERROR(cr.String("number", &cert.number));
    GYROCAL_RETURN_IF_ERROR(cr.Require(!cert.number.empty(), "number", "is required"));
    GYROCAL_RETURN_IF_ERROR(cr.String("issuer", &cert.issuer));
    GYROCAL_RETURN_IF_ERROR(ReadDate(cr, "calibrated_on", &cert.calibrated_on_us, true));
    GYROCAL_RETURN_IF_ERROR(ReadDate(cr, "due_on", &cert.due_on_us, true));
    GYROCAL_RETURN_IF_ERROR(cr.Require(cert.due_on_us > cert.calibrated_on_us, "due_on",
                                       "must be after calibrated_on"));
    GYROCAL_RETURN_IF_ERROR(cr.Number("relative_uncertainty", &cert.relative_uncertainty));
    GYROCAL_RETURN_IF_ERROR(
        cr.Require(cert.relative_uncertainty >= 0, "relative_uncertainty", "must be >= 0"));
    GYROCAL_RETURN_IF_ERROR(cr.Finish());
    s->certificate = cert;
  }
  return r.Finish();
}

}  // namespace

std::vector<std::string> DefaultJobTypes(const std::string& kind) {
  const StationKindInfo* k = FindStationKind(kind);
  if (!k) return {};
  return {k->default_job_types.begin(), k->default_job_types.end()};
}

Result<ServeConfig> ParseServeConfig(const std::string& text, const std::string& src) {
  GYROCAL_ASSIGN_OR_RETURN(toml::table root, io::ParseToml(text, src));
  ServeConfig c;
  Reader top(root, src, "");
  if (const toml::table* s = top.Table("server")) {
    Reader r(*s, src, "server");
    GYROCAL_RETURN_IF_ERROR(r.String("address", &c.address));
    GYROCAL_RETURN_IF_ERROR(r.String("data_dir", &c.data_dir));
    GYROCAL_RETURN_IF_ERROR(r.String("tls_cert", &c.tls_cert_file));
    GYROCAL_RETURN_IF_ERROR(r.String("tls_key", &c.tls_key_file));
    GYROCAL_RETURN_IF_ERROR(r.Require(c.tls_cert_file.empty() == c.tls_key_file.empty(), "tls_cert",
                                      "tls_cert and tls_key go together"));
    GYROCAL_RETURN_IF_ERROR(r.Number("lease_s", &c.lease_s));
    GYROCAL_RETURN_IF_ERROR(
        r.Require(c.lease_s >= 1 && c.lease_s <= 3600, "lease_s", "must be in [1, 3600]"));
    GYROCAL_RETURN_IF_ERROR(r.Finish());
  }
  if (const toml::array* a = top.Array("token")) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::table* t = (*a)[i].as_table();
      if (!t) return InvalidArgumentError(fmt::format("{}: token[{}] must be a table", src, i));
      Reader r(*t, src, fmt::format("token[{}]", i));
      ApiToken tok;
      GYROCAL_RETURN_IF_ERROR(r.String("token", &tok.token));
      GYROCAL_RETURN_IF_ERROR(r.Require(tok.token.size() >= 8, "token", "needs 8+ characters"));
      GYROCAL_RETURN_IF_ERROR(r.String("user", &tok.user));
      GYROCAL_RETURN_IF_ERROR(r.Require(!tok.user.empty(), "user", "is required"));
      GYROCAL_RETURN_IF_ERROR(r.String("role", &tok.role));
      GYROCAL_RETURN_IF_ERROR(
          r.Require(tok.role == "operator" || tok.role == "qa" || tok.role == "admin", "role",
                    "must be operator, qa or admin"));
      for (const ApiToken& other : c.tokens) {
        GYROCAL_RETURN_IF_ERROR(r.Require(other.token != tok.token, "token",
                                          "is given twice (each token maps to one user "
                                          "and role)"));
      }
      GYROCAL_RETURN_IF_ERROR(r.Finish());
      c.tokens.push_back(tok);
    }
  }
  if (const toml::table* t = top.Table("retry")) {
    Reader r(*t, src, "retry");
    std::int64_t n = c.retry.max_attempts_per_step;
    double init = 1, max = 60;
    GYROCAL_RETURN_IF_ERROR(r.Integer("max_attempts", &n));
    GYROCAL_RETURN_IF_ERROR(r.Require(n >= 1 && n <= 100, "max_attempts", "must be 1..100"));
    GYROCAL_RETURN_IF_ERROR(r.Number("initial_backoff_s", &init));
    GYROCAL_RETURN_IF_ERROR(r.Require(init >= 0, "initial_backoff_s", "must be >= 0"));
    GYROCAL_RETURN_IF_ERROR(r.Number("max_backoff_s", &max));
    GYROCAL_RETURN_IF_ERROR(
        r.Require(max >= init, "max_backoff_s", "must be >= initial_backoff_s"));
    GYROCAL_RETURN_IF_ERROR(r.Finish());
    c.retry.max_attempts_per_step = static_cast<int>(n);
    c.retry.initial_backoff = std::chrono::microseconds(static_cast<std::int64_t>(init * 1e6));
    c.retry.max_backoff = std::chrono::microseconds(static_cast<std::int64_t>(max * 1e6));
  }
  if (const toml::table* t = top.Table("limits")) {
    Reader r(*t, src, "limits");
    JobLimits& l = c.limits;
    GYROCAL_RETURN_IF_ERROR(r.Integer("max_steps_per_job", &l.max_steps_per_job));
    GYROCAL_RETURN_IF_ERROR(
        r.Require(l.max_steps_per_job >= 1, "max_steps_per_job", "must be >= 1"));
    GYROCAL_RETURN_IF_ERROR(r.Number("max_job_duration_s", &l.max_job_duration_s));
    GYROCAL_RETURN_IF_ERROR(
        r.Require(l.max_job_duration_s > 0, "max_job_duration_s", "must be > 0"));
    GYROCAL_RETURN_IF_ERROR(r.Integer("max_record_samples", &l.max_record_samples));
    GYROCAL_RETURN_IF_ERROR(
        r.Require(l.max_record_samples >= 1, "max_record_samples", "must be >= 1"));
    GYROCAL_RETURN_IF_ERROR(r.Finish());
  }
  bool latitude_given = false;
  if (const toml::table* t = top.Table("site")) {
    Reader r(*t, src, "site");
    latitude_given = t->contains("latitude_deg");
    GYROCAL_RETURN_IF_ERROR(r.Number("latitude_deg", &c.latitude_deg));
    GYROCAL_RETURN_IF_ERROR(r.Require(c.latitude_deg >= -90 && c.latitude_deg <= 90, "latitude_deg",
                                      "must be in [-90, 90]"));
    GYROCAL_RETURN_IF_ERROR(r.Number("height_m", &c.height_m));
    GYROCAL_RETURN_IF_ERROR(r.Number("heading_deg", &c.heading_deg));
    GYROCAL_RETURN_IF_ERROR(r.Number("gravity_mps2", &c.gravity_mps2));
    for (const auto& [key, v] : {std::pair{"latitude_uncertainty_deg", &c.latitude_uncertainty_deg},
                                 {"heading_uncertainty_deg", &c.heading_uncertainty_deg}}) {
      if (!t->contains(key)) continue;  // not stated: the method's default (NaN)
      GYROCAL_RETURN_IF_ERROR(r.Number(key, v));
      GYROCAL_RETURN_IF_ERROR(r.Require(std::isfinite(*v) && *v >= 0, key, "must be >= 0"));
    }
    GYROCAL_RETURN_IF_ERROR(r.Finish());
  }
  if (const toml::array* a = top.Array("station")) {
    std::set<std::string> ids;
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::table* t = (*a)[i].as_table();
      if (!t) return InvalidArgumentError(fmt::format("{}: station[{}] must be a table", src, i));
      ServeStation s;
      GYROCAL_RETURN_IF_ERROR(ReadStation(*t, src, static_cast<int>(i), &s));
      if (!ids.insert(s.id).second) {
        return InvalidArgumentError(
            fmt::format("{}: station[{}].id {} is used twice", src, i, s.id));
      }
      c.stations.push_back(std::move(s));
    }
  }
  // Multi-position references Earth rate, whose components follow the latitude: a silent
  // default of 0 (the equator) would be a wrong reference, not a missing one.
  for (const ServeStation& st : c.stations) {
    if (latitude_given) break;
    for (const std::string& type : st.job_types) {
      const JobTypeInfo* t = FindJobType(type);
      if (!t || t->needs_latitude_because.empty()) continue;
      return InvalidArgumentError(
          fmt::format("{}: site.latitude_deg is required: station '{}' takes {} jobs, whose {}",
                      src, st.id, t->name, t->needs_latitude_because));
    }
  }
  GYROCAL_RETURN_IF_ERROR(top.Finish());
  return c;
}

namespace {

Result<std::string> ReadText(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) return InvalidArgumentError(fmt::format("{} {}: cannot read the file", what, path));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

Result<ServeConfig> LoadServeConfig(const std::string& path) {
  GYROCAL_ASSIGN_OR_RETURN(std::string text, ReadText(path, "--config"));
  GYROCAL_ASSIGN_OR_RETURN(ServeConfig c, ParseServeConfig(text, path));
  if (!c.tls_cert_file.empty()) {
    const std::filesystem::path dir = std::filesystem::path(path).parent_path();
    for (auto [file, pem, key] : {std::tuple{&c.tls_cert_file, &c.tls_cert_pem, "tls_cert"},
                                  std::tuple{&c.tls_key_file, &c.tls_key_pem, "tls_key"}}) {
      if (std::filesystem::path(*file).is_relative()) *file = (dir / *file).string();
      GYROCAL_ASSIGN_OR_RETURN(*pem, ReadText(*file, fmt::format("{}: server.{}", path, key)));
    }
  }
  return c;
}

}  // namespace gyrocal::server
