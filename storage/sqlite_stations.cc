// SqliteStore: stations, their reference standards and their readiness.
#include <nlohmann/json.hpp>

#include "gyrocal/common/utc_time.h"
#include "sqlite_store_impl.h"

namespace gyrocal::storage::internal {

using nlohmann::json;

namespace {
constexpr const char* kRefColumns =
    "SELECT id, station_id, certificate_number, issuer, calibrated_on_us, due_on_us, "
    "uncertainty_json, created_at_us FROM reference_standards ";

ReferenceStandard ReadRef(const Stmt& q) {
  return {q.Int(0), q.Text(1), q.Text(2), q.Text(3), q.Int(4), q.Int(5), q.Text(6), q.Int(7)};
}

bool IsJson(const std::string& text, bool object_only) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  return !j.is_discarded() && (!object_only || j.is_object());
}
}  // namespace

namespace {

Status CheckStation(const Station& st) {
  if (st.id.empty()) return InvalidArgumentError("station.id: must not be empty");
  if (st.kind.empty()) return InvalidArgumentError("station.kind: must not be empty");
  if (!IsJson(st.capabilities_json, true)) {
    return InvalidArgumentError("station.capabilities_json: must be a JSON object");
  }
  for (const std::string& t : st.job_types) {
    if (t.empty()) return InvalidArgumentError("station.job_types: empty job type");
  }
  return Status::Ok();
}

json StationJson(const Station& st) {
  return json{{"kind", st.kind},
              {"endpoint", st.endpoint},
              {"job_types", st.job_types},
              {"capabilities", json::parse(st.capabilities_json)}};
}

}  // namespace

Result<Station> SqliteStore::UpdateStation(const Station& st, const Context& ctx) {
  GYROCAL_RETURN_IF_ERROR(CheckStation(st));
  return Write([&]() -> Result<Station> {
    GYROCAL_ASSIGN_OR_RETURN(Station before, LoadStation(st.id));
    {
      GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id FROM jobs WHERE station_id = ? AND "
                                                    "state IN ('running', 'analyzing') LIMIT 1"));
      q->Bind(1, st.id);
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (row) {
        return FailedPreconditionError("station '" + st.id + "' is busy with job " +
                                       std::to_string(q->Int(0)) + ": update it when idle");
      }
    }
    GYROCAL_ASSIGN_OR_RETURN(auto up, db_->Prepare("UPDATE stations SET kind = ?, endpoint = ?, "
                                                   "capabilities_json = ? WHERE id = ?"));
    GYROCAL_RETURN_IF_ERROR(up->Bind(1, st.kind)
                                .Bind(2, st.endpoint)
                                .Bind(3, st.capabilities_json)
                                .Bind(4, st.id)
                                .Run());
    GYROCAL_ASSIGN_OR_RETURN(auto del,
                             db_->Prepare("DELETE FROM station_job_types WHERE station_id = ?"));
    GYROCAL_RETURN_IF_ERROR(del->Bind(1, st.id).Run());
    for (const std::string& t : st.job_types) {
      GYROCAL_ASSIGN_OR_RETURN(auto ti, db_->Prepare("INSERT OR IGNORE INTO station_job_types("
                                                     "station_id, job_type) VALUES (?,?)"));
      GYROCAL_RETURN_IF_ERROR(ti->Bind(1, st.id).Bind(2, t).Run());
    }
    GYROCAL_RETURN_IF_ERROR(
        Audit("update_station", "station", st.id,
              json{{"before", StationJson(before)}, {"after", StationJson(st)}}.dump(
                  -1, ' ', false, json::error_handler_t::replace),
              ctx));
    return LoadStation(st.id);
  });
}

