// SqliteStore: blobs, results (immutable, with metrics) and trend queries.
#include <cmath>
#include <nlohmann/json.hpp>

#include "blob_files.h"
#include "gyrocal/common/failpoint.h"
#include "gyrocal/storage/canonical.h"
#include "sqlite_store_impl.h"

namespace gyrocal::storage::internal {

using nlohmann::json;

namespace {

json OptJson(const std::optional<double>& v) { return v ? json(*v) : json(); }
std::optional<double> OptFromJson(const json& j) {
  return j.is_number() ? std::optional<double>(j.get<double>()) : std::nullopt;
}

// metrics.coverage_factor: NULL in rows stored before migration 6, whose U was 2u.
double CoverageFactorOfRow(const Stmt& q, int col) { return q.OptDouble(col).value_or(2); }

// The stored verdicts (docs/storage.md "results"): the original keys, then those of the
// decision rules (migration 7), which a verdict stored before them lacks.
json VerdictsJson(const std::vector<Verdict>& vs) {
  json a = json::array();
  for (const Verdict& v : vs) {
    json j = {{"metric", v.metric},
              {"value", v.value},
              {"unit", v.unit},
              {"lower", OptJson(v.lower)},
              {"upper", OptJson(v.upper)},
              {"pass", v.pass},
              {"verdict", DecisionName(DecisionOf(v))},
              {"decision_rule", DecisionRuleName(v.rule)},
              {"guard_band_multiple", v.guard_band_multiple},
              {"expanded_uncertainty", v.expanded_uncertainty},
              {"guard_band", v.guard_band}};
    if (!v.reason.empty()) j["reason"] = v.reason;
    a.push_back(std::move(j));
  }
  return a;
}

Verdict VerdictFromJson(const json& v) {
  Verdict out{v.value("metric", ""),
              v.value("value", 0.0),
              v.value("unit", ""),
              OptFromJson(v.value("lower", json())),
              OptFromJson(v.value("upper", json())),
              v.value("pass", false)};
  if (v.contains("verdict") && v["verdict"].is_string()) {
    out.decision = ParseDecision(v["verdict"].get<std::string>());
  }
  if (v.contains("decision_rule") && v["decision_rule"].is_string()) {
    out.rule = ParseDecisionRule(v["decision_rule"].get<std::string>())
                   .value_or(DecisionRule::kSimpleAcceptance);
  }
  out.guard_band_multiple = v.value("guard_band_multiple", 0.0);
  out.expanded_uncertainty = v.value("expanded_uncertainty", 0.0);
  out.guard_band = v.value("guard_band", 0.0);
  out.reason = v.value("reason", "");
  return out;
}

}  // namespace

Result<std::optional<BlobInfo>> SqliteStore::FindBlob(const std::string& hash) {
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT size_bytes, created_at_us FROM blobs "
                                                "WHERE hash = ?"));
  q->Bind(1, hash);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) return std::optional<BlobInfo>();
  return std::optional<BlobInfo>(BlobInfo{hash, q->Int(0), q->Int(1)});
}

Result<BlobInfo> SqliteStore::InsertBlob(const std::string& hash, std::int64_t size,
                                         const Context& ctx) {
  Failpoint("store.put_blob");  // the file durable, its row not yet committed
  GYROCAL_ASSIGN_OR_RETURN(auto ins, db_->Prepare("INSERT INTO blobs(hash, size_bytes, "
                                                  "created_at_us) VALUES (?,?,?)"));
  GYROCAL_RETURN_IF_ERROR(ins->Bind(1, hash).Bind(2, size).Bind(3, ctx.now_us).Run());
  GYROCAL_RETURN_IF_ERROR(
      Audit("put_blob", "blob", hash,
            json{{"size_bytes", size}}.dump(-1, ' ', false, json::error_handler_t::replace), ctx));
  return BlobInfo{hash, size, ctx.now_us};
}

Result<BlobInfo> SqliteStore::PutBlob(std::string_view bytes, const Context& ctx) {
  const std::string hash = Sha256Hex(bytes);
  return Write([&]() -> Result<BlobInfo> {
    GYROCAL_ASSIGN_OR_RETURN(const std::optional<BlobInfo> row, FindBlob(hash));
    if (row) {
      // The row promises the file; rewrite it if it went missing (same content).
      if (!DigestFile(BlobPath(blob_root(), hash)).ok()) {
        GYROCAL_RETURN_IF_ERROR(WriteBlobFile(blob_root(), hash, bytes, blob_fault_));
      }
      return *row;
    }
    // The file is durable before the row commits: a crash in between leaves an orphan
    // file (harmless, rewritten by the next PutBlob), never a row without its file.
    GYROCAL_RETURN_IF_ERROR(WriteBlobFile(blob_root(), hash, bytes, blob_fault_));
    return InsertBlob(hash, static_cast<std::int64_t>(bytes.size()), ctx);
  });
}

