// The Store suite on SQLite, and what only SQLite tests can do: reach under the store
// with raw SQL (immutability triggers, tampering) and check the connection settings.
#include <gmock/gmock.h>

#include <sqlite3.h>
#include <sys/stat.h>
#include <cstdio>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>
#include <vector>

#include "gyrocal/storage/canonical.h"
#include "gyrocal/storage/sqlite_store.h"
#include "sqlite_schema.h"
#include "store_test_suite.h"

namespace gyrocal::storage::testing {
namespace {

using ::testing::HasSubstr;

INSTANTIATE_TEST_SUITE_P(Sqlite, StoreTest,
                         ::testing::Values(StoreFactory{
                             "sqlite",
                             [](const std::string& dir) { return OpenSqliteStore(dir); }}),
                         [](const auto& info) { return info.param.name; });

// A second, raw connection to the store's file.
class RawDb {
 public:
  explicit RawDb(const std::string& dir) {
    EXPECT_EQ(sqlite3_open(SqliteDbPath(dir).c_str(), &db_), SQLITE_OK);
  }
  ~RawDb() { sqlite3_close(db_); }
  // The sqlite3_exec result code; the error text in `err`.
  int Exec(const std::string& sql, std::string* err = nullptr) {
    char* msg = nullptr;
    const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &msg);
    if (err) *err = msg ? msg : "";
    sqlite3_free(msg);
    return rc;
  }
  std::string Scalar(const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
    std::string out;
    if (sqlite3_step(s) == SQLITE_ROW) {
      const unsigned char* t = sqlite3_column_text(s, 0);
      out = t ? reinterpret_cast<const char*>(t) : "";
    }
    sqlite3_finalize(s);
    return out;
  }