Result<Station> SqliteStore::CreateStation(const Station& st, const Context& ctx) {
  GYROCAL_RETURN_IF_ERROR(CheckStation(st));
  return Write([&]() -> Result<Station> {
    GYROCAL_ASSIGN_OR_RETURN(auto ins, db_->Prepare("INSERT INTO stations(id, kind, endpoint, "
                                                    "capabilities_json, created_at_us) VALUES "
                                                    "(?,?,?,?,?)"));
    Status s = ins->Bind(1, st.id)
                   .Bind(2, st.kind)
                   .Bind(3, st.endpoint)
                   .Bind(4, st.capabilities_json)
                   .Bind(5, ctx.now_us)
                   .Run();
    if (s.code() == StatusCode::kAlreadyExists) {
      return AlreadyExistsError("station '" + st.id + "' already exists");
    }
    GYROCAL_RETURN_IF_ERROR(s);
    for (const std::string& t : st.job_types) {
      GYROCAL_ASSIGN_OR_RETURN(auto ti, db_->Prepare("INSERT OR IGNORE INTO station_job_types("
                                                     "station_id, job_type) VALUES (?,?)"));
      GYROCAL_RETURN_IF_ERROR(ti->Bind(1, st.id).Bind(2, t).Run());
    }
    GYROCAL_RETURN_IF_ERROR(
        Audit("create_station", "station", st.id,
              StationJson(st).dump(-1, ' ', false, json::error_handler_t::replace), ctx));
    return LoadStation(st.id);
  });
}

Result<Station> SqliteStore::LoadStation(const std::string& id) {
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id, kind, endpoint, capabilities_json, "
                                                "created_at_us FROM stations WHERE id = ?"));
  q->Bind(1, id);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) return NotFoundError("station '" + id + "' not found");
  Station st{q->Text(0), q->Text(1), q->Text(2), {}, q->Text(3), q->Int(4)};
  q.reset();
  GYROCAL_ASSIGN_OR_RETURN(auto t, db_->Prepare("SELECT job_type FROM station_job_types WHERE "
                                                "station_id = ? ORDER BY job_type"));
  t->Bind(1, id);
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool more, t->Step());
    if (!more) break;
    st.job_types.push_back(t->Text(0));
  }
  return st;
}

Result<Station> SqliteStore::GetStation(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  return LoadStation(id);
}

Result<std::vector<Station>> SqliteStore::ListStations() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> ids;
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id FROM stations ORDER BY id"));
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      ids.push_back(q->Text(0));
    }
  }
  std::vector<Station> out;
  for (const std::string& id : ids) {
    GYROCAL_ASSIGN_OR_RETURN(Station s, LoadStation(id));
    out.push_back(std::move(s));
  }
  return out;
}

Result<ReferenceStandard> SqliteStore::AddReferenceStandard(const ReferenceStandard& ref,
                                                            const Context& ctx) {
  if (ref.certificate_number.empty()) {
    return InvalidArgumentError("certificate_number: must not be empty");
  }
  if (ref.due_on_us <= ref.calibrated_on_us) {
    return InvalidArgumentError("due_on_us: must be after calibrated_on_us");
  }
  if (!IsJson(ref.uncertainty_json, false)) {
    return InvalidArgumentError("uncertainty_json: not valid JSON");
  }
  return Write([&]() -> Result<ReferenceStandard> {
    GYROCAL_RETURN_IF_ERROR(LoadStation(ref.station_id).status());
    GYROCAL_ASSIGN_OR_RETURN(
        auto ins, db_->Prepare("INSERT INTO reference_standards(station_id, certificate_number, "
                               "issuer, calibrated_on_us, due_on_us, uncertainty_json, "
                               "created_at_us) VALUES (?,?,?,?,?,?,?)"));
    Status s = ins->Bind(1, ref.station_id)
                   .Bind(2, ref.certificate_number)
                   .Bind(3, ref.issuer)
                   .Bind(4, ref.calibrated_on_us)
                   .Bind(5, ref.due_on_us)
                   .Bind(6, ref.uncertainty_json)
                   .Bind(7, ctx.now_us)
                   .Run();
    if (s.code() == StatusCode::kAlreadyExists) {
      return AlreadyExistsError("certificate '" + ref.certificate_number + "' already exists");
    }
    GYROCAL_RETURN_IF_ERROR(s);
    ReferenceStandard out = ref;
    out.id = db_->LastInsertId();
    out.created_at_us = ctx.now_us;
    GYROCAL_RETURN_IF_ERROR(Audit("add_reference_standard", "reference_standard",
                                  std::to_string(out.id),
                                  json{{"station_id", ref.station_id},
                                       {"certificate_number", ref.certificate_number},
                                       {"issuer", ref.issuer},
                                       {"calibrated_on_us", ref.calibrated_on_us},
                                       {"due_on_us", ref.due_on_us},
                                       {"uncertainty_json", ref.uncertainty_json}}
                                      .dump(-1, ' ', false, json::error_handler_t::replace),
                                  ctx));
    return out;
  });
}