Result<BlobInfo> SqliteStore::GetBlobInfo(const std::string& hash) {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT size_bytes, created_at_us FROM blobs "
                                                "WHERE hash = ?"));
  q->Bind(1, hash);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) return NotFoundError("blob " + hash + " not found");
  return BlobInfo{hash, q->Int(0), q->Int(1)};
}

Result<std::string> SqliteStore::GetBlob(const std::string& hash) {
  GYROCAL_RETURN_IF_ERROR(GetBlobInfo(hash).status());
  Result<std::string> bytes = ReadBlobFile(blob_root(), hash);
  if (!bytes.ok()) {
    return DataLossError("blob " + hash + ": " + bytes.status().message());
  }
  if (Sha256Hex(*bytes) != hash) {
    return DataLossError("blob " + hash + ": file content does not match its hash");
  }
  return bytes;
}

namespace {

// The checks of a new result that need no transaction; the verdicts as stored JSON.
Result<std::string> CheckedVerdicts(const NewResult& r) {
  for (const json& j : {json::parse(r.summary_json, nullptr, false)}) {
    if (j.is_discarded() || !j.is_object()) {
      return InvalidArgumentError("summary_json: must be a JSON object");
    }
  }
  for (const Metric& m : r.metrics) {
    if (!std::isfinite(m.value) || !std::isfinite(m.uncertainty)) {
      return InvalidArgumentError("metrics[" + m.metric +
                                  "]: value and uncertainty must be finite");
    }
    if (!(m.coverage_factor > 0) || !std::isfinite(m.coverage_factor)) {
      return InvalidArgumentError("metrics[" + m.metric +
                                  "]: coverage_factor must be finite and > 0");
    }
    if (m.dof && !(*m.dof > 0)) {
      return InvalidArgumentError("metrics[" + m.metric + "]: dof must be > 0 (or infinite)");
    }
    if (!m.uncertainty_evaluated && (m.uncertainty != 0 || m.dof)) {
      return InvalidArgumentError("metrics[" + m.metric +
                                  "]: an uncertainty not evaluated has uncertainty 0 and no dof");
    }
  }
  for (const Verdict& v : r.verdicts) {
    if (!std::isfinite(v.value)) {
      return InvalidArgumentError("verdicts[" + v.metric + "]: value must be finite");
    }
    for (const double x : {v.guard_band_multiple, v.expanded_uncertainty, v.guard_band}) {
      if (!std::isfinite(x) || x < 0) {
        return InvalidArgumentError("verdicts[" + v.metric +
                                    "]: the guard band's multiple, uncertainty and width must "
                                    "be finite and >= 0");
      }
    }
    if (v.decision && IsWithinLimits(*v.decision) != v.pass) {
      return InvalidArgumentError("verdicts[" + v.metric +
                                  "]: " + std::string(DecisionName(*v.decision)) + " but pass is " +
                                  (v.pass ? "true" : "false"));
    }
  }
  // Strict UTF-8: the stored JSON must read back to exactly the hashed strings.
  std::string verdicts_text;
  try {
    verdicts_text = VerdictsJson(r.verdicts).dump();
  } catch (const json::exception&) {
    return InvalidArgumentError("verdicts: metric names and units must be UTF-8");
  }
  return verdicts_text;
}

}  // namespace

Result<StoredResult> SqliteStore::AddResult(const NewResult& r,
                                            const std::optional<JobFence>& fence,
                                            const Context& ctx) {
  GYROCAL_ASSIGN_OR_RETURN(const std::string verdicts_text, CheckedVerdicts(r));
  return Write(
      [&]() -> Result<StoredResult> { return InsertResult(r, verdicts_text, fence, ctx); });
}

