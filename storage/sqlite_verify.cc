// SqliteStore: reading the audit log and Verify (what `gyrocal verify` reports).
#include <sys/stat.h>

#include <map>
#include <nlohmann/json.hpp>

#include "blob_files.h"
#include "gyrocal/storage/canonical.h"
#include "sqlite_store_impl.h"

namespace gyrocal::storage::internal {

using nlohmann::json;

namespace {

constexpr const char* kAuditColumns =
    "SELECT id, at_us, actor, action, entity_type, entity_id, reason, details_json, "
    "prev_hash, entry_hash FROM audit_log ";

AuditEntry ReadAudit(const Stmt& q) {
  return {q.Int(0),  q.Int(1),  q.Text(2), q.Text(3), q.Text(4),
          q.Text(5), q.Text(6), q.Text(7), q.Text(8), q.Text(9)};
}

}  // namespace

Result<std::vector<AuditEntry>> SqliteStore::ListAudit(std::int64_t after_id, int limit) {
  if (limit < 1) return InvalidArgumentError("limit: must be >= 1");
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(
      auto q, db_->Prepare(std::string(kAuditColumns) + "WHERE id > ? ORDER BY id LIMIT ?"));
  q->Bind(1, after_id).Bind(2, limit);
  std::vector<AuditEntry> out;
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
    if (!row) break;
    out.push_back(ReadAudit(*q));
  }
  return out;
}