Result<std::vector<ReferenceStandard>> SqliteStore::ListReferenceStandards(
    const std::string& station_id) {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(
      auto q, db_->Prepare(std::string(kRefColumns) + "WHERE station_id = ? ORDER BY "
                                                      "calibrated_on_us DESC, id DESC"));
  q->Bind(1, station_id);
  std::vector<ReferenceStandard> out;
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
    if (!row) break;
    out.push_back(ReadRef(*q));
  }
  return out;
}

Result<std::optional<ReferenceStandard>> SqliteStore::LoadCurrentReference(
    const std::string& station_id, TimeUs now_us, std::string* why) {
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare(std::string(kRefColumns) +
                                                  "WHERE station_id = ?1 AND calibrated_on_us "
                                                  "<= ?2 AND due_on_us > ?2 ORDER BY "
                                                  "calibrated_on_us DESC, id DESC LIMIT 1"));
    q->Bind(1, station_id).Bind(2, now_us);
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
    if (row) return std::optional<ReferenceStandard>(ReadRef(*q));
  }
  // None valid: say why from the newest certificate, if any.
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare(std::string(kRefColumns) +
                                                "WHERE station_id = ? ORDER BY due_on_us DESC, "
                                                "id DESC LIMIT 1"));
  q->Bind(1, station_id);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) {
    *why = "station '" + station_id + "' has no reference certificate";
  } else if (q->Int(5) <= now_us) {
    *why = "station '" + station_id + "': reference certificate " + q->Text(2) + " expired at " +
           FormatUtcUs(q->Int(5)) + " (now " + FormatUtcUs(now_us) + ")";
  } else {
    *why = "station '" + station_id + "': reference certificate " + q->Text(2) +
           " is not valid before " + FormatUtcUs(q->Int(4));
  }
  return std::optional<ReferenceStandard>();
}

Result<ReferenceStandard> SqliteStore::CurrentReference(const std::string& station_id,
                                                        TimeUs now_us) {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_RETURN_IF_ERROR(LoadStation(station_id).status());
  std::string why;
  GYROCAL_ASSIGN_OR_RETURN(auto ref, LoadCurrentReference(station_id, now_us, &why));
  if (!ref) return FailedPreconditionError(why);
  return *ref;
}

Result<std::vector<StationReadiness>> SqliteStore::Readiness(TimeUs now_us) {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<StationReadiness> out;
  {
    GYROCAL_ASSIGN_OR_RETURN(
        auto q, db_->Prepare("SELECT s.id, (SELECT j.id FROM jobs j WHERE j.station_id = s.id "
                             "AND j.state IN ('running', 'analyzing', 'interrupted') LIMIT 1) "
                             "FROM stations s ORDER BY s.id"));
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      StationReadiness r;
      r.station_id = q->Text(0);
      r.free = q->IsNull(1);
      if (!r.free) r.reason = "busy with job " + std::to_string(q->Int(1));
      out.push_back(std::move(r));
    }
  }
  for (StationReadiness& r : out) {
    std::string why;
    GYROCAL_ASSIGN_OR_RETURN(auto ref, LoadCurrentReference(r.station_id, now_us, &why));
    r.certified = ref.has_value();
    if (!r.certified) {
      r.not_certified_reason = why;
      r.reason = r.reason.empty() ? why : r.reason + "; " + why;
    }
  }
  return out;
}

}  // namespace gyrocal::storage::internal