Result<StoredResult> SqliteStore::CompleteJob(const NewResult& r, const JobFence& fence,
                                              const std::string& message, const Context& ctx) {
  if (r.job_id == 0 || r.supersedes) {
    return InvalidArgumentError("CompleteJob: the result must name its job and supersede none");
  }
  GYROCAL_ASSIGN_OR_RETURN(const std::string verdicts_text, CheckedVerdicts(r));
  return Write([&]() -> Result<StoredResult> {
    GYROCAL_ASSIGN_OR_RETURN(StoredResult s, InsertResult(r, verdicts_text, fence, ctx));
    Failpoint("store.complete_job");  // the result inserted, the transaction not committed
    GYROCAL_RETURN_IF_ERROR(
        TransitionBody(r.job_id, fence, JobState::kCompleted, message, ctx).status());
    return s;
  });
}

Result<StoredResult> SqliteStore::InsertResult(const NewResult& r, const std::string& verdicts_text,
                                               const std::optional<JobFence>& fence,
                                               const Context& ctx) {
  std::int64_t model_id = 0;
  {
    GYROCAL_ASSIGN_OR_RETURN(auto d, db_->Prepare("SELECT model_id FROM duts WHERE id = ?"));
    d->Bind(1, r.dut_id);
    GYROCAL_ASSIGN_OR_RETURN(const bool row, d->Step());
    if (!row) return NotFoundError("DUT " + std::to_string(r.dut_id) + " not found");
    model_id = d->Int(0);
  }
  if (r.supersedes) {
    GYROCAL_RETURN_IF_ERROR(LoadResult(*r.supersedes).status());
  }
  if (r.limits_revision) {
    GYROCAL_ASSIGN_OR_RETURN(auto rev, db_->Prepare("SELECT 1 FROM spec_limit_revisions WHERE "
                                                    "model_id = ? AND revision = ?"));
    rev->Bind(1, model_id).Bind(2, *r.limits_revision);
    GYROCAL_ASSIGN_OR_RETURN(const bool exists, rev->Step());
    if (!exists) {
      return NotFoundError("limits_revision: the DUT's model has no spec limit revision " +
                           std::to_string(*r.limits_revision));
    }
  }
  if (r.job_id != 0) {
    GYROCAL_ASSIGN_OR_RETURN(Job j, LoadJob(r.job_id));
    if (!r.supersedes) {
      // One result per job (migration 5 enforces it in the schema too).
      GYROCAL_ASSIGN_OR_RETURN(auto had, db_->Prepare("SELECT id FROM results WHERE job_id = ? "
                                                      "AND supersedes IS NULL"));
      had->Bind(1, r.job_id);
      GYROCAL_ASSIGN_OR_RETURN(const bool exists, had->Step());
      if (exists) {
        return AlreadyExistsError("job " + std::to_string(r.job_id) + " has a result already (" +
                                  std::to_string(had->Int(0)) + "); a correction supersedes it");
      }
      if (!fence) {
        return FailedPreconditionError("a result for job " + std::to_string(r.job_id) +
                                       " needs the job's fence");
      }
      GYROCAL_RETURN_IF_ERROR(CheckFence(j, *fence, ctx.now_us));
    }
  }
  StoredResult s;
  s.r = r;
  s.created_at_us = ctx.now_us;
  {
    GYROCAL_ASSIGN_OR_RETURN(auto last, db_->Prepare("SELECT coalesce(max(id), 0) FROM "
                                                     "results"));
    GYROCAL_ASSIGN_OR_RETURN(const bool row, last->Step());
    // Dense ids (rows are immutable), so the hash can cover the id.
    s.id = (row ? last->Int(0) : 0) + 1;
  }
  s.content_hash = ResultContentHash(s);
  GYROCAL_ASSIGN_OR_RETURN(
      auto ins, db_->Prepare("INSERT INTO results(id, job_id, dut_id, summary_json, "
                             "software_version, reference_certificate, verdicts_json, pass, "
                             "supersedes, created_at_us, content_hash, limits_revision) VALUES "
                             "(?,?,?,?,?,?,?,?,?,?,?,?)"));
  ins->Bind(1, s.id);
  if (r.job_id != 0) {
    ins->Bind(2, r.job_id);
  } else {
    ins->BindNull(2);
  }
  GYROCAL_RETURN_IF_ERROR(ins->Bind(3, r.dut_id)
                              .Bind(4, r.summary_json)
                              .Bind(5, r.software_version)
                              .Bind(6, r.reference_certificate)
                              .Bind(7, verdicts_text)
                              .Bind(8, r.pass ? 1 : 0)
                              .Bind(9, r.supersedes)
                              .Bind(10, ctx.now_us)
                              .Bind(11, s.content_hash)
                              .Bind(12, r.limits_revision)
                              .Run());
  for (std::size_t i = 0; i < r.raw_blob_hashes.size(); ++i) {
    GYROCAL_ASSIGN_OR_RETURN(auto b, db_->Prepare("INSERT INTO result_blobs(result_id, "
                                                  "position, blob_hash) VALUES (?,?,?)"));
    Status bs =
        b->Bind(1, s.id).Bind(2, static_cast<std::int64_t>(i)).Bind(3, r.raw_blob_hashes[i]).Run();
    if (bs.code() == StatusCode::kNotFound) {
      return NotFoundError("blob " + r.raw_blob_hashes[i] + " not found");
    }
    GYROCAL_RETURN_IF_ERROR(bs);
  }
  for (const Metric& m : r.metrics) {
    // The metric's own verdict, denormalised for trend queries (Verify checks it): pass is
    // 1 for PASS and CONDITIONAL_PASS, the decision in full beside it.
    std::optional<std::int64_t> pass;
    std::string_view decision;
    for (const Verdict& v : r.verdicts) {
      if (v.metric != m.metric) continue;
      pass = v.pass ? 1 : 0;
      decision = DecisionName(DecisionOf(v));
    }
    GYROCAL_ASSIGN_OR_RETURN(
        auto mi, db_->Prepare("INSERT INTO metrics(result_id, dut_id, model_id, metric, value, "
                              "unit, uncertainty, measured_at_us, pass, coverage_factor, dof, "
                              "uncertainty_evaluated, verdict) VALUES "
                              "(?,?,?,?,?,?,?,?,?,?,?,?,?)"));
    GYROCAL_RETURN_IF_ERROR(mi->Bind(1, s.id)
                                .Bind(2, r.dut_id)
                                .Bind(3, model_id)
                                .Bind(4, m.metric)
                                .Bind(5, m.value)
                                .Bind(6, m.unit)
                                .Bind(7, m.uncertainty)
                                .Bind(8, m.measured_at_us)
                                .Bind(9, pass)
                                .Bind(10, m.coverage_factor)
                                .Bind(11, m.dof)  // +infinity is stored as the REAL Inf
                                .Bind(12, std::int64_t{m.uncertainty_evaluated ? 1 : 0})
                                .BindTextOrNull(13, decision)
                                .Run());
  }
  json details{{"content_hash", s.content_hash},
               {"job_id", r.job_id},
               {"dut_id", r.dut_id},
               {"pass", r.pass}};
  if (r.supersedes) details["supersedes"] = *r.supersedes;
  if (r.limits_revision) details["limits_revision"] = *r.limits_revision;
  if (fence) details["epoch"] = fence->epoch;
  GYROCAL_RETURN_IF_ERROR(Audit("add_result", "result", std::to_string(s.id),
                                details.dump(-1, ' ', false, json::error_handler_t::replace), ctx));
  return s;
}