 private:
  sqlite3* db_ = nullptr;
};

class SqliteStoreTest : public StoreTest {
 protected:
  // A completed result with one raw blob and one metric.
  std::int64_t MakeResult() {
    const std::int64_t dut = MakeDut();
    auto blob = store().PutBlob("raw data of step 0", Ctx(kT0));
    EXPECT_TRUE(blob.ok());
    blob_hash_ = blob->hash;
    NewResult r{0,
                dut,
                R"({"effective_options":{"positions":8}})",
                "0.1.0",
                "CERT-1",
                {blob->hash},
                {{"bias_dph", 0.1, "deg/h", std::nullopt, 1.0, true}},
                true,
                std::nullopt,
                {{"bias_dph", 0.1, "deg/h", 0.01, kT0}}};
    auto s = store().AddResult(r, std::nullopt, Ctx(kT0));
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? s->id : 0;
  }
  std::vector<std::string> Problems(const std::string& check) {
    auto report = store().Verify();
    EXPECT_TRUE(report.ok()) << report.status();
    for (const VerifyCheck& c : report->checks) {
      if (c.name == check) return c.problems;
    }
    ADD_FAILURE() << "no check " << check;
    return {};
  }
  // Back from the version-7 shape to one without migration 6: the metrics rows as they were
  // stored before it. The next open applies it again (it applies every migration the
  // database has not recorded; migration 7, recorded, stays).
  static void UndoMigrationSix(RawDb& raw) {
    for (const char* column : {"coverage_factor", "dof", "uncertainty_evaluated"}) {
      ASSERT_EQ(raw.Exec(std::string("ALTER TABLE metrics DROP COLUMN ") + column), SQLITE_OK)
          << column;
    }
    ASSERT_EQ(raw.Exec("DELETE FROM schema_migrations WHERE version = 6"), SQLITE_OK);
  }
  // Back from the version-5 shape to the version-2 one: what migrations 5, 4 and 3 made is
  // undone and their rows removed, so that the next open applies them again (it applies
  // every migration the database has not recorded; later ones, recorded, stay).
  static void UndoMigrationThree(RawDb& raw) {
    // The later migrations first: 5, then 4.
    ASSERT_EQ(raw.Exec("DROP TRIGGER results_one_per_job"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("DELETE FROM schema_migrations WHERE version = 5"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("DROP INDEX jobs_by_dut"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("DELETE FROM schema_migrations WHERE version = 4"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("DROP TABLE dut_model_channels"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("ALTER TABLE dut_models DROP COLUMN manufacturer"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("ALTER TABLE dut_models DROP COLUMN display_name"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("DELETE FROM schema_migrations WHERE version = 3"), SQLITE_OK);
  }
  // Reshapes the store's file to an older schema with `undo`, opens it again (the migrations
  // it undid run again) and checks that every migration is recorded.
  void ReopenAfter(void (*undo)(RawDb&)) {
    {
      RawDb raw(dir());
      undo(raw);
    }
    Reopen();
    RawDb raw(dir());
    EXPECT_EQ(raw.Scalar("SELECT count(*) FROM schema_migrations"),
              std::to_string(internal::Migrations().size()));
    EXPECT_EQ(raw.Scalar("SELECT max(version) FROM schema_migrations"),
              std::to_string(internal::Migrations().back().version));
  }
  std::string blob_hash_;
};

INSTANTIATE_TEST_SUITE_P(Sqlite, SqliteStoreTest,
                         ::testing::Values(StoreFactory{
                             "sqlite",
                             [](const std::string& dir) { return OpenSqliteStore(dir); }}),
                         [](const auto& info) { return info.param.name; });

TEST_P(SqliteStoreTest, ConnectionSettingsAndMigrations) {
  RawDb raw(dir());
  EXPECT_EQ(raw.Scalar("PRAGMA journal_mode"), "wal");
  // The versions increase but need not be contiguous: the last is the latest, the count is
  // how many there are.
  const auto& all = internal::Migrations();
  for (std::size_t i = 1; i < all.size(); ++i) EXPECT_GT(all[i].version, all[i - 1].version);
  EXPECT_EQ(raw.Scalar("SELECT max(version) FROM schema_migrations"),
            std::to_string(all.back().version));
  Reopen();  // migrations are not re-applied
  EXPECT_EQ(raw.Scalar("SELECT count(*) FROM schema_migrations"), std::to_string(all.size()));
}

// A database that recorded a version this binary does not know was written by a newer one.
TEST_P(SqliteStoreTest, ADatabaseFromANewerGyrocalIsRefused) {
  RawDb raw(dir());
  ASSERT_EQ(raw.Exec("INSERT INTO schema_migrations(version, name) VALUES (9999, 'future')"),
            SQLITE_OK);
  auto newer = OpenSqliteStore(dir());
  ASSERT_FALSE(newer.ok());
  EXPECT_EQ(newer.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(newer.status().message(), HasSubstr("schema version 9999 is not known"));
  ASSERT_EQ(raw.Exec("DELETE FROM schema_migrations WHERE version = 9999"), SQLITE_OK);
}

// Every migration the database has not recorded is applied, also one below the latest it
// has: a version appended on one branch while another released a later one.
TEST_P(SqliteStoreTest, AMigrationMissingBelowTheLatestIsApplied) {
  {
    RawDb raw(dir());
    ASSERT_EQ(raw.Exec("DROP INDEX jobs_by_dut"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("DELETE FROM schema_migrations WHERE version = 4"), SQLITE_OK);
  }
  Reopen();
  RawDb raw(dir());
  EXPECT_EQ(raw.Scalar("SELECT count(*) FROM sqlite_master WHERE name = 'jobs_by_dut'"), "1");
  EXPECT_EQ(raw.Scalar("SELECT count(*) FROM schema_migrations"),
            std::to_string(internal::Migrations().size()));
}

TEST_P(SqliteStoreTest, ImmutableTablesRejectUpdateAndDeleteInTheDatabase) {
  MakeResult();
  RawDb raw(dir());
  for (const std::string table : {"results", "blobs", "audit_log", "metrics", "result_blobs"}) {
    std::string err;
    EXPECT_EQ(raw.Exec("UPDATE " + table + " SET rowid = rowid", &err), SQLITE_CONSTRAINT) << table;
    EXPECT_THAT(err, HasSubstr("immutable")) << table;
    EXPECT_EQ(raw.Exec("DELETE FROM " + table, &err), SQLITE_CONSTRAINT) << table;
    EXPECT_THAT(err, HasSubstr("immutable")) << table;
  }
  EXPECT_EQ(raw.Scalar("SELECT count(*) FROM results"), "1");
}

TEST_P(SqliteStoreTest, CleanStoreVerifies) {
  MakeResult();
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  for (const VerifyCheck& c : report->checks) {
    EXPECT_TRUE(c.ok()) << c.name << ": " << ::testing::PrintToString(c.problems);
  }
}

TEST_P(SqliteStoreTest, EditedAuditRowIsDetected) {
  MakeResult();
  RawDb raw(dir());
  ASSERT_EQ(raw.Exec("DROP TRIGGER audit_log_no_update"), SQLITE_OK);
  ASSERT_EQ(raw.Exec("UPDATE audit_log SET actor = 'mallory' WHERE id = 2"), SQLITE_OK);
  const std::string stored = raw.Scalar("SELECT entry_hash FROM audit_log WHERE id = 2");
  const auto problems = Problems("audit chain");
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_THAT(problems[0], HasSubstr("audit entry 2: stored hash " + stored + ", expected "));
}

TEST_P(SqliteStoreTest, RewrittenAuditHashBreaksTheNextLink) {
  MakeResult();
  RawDb raw(dir());
  ASSERT_EQ(raw.Exec("DROP TRIGGER audit_log_no_update"), SQLITE_OK);
  // An attacker who also recomputes the edited entry's own hash breaks entry 3's link.
  auto entries = store().ListAudit(0, 10);
  ASSERT_TRUE(entries.ok());
  AuditEntry e = (*entries)[1];
  e.reason = "edited";
  const std::string forged = AuditEntryHash(e);
  ASSERT_EQ(raw.Exec("UPDATE audit_log SET reason = 'edited', entry_hash = '" + forged +
                     "' WHERE id = 2"),
            SQLITE_OK);
  const auto problems = Problems("audit chain");
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_THAT(problems[0], HasSubstr("audit entry 3: prev_hash"));
}

TEST_P(SqliteStoreTest, EditedResultIsDetected) {
  const std::int64_t id = MakeResult();
  RawDb raw(dir());
  ASSERT_EQ(raw.Exec("DROP TRIGGER metrics_no_update"), SQLITE_OK);
  ASSERT_EQ(raw.Exec("UPDATE metrics SET value = 0.05"), SQLITE_OK);
  const auto problems = Problems("results");
  ASSERT_FALSE(problems.empty());
  EXPECT_THAT(problems[0], HasSubstr("result " + std::to_string(id) + ": stored content hash"));
  // Recomputing the stored hash too still disagrees with the audit log.
  ASSERT_EQ(raw.Exec("DROP TRIGGER results_no_update"), SQLITE_OK);
  auto r = store().GetResult(id);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(raw.Exec("UPDATE results SET content_hash = '" + ResultContentHash(*r) + "'"),
            SQLITE_OK);
  const auto again = Problems("results");
  ASSERT_EQ(again.size(), 1u);
  EXPECT_THAT(again[0], HasSubstr("differs from the audit log"));
}

TEST_P(SqliteStoreTest, EditedMetricVerdictIsDetected) {
  const std::int64_t id = MakeResult();
  RawDb raw(dir());
  EXPECT_TRUE(Problems("results").empty());
  ASSERT_EQ(raw.Exec("DROP TRIGGER metrics_no_update"), SQLITE_OK);
  ASSERT_EQ(raw.Exec("UPDATE metrics SET pass = 0"), SQLITE_OK);
  const auto problems = Problems("results");
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_THAT(problems[0], HasSubstr("result " + std::to_string(id) + ": metric bias_dph"));
}

TEST_P(SqliteStoreTest, MigrationTwoFillsTheVerdictOfExistingMetrics) {
  const std::int64_t id = MakeResult();
  {
    // Back to the version-1 shape: a metrics row without its verdict.
    RawDb raw(dir());
    UndoMigrationThree(raw);
    ASSERT_EQ(raw.Exec("DROP TRIGGER metrics_no_update"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("UPDATE metrics SET pass = NULL"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("DELETE FROM schema_migrations WHERE version = 2"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("ALTER TABLE metrics DROP COLUMN pass"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("CREATE TRIGGER metrics_no_update BEFORE UPDATE ON metrics BEGIN "
                       "SELECT RAISE(ABORT, 'metrics rows are immutable'); END"),
              SQLITE_OK);
  }
  Reopen();
  auto model = store().GetDut(store().GetResult(id)->r.dut_id);
  ASSERT_TRUE(model.ok());
  auto trend = store().QueryTrend(model->model_id, "bias_dph", kT0 - 1, kT0 + 1, 10);
  ASSERT_TRUE(trend.ok()) << trend.status();
  ASSERT_EQ(trend->size(), 1u);
  EXPECT_EQ((*trend)[0].pass, std::optional<bool>(true));
  EXPECT_TRUE(Problems("results").empty());
  RawDb raw(dir());
  EXPECT_NE(raw.Exec("UPDATE metrics SET pass = 0"), SQLITE_OK);  // immutable again
}

TEST_P(SqliteStoreTest, ModelStoredBeforeMigrationThreeLoadsWithItsCountOnly) {
  DutModel old{0, "FOG-OLD", "fog", 3,  {{"bias_dph", "deg/h", std::nullopt, 1.0}},
               0, "",        "",    {}, {}};
  ASSERT_TRUE(store().CreateDutModel(old, Ctx(kT0)).ok());
  // Back to the version-2 shape: no manufacturer, display name or channel table.
  ReopenAfter(UndoMigrationThree);
  {
    RawDb raw(dir());
    EXPECT_EQ(raw.Scalar("SELECT max(version) FROM schema_migrations"),
              std::to_string(internal::Migrations().back().version));
  }
  auto models = store().ListDutModels();
  ASSERT_TRUE(models.ok()) << models.status();
  ASSERT_EQ(models->size(), 1u);
  const DutModel& m = models->front();
  EXPECT_EQ(m.name, "FOG-OLD");
  EXPECT_EQ(m.channels, 3);
  EXPECT_TRUE(m.channel_list.empty());
  EXPECT_EQ(m.manufacturer, "");
  EXPECT_EQ(m.display_name, "");
  ASSERT_EQ(m.spec_limits.size(), 1u);
  // The migrated database takes a model with named channels.
  DutModel named{0, "IMU-NEW", "mems_imu", 0, {}, 0, "ACME", "ACME IMU", {{"gz", "deg/s"}}, {}};
  auto created = store().CreateDutModel(named, Ctx(kT0));
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_EQ(store().GetDutModel(created->id)->channel_list,
            (std::vector<DutChannel>{{"gz", "deg/s"}}));
  EXPECT_TRUE(Problems("audit chain").empty());
}

// A store written before migration 6: its metrics rows have no coverage factor, dof or
// evaluated flag. After the migration they read as what they meant (k = 2, dof unknown,
// evaluated), their results' content hashes still verify, and new results carry the new
// fields under their own (v2) canonical form.
TEST_P(SqliteStoreTest, ResultsStoredBeforeMigrationSixKeepTheirHashes) {
  const std::int64_t id = MakeResult();
  const std::string hash_before = store().GetResult(id)->content_hash;
  // And one judged by a guard band against revision 1 (migration 7, which a store may have
  // had before migration 6): its form is v1 with the decisions trailer.
  NewResult judged = store().GetResult(id)->r;
  judged.supersedes = id;
  judged.limits_revision = 1;
  judged.verdicts = {{"bias_dph", 0.1, "deg/h", std::nullopt, 1.0, true, Decision::kConditionalPass,
                      DecisionRule::kGuardBand, 1, 0.02, 0.02}};
  auto with_decisions = store().AddResult(judged, std::nullopt, Ctx(kT0));
  ASSERT_TRUE(with_decisions.ok()) << with_decisions.status();
  ReopenAfter(UndoMigrationSix);
  RawDb raw(dir());
  EXPECT_EQ(raw.Scalar("SELECT count(*) FROM metrics WHERE coverage_factor IS NULL AND dof IS "
                       "NULL AND uncertainty_evaluated = 1"),
            "2");
  auto old = store().GetResult(id);
  ASSERT_TRUE(old.ok()) << old.status();
  ASSERT_EQ(old->r.metrics.size(), 1u);
  EXPECT_EQ(old->r.metrics[0].coverage_factor, 2);
  EXPECT_EQ(old->r.metrics[0].dof, std::nullopt);
  EXPECT_TRUE(old->r.metrics[0].uncertainty_evaluated);
  EXPECT_EQ(old->content_hash, hash_before);
  EXPECT_EQ(ResultContentHash(*old), hash_before);
  EXPECT_EQ(ResultCanonical(*old).rfind("gyrocal-result-v1", 0), 0u);
  auto decided = store().GetResult(with_decisions->id);
  ASSERT_TRUE(decided.ok()) << decided.status();
  EXPECT_EQ(ResultContentHash(*decided), with_decisions->content_hash);
  EXPECT_EQ(ResultCanonical(*decided).rfind("gyrocal-result-v1", 0), 0u);
  EXPECT_NE(ResultCanonical(*decided).find("12:decisions-v1,1:1,"), std::string::npos);
  EXPECT_TRUE(Problems("results").empty());

  // A new result on the migrated store: a k from 3 dof, an infinite dof (stored as the REAL
  // Inf) and a metric not evaluated, judged by a guard band (v2 with the decisions trailer).
  NewResult r = decided->r;
  r.metrics = {{"bias_dph", 0.1, "deg/h", 0.01, kT0, 3.182446305284263, 3.0, true},
               {"scale_dph", 2.0, "1", 1e-4, kT0, 1.959963984540054,
                std::numeric_limits<double>::infinity(), true},
               {"nonlinearity_ppm", 40, "ppm", 0, kT0, 2, std::nullopt, false}};
  auto added = store().AddResult(r, std::nullopt, Ctx(kT0 + 1));
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_EQ(raw.Scalar("SELECT dof FROM metrics WHERE metric = 'scale_dph'"), "Inf");
  EXPECT_EQ(raw.Scalar("SELECT uncertainty_evaluated FROM metrics WHERE metric = "
                       "'nonlinearity_ppm'"),
            "0");
  EXPECT_TRUE(Problems("results").empty());
  Reopen();
  auto again = store().GetResult(added->id);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->r.metrics[1].dof, std::numeric_limits<double>::infinity());
  EXPECT_EQ(ResultContentHash(*again), added->content_hash);
  const std::string form = ResultCanonical(*again);
  EXPECT_EQ(form.rfind("gyrocal-result-v2", 0), 0u);
  EXPECT_NE(form.find("12:decisions-v1,1:1,"), std::string::npos);
}

// The new fields are part of the content hash: changing one under the store is detected,
// including lifting a row stored before migration 6 off its defaults.
TEST_P(SqliteStoreTest, EditedCoverageFactorDofOrEvaluatedFlagIsDetected) {
  const std::int64_t id = MakeResult();
  RawDb raw(dir());
  ASSERT_EQ(raw.Exec("DROP TRIGGER metrics_no_update"), SQLITE_OK);
  for (const char* edit : {"UPDATE metrics SET coverage_factor = 3", "UPDATE metrics SET dof = 4",
                           "UPDATE metrics SET uncertainty_evaluated = 0"}) {
    ASSERT_EQ(raw.Exec(edit), SQLITE_OK) << edit;
    const auto problems = Problems("results");
    ASSERT_FALSE(problems.empty()) << edit;
    EXPECT_THAT(problems[0], HasSubstr("result " + std::to_string(id) + ": stored content hash"))
        << edit;
    ASSERT_EQ(raw.Exec("UPDATE metrics SET coverage_factor = 2, dof = NULL, "
                       "uncertainty_evaluated = 1"),
              SQLITE_OK);
    EXPECT_TRUE(Problems("results").empty()) << "restored after: " << edit;
  }
}

// A store as migration 6 left it (limits in spec_limits, verdicts without decisions): its
// models' limits become revision 1, with the creator and reason of their audit entries, and
// its results keep their verdicts and hashes.
TEST_P(SqliteStoreTest, MigrationSevenMakesTheExistingLimitsRevisionOne) {
  const std::int64_t id = MakeResult();
  const std::int64_t model = store().GetDut(store().GetResult(id)->r.dut_id)->model_id;
  const DutModel before = *store().GetDutModel(model);
  // Back to the shape before migration 7.
  ReopenAfter([](RawDb& raw) {
    ASSERT_EQ(raw.Exec("INSERT INTO spec_limits SELECT model_id, metric, unit, lower_limit, "
                       "upper_limit FROM spec_limits_by_revision"),
              SQLITE_OK);
    for (const char* t : {"spec_limit_revisions", "spec_limits_by_revision"}) {
      ASSERT_EQ(raw.Exec(std::string("DROP TABLE ") + t), SQLITE_OK) << t;  // its triggers too
    }
    ASSERT_EQ(raw.Exec("DROP TRIGGER results_no_update"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("UPDATE results SET verdicts_json = (SELECT json_group_array(json_remove("
                       "v.value, '$.verdict', '$.decision_rule', '$.guard_band_multiple', "
                       "'$.expanded_uncertainty', '$.guard_band', '$.reason')) FROM "
                       "json_each(results.verdicts_json) v)"),
              SQLITE_OK);
    ASSERT_EQ(raw.Exec("CREATE TRIGGER results_no_update BEFORE UPDATE ON results BEGIN "
                       "SELECT RAISE(ABORT, 'results rows are immutable'); END"),
              SQLITE_OK);
    ASSERT_EQ(raw.Exec("ALTER TABLE results DROP COLUMN limits_revision"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("ALTER TABLE metrics DROP COLUMN verdict"), SQLITE_OK);
    ASSERT_EQ(raw.Exec("DELETE FROM schema_migrations WHERE version = 7"), SQLITE_OK);
    ASSERT_EQ(raw.Scalar("SELECT verdicts_json FROM results"),
              R"([{"lower":null,"metric":"bias_dph","pass":true,"unit":"deg/h","upper":1.0,)"
              R"("value":0.1}])");
  });
  const DutModel after = *store().GetDutModel(model);
  EXPECT_EQ(after.limits_revision, 1);
  ASSERT_EQ(after.spec_limits.size(), before.spec_limits.size());
  ASSERT_EQ(after.spec_limits.size(), 1u);
  EXPECT_EQ(after.spec_limits[0].metric, "scale_factor_ppm");
  EXPECT_EQ(after.spec_limits[0].unit, "ppm");
  EXPECT_EQ(after.spec_limits[0].lower, -50.0);
  EXPECT_EQ(after.spec_limits[0].upper, 50.0);
  EXPECT_EQ(after.spec_limits[0].rule, DecisionRule::kSimpleAcceptance);
  EXPECT_EQ(after.spec_limits[0].guard_band_multiple, 0);
  auto rev = store().GetSpecLimitRevision(model, 1);
  ASSERT_TRUE(rev.ok()) << rev.status();
  EXPECT_EQ(rev->actor, "test");  // the create_dut_model entry's (Ctx)
  EXPECT_EQ(rev->reason, "unit test");
  EXPECT_EQ(rev->created_at_us, before.created_at_us);
  // The result: no revision recorded, its verdict simple acceptance PASS, its hash intact.
  auto r = store().GetResult(id);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->r.limits_revision.has_value());
  ASSERT_EQ(r->r.verdicts.size(), 1u);
  EXPECT_FALSE(r->r.verdicts[0].decision.has_value());
  EXPECT_EQ(DecisionOf(r->r.verdicts[0]), Decision::kPass);
  EXPECT_EQ(r->r.verdicts[0].rule, DecisionRule::kSimpleAcceptance);
  EXPECT_TRUE(Problems("results").empty());
  EXPECT_TRUE(Problems("audit chain").empty());
  RawDb raw(dir());
  EXPECT_EQ(raw.Scalar("SELECT verdict FROM metrics"), "PASS");           // filled from pass
  EXPECT_NE(raw.Exec("UPDATE metrics SET verdict = 'FAIL'"), SQLITE_OK);  // immutable again
  EXPECT_NE(raw.Exec("UPDATE spec_limits_by_revision SET upper_limit = 1"), SQLITE_OK);
  EXPECT_NE(raw.Exec("DELETE FROM spec_limit_revisions"), SQLITE_OK);
  // The migrated store revises: revision 2, and revision 1 stays as it was.
  SpecLimit tighter{"scale_factor_ppm", "ppm", -20.0, 20.0, DecisionRule::kGuardBand, 1};
  auto revised = store().ReviseSpecLimits(model, {tighter}, 1, Ctx(kT0 + 5));
  ASSERT_TRUE(revised.ok()) << revised.status();
  EXPECT_EQ(revised->limits_revision, 2);
  EXPECT_EQ(store().GetSpecLimitRevision(model, 1)->spec_limits.at(0).upper, 50.0);
  // spec_limits is no longer written: it holds what it held before migration 7.
  EXPECT_EQ(raw.Scalar("SELECT group_concat(upper_limit) FROM spec_limits"), "50.0");
}

// The schema refuses a second result of a job whatever writes it; a duplicate stored before
// migration 5 (made here by lifting the trigger) is reported by Verify.
TEST_P(SqliteStoreTest, OneResultPerJobIsEnforcedByTheSchemaAndVerified) {
  const std::int64_t id = MakeResult();
  const std::int64_t dut = store().GetResult(id)->r.dut_id;
  ASSERT_TRUE(store().SubmitJob({"r1", "allan_variance", dut, "{}", 0, ""}, Ctx(kT0)).ok());
  RawDb raw(dir());
  const std::string copy =
      "INSERT INTO results(id, job_id, dut_id, summary_json, software_version, "
      "reference_certificate, verdicts_json, pass, supersedes, created_at_us, content_hash) "
      "SELECT id + %d, 1, dut_id, summary_json, software_version, reference_certificate, "
      "verdicts_json, pass, NULL, created_at_us, content_hash FROM results WHERE id = 1";
  char sql[512];
  std::snprintf(sql, sizeof sql, copy.c_str(), 10);
  ASSERT_EQ(raw.Exec(sql), SQLITE_OK);  // the job's first result
  std::snprintf(sql, sizeof sql, copy.c_str(), 11);
  std::string err;
  EXPECT_NE(raw.Exec(sql, &err), SQLITE_OK);
  EXPECT_THAT(err, HasSubstr("a job has one result"));
  ASSERT_EQ(raw.Exec("DROP TRIGGER results_one_per_job"), SQLITE_OK);
  ASSERT_EQ(raw.Exec(sql), SQLITE_OK);
  const auto problems = Problems("results");
  EXPECT_THAT(problems, ::testing::Contains(HasSubstr("job 1 has several results (11, 12)")));
}

TEST_P(SqliteStoreTest, EditedOrMissingBlobFileIsDetected) {
  MakeResult();
  const std::string path = dir() + "/blobs/" + blob_hash_.substr(0, 2) + "/" +
                           blob_hash_.substr(2, 2) + "/" + blob_hash_;
  ::chmod(path.c_str(), 0644);
  std::ofstream(path, std::ios::trunc) << "raw data of step 1";  // same size, other bytes
  auto problems = Problems("blobs");
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_THAT(problems[0], HasSubstr("blob " + blob_hash_ + ": content hash is "));
  EXPECT_EQ(store().GetBlob(blob_hash_).status().code(), StatusCode::kDataLoss);
  ASSERT_EQ(std::remove(path.c_str()), 0);
  problems = Problems("blobs");
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_THAT(problems[0], HasSubstr("blob " + blob_hash_ + ": cannot open"));
  const auto results = Problems("results");
  ASSERT_EQ(results.size(), 1u);
  EXPECT_THAT(results[0], HasSubstr("raw data blob " + blob_hash_ + " is missing"));
}

// The files of streamed blobs (docs/storage.md, "Blobs"): the temporaries in
// blobs/incoming/.
std::vector<std::string> Temporaries(const std::string& data_dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(data_dir + "/blobs/incoming", ec)) {
    out.push_back(e.path().filename().string());
  }
  return out;
}

TEST_P(SqliteStoreTest, AStreamedBlobIsAReadOnlyFileUnderItsHashWithNoTemporaryLeft) {
  auto w = store().BeginBlob();
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_TRUE((*w)->Append("streamed ").ok());
  ASSERT_EQ(Temporaries(dir()).size(), 1u);  // the bytes so far, under no blob's name
  ASSERT_TRUE((*w)->Append("bytes").ok());
  auto info = (*w)->Finish(Ctx(kT0));
  ASSERT_TRUE(info.ok()) << info.status();
  const std::string path = dir() + "/blobs/" + info->hash.substr(0, 2) + "/" +
                           info->hash.substr(2, 2) + "/" + info->hash;
  EXPECT_EQ(gyrocal::testing::ReadBytes(path), "streamed bytes");
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0222, 0u);  // read-only, as PutBlob's files
  EXPECT_TRUE(Temporaries(dir()).empty());
  {
    auto abandoned = store().BeginBlob();
    ASSERT_TRUE(abandoned.ok());
    ASSERT_TRUE((*abandoned)->Append("dropped").ok());
  }
  EXPECT_TRUE(Temporaries(dir()).empty());
}

// A full or failing disk while a blob streams: the call fails with the io map's code, the
// writer is spent (its bytes are lost: nothing later can finish them), and neither a file
// nor a row nor an audit entry is left.
TEST(SqliteBlobFaultTest, ADiskFaultSpendsTheWriterAndLeavesNothing) {
  struct Case {
    const char* call;
    int err;
    StatusCode code;
    bool at_finish;
  };
  for (const Case& c : {Case{"write", ENOSPC, StatusCode::kResourceExhausted, false},
                        Case{"write", EIO, StatusCode::kUnavailable, true},
                        Case{"fsync", EIO, StatusCode::kUnavailable, true},
                        Case{"rename", ENOSPC, StatusCode::kResourceExhausted, true}}) {
    SCOPED_TRACE(std::string(c.call) + " " + std::to_string(c.err));
    gyrocal::testing::ScratchDir dir;
    bool armed = false;
    SqliteStoreOptions o;
    o.blob_fault = [&](std::string_view call, const std::string&) {
      return armed && call == c.call ? c.err : 0;
    };
    auto store = OpenSqliteStore(dir.path(), o);
    ASSERT_TRUE(store.ok()) << store.status();
    const std::size_t audited = (*store)->ListAudit(0, 1000)->size();
    auto w = (*store)->BeginBlob();
    ASSERT_TRUE(w.ok()) << w.status();
    const std::string big(3 << 20, 'x');  // more than the writer buffers: written at once
    ASSERT_TRUE((*w)->Append("a few bytes").ok());
    armed = true;
    if (!c.at_finish) {
      EXPECT_EQ((*w)->Append(big).code(), c.code);
      EXPECT_TRUE((*w)->spent());
      EXPECT_EQ((*w)->Append("more").code(), c.code);  // spent: the first error again
    } else {
      ASSERT_TRUE((*w)->Append("the rest").ok());  // buffered: no OS write yet
    }
    const Result<BlobInfo> f = (*w)->Finish(Ctx(kT0));
    EXPECT_EQ(f.status().code(), c.code) << f.status();
    EXPECT_TRUE((*w)->spent());
    armed = false;
    EXPECT_EQ((*w)->Finish(Ctx(kT0)).status().code(), c.code);  // the bytes are gone
    EXPECT_TRUE(Temporaries(dir.path()).empty());
    EXPECT_EQ((*store)->ListAudit(0, 1000)->size(), audited);
    std::error_code ec;
    std::size_t files = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir.path() + "/blobs", ec)) {
      files += e.is_regular_file() ? 1 : 0;
    }
    EXPECT_EQ(files, 0u);
    auto report = (*store)->Verify();
    ASSERT_TRUE(report.ok());
    EXPECT_TRUE(report->ok());
  }
}

// A process that dies while a blob streams (here a child that exits without running any
// destructor, as a kill -9 would) leaves its temporary in blobs/incoming/: not a blob, no row.
// Opening the store does not touch it (it could be another process's, still streaming);
// the owner's open, remove_stale_temporaries (gyrocal serve, under its lock), removes it.
TEST_P(SqliteStoreTest, ATemporaryLeftByACrashIsNoBlobAndTheOwnersOpenRemovesIt) {
  // The default death test style forks: the child shares this test's directory.
  EXPECT_EXIT(
      {
        auto w = store().BeginBlob();
        if (!w.ok() || !(*w)->Append(std::string(3 << 20, 'y')).ok()) std::_Exit(1);
        std::_Exit(0);  // mid-write: no Finish, no destructor
      },
      ::testing::ExitedWithCode(0), "");
  ASSERT_EQ(Temporaries(dir()).size(), 1u);
  EXPECT_EQ(store().GetBlobInfo(Sha256Hex(std::string(3 << 20, 'y'))).status().code(),
            StatusCode::kNotFound);
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
  Reopen();  // a reader's open (gyrocal verify): the temporary stays
  EXPECT_EQ(Temporaries(dir()).size(), 1u);
  SqliteStoreOptions owner;
  owner.remove_stale_temporaries = true;
  auto s = OpenSqliteStore(dir(), owner);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(Temporaries(dir()).empty());
}

TEST_P(SqliteStoreTest, AMappedBlobWhoseFileChangedIsDataLoss) {
  MakeResult();
  const std::string path = dir() + "/blobs/" + blob_hash_.substr(0, 2) + "/" +
                           blob_hash_.substr(2, 2) + "/" + blob_hash_;
  ASSERT_TRUE(store().MapBlob(blob_hash_).ok());
  ::chmod(path.c_str(), 0644);
  std::ofstream(path, std::ios::trunc) << "raw data of step 1";  // same size, other bytes
  auto m = store().MapBlob(blob_hash_);
  EXPECT_EQ(m.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(m.status().message(), HasSubstr("does not match its hash"));
  std::ofstream(path, std::ios::trunc) << "short";
  EXPECT_THAT(store().MapBlob(blob_hash_).status().message(), HasSubstr("the file has 5 bytes"));
  ASSERT_EQ(std::remove(path.c_str()), 0);
  EXPECT_EQ(store().MapBlob(blob_hash_).status().code(), StatusCode::kDataLoss);
}

// Writes from many threads share transactions (group commit, sqlite_store_impl.h): every
// successful call is stored with its audit entry, a failing call leaves no trace and does
// not disturb the calls committed with it, and the audit chain stays intact.
TEST_P(SqliteStoreTest, ConcurrentWritesCommitTogetherAndStayChained) {
  const std::int64_t dut = MakeDut();
  constexpr int kThreads = 16, kPerThread = 20;
  std::atomic<int> ok{0}, not_found{0};
  std::vector<std::thread> ts;
  for (int t = 0; t < kThreads; ++t) {
    ts.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        if (i % 4 == 3) {  // fails after its first insert: a result with a missing blob
          NewResult r;
          r.dut_id = dut;
          r.raw_blob_hashes = {std::string(64, 'a')};
          const Status s = store().AddResult(r, std::nullopt, Ctx(kT0 + t * 1000 + i)).status();
          if (s.code() == StatusCode::kNotFound) not_found++;
          continue;
        }
        NewJob j;
        j.request_id = "c-" + std::to_string(t) + "-" + std::to_string(i);
        j.job_type = "allan_variance";
        j.dut_id = dut;
        if (store().SubmitJob(j, Ctx(kT0 + t * 1000 + i)).ok()) ok++;
      }
    });
  }
  for (std::thread& t : ts) t.join();
  EXPECT_EQ(ok.load(), kThreads * kPerThread * 3 / 4);
  EXPECT_EQ(not_found.load(), kThreads * kPerThread / 4);
  JobFilter f;
  f.limit = 1000;
  auto jobs = store().ListJobs(f);
  ASSERT_TRUE(jobs.ok()) << jobs.status();
  EXPECT_EQ(static_cast<int>(jobs->size()), ok.load());
  for (const Job& j : *jobs) EXPECT_EQ(j.dut_id, dut);
  EXPECT_EQ(store().GetResult(1).status().code(), StatusCode::kNotFound);  // rolled back
  auto audit = store().ListAudit(0, 10000);
  ASSERT_TRUE(audit.ok()) << audit.status();
  int submits = 0;
  for (const AuditEntry& e : *audit) submits += e.action == "submit_job";
  EXPECT_EQ(submits, ok.load());
  auto report = store().Verify();
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->ok());
}

}  // namespace
}  // namespace gyrocal::storage::testing