Result<VerifyReport> SqliteStore::Verify() {
  std::lock_guard<std::mutex> lock(mu_);
  // One read transaction: every check sees the same snapshot, so a result committed by
  // another process mid-verify cannot appear without its audit entry.
  GYROCAL_RETURN_IF_ERROR(db_->Exec("BEGIN"));
  struct EndRead {
    Db* db;
    ~EndRead() { (void)db->Exec("ROLLBACK"); }
  } end_read{db_.get()};
  VerifyReport report;

  VerifyCheck integrity{"database integrity", {}, ""};
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("PRAGMA integrity_check"));
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      if (q->Text(0) != "ok") integrity.problems.push_back(q->Text(0));
    }
    integrity.summary = "PRAGMA integrity_check";
  }
  report.checks.push_back(std::move(integrity));

  VerifyCheck chain{"audit chain", {}, ""};
  std::map<std::string, std::string> result_hash_in_audit;  // result id -> content hash
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare(std::string(kAuditColumns) + "ORDER BY id"));
    std::string prev(kGenesisHash);
    std::int64_t prev_id = 0, n = 0;
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      const AuditEntry e = ReadAudit(*q);
      ++n;
      if (e.action == "add_result" && e.entity_type == "result") {
        const json d = json::parse(e.details_json, nullptr, false);
        if (d.is_object() && d.contains("content_hash") && d["content_hash"].is_string()) {
          result_hash_in_audit[e.entity_id] = d["content_hash"].get<std::string>();
        }
      }
      if (!chain.problems.empty()) continue;  // report the first break only
      const std::string expected = AuditEntryHash(e);
      if (e.id != prev_id + 1) {
        chain.problems.push_back("audit entry " + std::to_string(e.id) + ": follows entry " +
                                 std::to_string(prev_id) + " (entries missing)");
      } else if (e.prev_hash != prev) {
        chain.problems.push_back("audit entry " + std::to_string(e.id) + ": prev_hash " +
                                 e.prev_hash + " but the previous entry's hash is " + prev);
      } else if (e.entry_hash != expected) {
        chain.problems.push_back("audit entry " + std::to_string(e.id) + ": stored hash " +
                                 e.entry_hash + ", expected " + expected);
      }
      prev = e.entry_hash;
      prev_id = e.id;
    }
    chain.summary = std::to_string(n) + " entries";
  }
  report.checks.push_back(std::move(chain));

  VerifyCheck blobs{"blobs", {}, ""};
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT hash, size_bytes FROM blobs ORDER BY "
                                                  "hash"));
    std::int64_t n = 0;
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      ++n;
      const std::string hash = q->Text(0);
      const std::string path = BlobPath(blob_root(), hash);
      Result<FileDigest> d = DigestFile(path);
      if (!d.ok()) {
        blobs.problems.push_back("blob " + hash + ": " + d.status().message());
      } else if (d->sha256_hex != hash) {
        blobs.problems.push_back("blob " + hash + ": content hash is " + d->sha256_hex + " (file " +
                                 path + " was modified)");
      } else if (d->size_bytes != q->Int(1)) {
        blobs.problems.push_back("blob " + hash + ": size " + std::to_string(d->size_bytes) +
                                 " bytes, recorded " + std::to_string(q->Int(1)));
      }
    }
    blobs.summary = std::to_string(n) + " blobs";
  }
  report.checks.push_back(std::move(blobs));

  VerifyCheck results{"results", {}, ""};
  {
    std::vector<std::int64_t> ids;
    {
      GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id FROM results ORDER BY id"));
      while (true) {
        GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
        if (!row) break;
        ids.push_back(q->Int(0));
      }
    }
    for (std::int64_t id : ids) {
      GYROCAL_ASSIGN_OR_RETURN(StoredResult r, LoadResult(id));
      const std::string name = "result " + std::to_string(id);
      const std::string expected = ResultContentHash(r);
      if (r.content_hash != expected) {
        results.problems.push_back(name + ": stored content hash " + r.content_hash +
                                   ", recomputed " + expected + " (the row was modified)");
      }
      const auto it = result_hash_in_audit.find(std::to_string(id));
      if (it == result_hash_in_audit.end()) {
        results.problems.push_back(name + ": no add_result audit entry");
      } else if (it->second != expected) {
        results.problems.push_back(name + ": content hash " + expected +
                                   " differs from the audit log's " + it->second);
      }
      for (const std::string& h : r.r.raw_blob_hashes) {
        struct stat st {};
        if (::stat(BlobPath(blob_root(), h).c_str(), &st) != 0) {
          results.problems.push_back(name + ": raw data blob " + h + " is missing");
        }
      }
    }
    {
      // metrics.pass and metrics.verdict are the result's verdict for that metric,
      // denormalised for trends; they must agree with the hashed verdicts_json (a verdict
      // stored before decision rules has no "verdict": PASS or FAIL by its pass).
      GYROCAL_ASSIGN_OR_RETURN(
          auto q,
          db_->Prepare("SELECT m.id, m.result_id, m.metric FROM metrics m JOIN results r "
                       "ON r.id = m.result_id WHERE m.pass IS NOT (SELECT "
                       "json_extract(v.value, '$.pass') FROM json_each(r.verdicts_json) v "
                       "WHERE json_extract(v.value, '$.metric') = m.metric LIMIT 1) "
                       "OR m.verdict IS NOT (SELECT coalesce(json_extract(v.value, '$.verdict'), "
                       "CASE json_extract(v.value, '$.pass') WHEN 1 THEN 'PASS' ELSE 'FAIL' END) "
                       "FROM json_each(r.verdicts_json) v WHERE json_extract(v.value, "
                       "'$.metric') = m.metric LIMIT 1) ORDER BY m.id"));
      while (true) {
        GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
        if (!row) break;
        results.problems.push_back("result " + std::to_string(q->Int(1)) + ": metric " +
                                   q->Text(2) + " (row " + std::to_string(q->Int(0)) +
                                   ") has a verdict that differs from the result's");
      }
    }
    {
      // The revision a result was judged against is one of its model's (revisions are
      // immutable, so only an edit under the store loses one).
      GYROCAL_ASSIGN_OR_RETURN(
          auto q, db_->Prepare("SELECT r.id, r.limits_revision FROM results r JOIN duts d ON "
                               "d.id = r.dut_id WHERE r.limits_revision IS NOT NULL AND NOT "
                               "EXISTS (SELECT 1 FROM spec_limit_revisions s WHERE s.model_id = "
                               "d.model_id AND s.revision = r.limits_revision) ORDER BY r.id"));
      while (true) {
        GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
        if (!row) break;
        results.problems.push_back("result " + std::to_string(q->Int(0)) +
                                   ": judged against spec limit revision " +
                                   std::to_string(q->Int(1)) + ", which its model does not have");
      }
    }
    {
      // One result per job (a correction supersedes it): a second one is what a crash
      // between storing a result and completing its job could leave before migration 5.
      GYROCAL_ASSIGN_OR_RETURN(
          auto q, db_->Prepare("SELECT job_id, group_concat(id, ', ') FROM results WHERE job_id "
                               "IS NOT NULL AND supersedes IS NULL GROUP BY job_id HAVING "
                               "count(*) > 1 ORDER BY job_id"));
      while (true) {
        GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
        if (!row) break;
        results.problems.push_back("job " + std::to_string(q->Int(0)) + " has several results (" +
                                   q->Text(1) + "); a job has one, a correction supersedes it");
      }
    }
    results.summary = std::to_string(ids.size()) + " results";
  }
  report.checks.push_back(std::move(results));
  return report;
}

}  // namespace gyrocal::storage::internal