Result<StoredResult> SqliteStore::LoadResult(std::int64_t id) {
  StoredResult s;
  {
    GYROCAL_ASSIGN_OR_RETURN(
        auto q, db_->Prepare("SELECT id, coalesce(job_id, 0), dut_id, summary_json, "
                             "software_version, reference_certificate, verdicts_json, pass, "
                             "supersedes, created_at_us, content_hash, limits_revision FROM "
                             "results WHERE id = ?"));
    q->Bind(1, id);
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
    if (!row) return NotFoundError("result " + std::to_string(id) + " not found");
    s.id = q->Int(0);
    s.r.job_id = q->Int(1);
    s.r.dut_id = q->Int(2);
    s.r.summary_json = q->Text(3);
    s.r.software_version = q->Text(4);
    s.r.reference_certificate = q->Text(5);
    const json vs = json::parse(q->Text(6), nullptr, false);
    if (vs.is_array()) {
      for (const json& v : vs) s.r.verdicts.push_back(VerdictFromJson(v));
    }
    s.r.pass = q->Int(7) != 0;
    s.r.supersedes = q->OptInt(8);
    s.created_at_us = q->Int(9);
    s.content_hash = q->Text(10);
    s.r.limits_revision = q->OptInt(11);
  }
  {
    GYROCAL_ASSIGN_OR_RETURN(auto b, db_->Prepare("SELECT blob_hash FROM result_blobs WHERE "
                                                  "result_id = ? ORDER BY position"));
    b->Bind(1, id);
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, b->Step());
      if (!row) break;
      s.r.raw_blob_hashes.push_back(b->Text(0));
    }
  }
  GYROCAL_ASSIGN_OR_RETURN(auto m, db_->Prepare("SELECT metric, value, unit, uncertainty, "
                                                "measured_at_us, coverage_factor, dof, "
                                                "uncertainty_evaluated FROM metrics WHERE "
                                                "result_id = ? ORDER BY id"));
  m->Bind(1, id);
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool row, m->Step());
    if (!row) break;
    s.r.metrics.push_back({m->Text(0), m->Double(1), m->Text(2), m->Double(3), m->Int(4),
                           CoverageFactorOfRow(*m, 5), m->OptDouble(6), m->Int(7) != 0});
  }
  return s;
}

Result<StoredResult> SqliteStore::GetResult(std::int64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  return LoadResult(id);
}

Result<std::vector<StoredResult>> SqliteStore::ListResultsForJob(std::int64_t job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::int64_t> ids;
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id FROM results WHERE job_id = ? "
                                                  "ORDER BY id"));
    q->Bind(1, job_id);
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      ids.push_back(q->Int(0));
    }
  }
  std::vector<StoredResult> out;
  for (std::int64_t id : ids) {
    GYROCAL_ASSIGN_OR_RETURN(StoredResult r, LoadResult(id));
    out.push_back(std::move(r));
  }
  return out;
}

Result<std::vector<StoredResult>> SqliteStore::ListResults(const ResultFilter& f) {
  if (f.limit < 1 || f.limit > 1000) return InvalidArgumentError("limit: must be 1..1000");
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::int64_t> ids;
  {
    GYROCAL_ASSIGN_OR_RETURN(
        auto q, db_->Prepare("SELECT r.id FROM results r JOIN duts d ON d.id = r.dut_id "
                             "LEFT JOIN jobs j ON j.id = r.job_id WHERE r.id > ? "
                             "AND (? = 0 OR r.dut_id = ?) AND (? = 0 OR d.model_id = ?) "
                             "AND (? = '' OR j.job_type = ?) ORDER BY r.id LIMIT ?"));
    q->Bind(1, f.after_id)
        .Bind(2, f.dut_id)
        .Bind(3, f.dut_id)
        .Bind(4, f.model_id)
        .Bind(5, f.model_id)
        .Bind(6, f.job_type)
        .Bind(7, f.job_type)
        .Bind(8, f.limit);
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      ids.push_back(q->Int(0));
    }
  }
  std::vector<StoredResult> out;
  out.reserve(ids.size());
  for (std::int64_t id : ids) {
    GYROCAL_ASSIGN_OR_RETURN(StoredResult r, LoadResult(id));
    out.push_back(std::move(r));
  }
  return out;
}

Result<std::vector<MetricPoint>> SqliteStore::QueryTrend(std::int64_t model_id,
                                                         const std::string& metric, TimeUs from_us,
                                                         TimeUs to_us, int limit) {
  if (limit < 1) return InvalidArgumentError("limit: must be >= 1");
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(
      auto q, db_->Prepare("SELECT m.result_id, m.dut_id, m.value, m.unit, m.uncertainty, "
                           "m.measured_at_us, d.serial, m.pass, m.verdict, m.coverage_factor, "
                           "m.dof, m.uncertainty_evaluated FROM metrics m JOIN duts d ON "
                           "d.id = m.dut_id WHERE m.model_id = ? AND m.metric = ? AND "
                           "m.measured_at_us >= ? AND m.measured_at_us < ? "
                           "ORDER BY m.measured_at_us, m.id LIMIT ?"));
  q->Bind(1, model_id).Bind(2, metric).Bind(3, from_us).Bind(4, to_us).Bind(5, limit);
  std::vector<MetricPoint> out;
  out.reserve(static_cast<std::size_t>(std::min(limit, 1 << 16)));
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
    if (!row) break;
    std::optional<bool> pass;
    if (const std::optional<std::int64_t> p = q->OptInt(7)) pass = *p != 0;
    out.push_back({q->Int(0), q->Int(1), q->Double(2), q->Text(3), q->Double(4), q->Int(5),
                   q->Text(6), pass, ParseDecision(q->Text(8)), CoverageFactorOfRow(*q, 9),
                   q->OptDouble(10), q->Int(11) != 0});
  }
  return out;
}

}  // namespace gyrocal::storage::internal
