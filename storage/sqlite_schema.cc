// The SQLite schema as versioned migrations (docs/storage.md). Add-only: a released
// migration is never edited; a change is a new entry at the end of kMigrations.
#include "sqlite_schema.h"

namespace gyrocal::storage::internal {

namespace {

constexpr const char* kMigration1 = R"sql(
CREATE TABLE dut_models (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  name TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL,
  channels INTEGER NOT NULL CHECK (channels >= 1),
  created_at_us INTEGER NOT NULL
);
CREATE TABLE spec_limits (
  model_id INTEGER NOT NULL REFERENCES dut_models(id),
  metric TEXT NOT NULL,
  unit TEXT NOT NULL,
  lower_limit REAL,
  upper_limit REAL,
  PRIMARY KEY (model_id, metric)
);
CREATE TABLE duts (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  model_id INTEGER NOT NULL REFERENCES dut_models(id),
  serial TEXT NOT NULL,
  created_at_us INTEGER NOT NULL,
  UNIQUE (model_id, serial)
);
CREATE TABLE stations (
  id TEXT PRIMARY KEY,
  kind TEXT NOT NULL,
  endpoint TEXT NOT NULL,
  capabilities_json TEXT NOT NULL CHECK (json_valid(capabilities_json)),
  created_at_us INTEGER NOT NULL
);
CREATE TABLE station_job_types (
  station_id TEXT NOT NULL REFERENCES stations(id),
  job_type TEXT NOT NULL,
  PRIMARY KEY (station_id, job_type)
);
CREATE INDEX station_job_types_by_type ON station_job_types(job_type, station_id);
CREATE TABLE reference_standards (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  station_id TEXT NOT NULL REFERENCES stations(id),
  certificate_number TEXT NOT NULL UNIQUE,
  issuer TEXT NOT NULL,
  calibrated_on_us INTEGER NOT NULL,
  due_on_us INTEGER NOT NULL,
  uncertainty_json TEXT NOT NULL CHECK (json_valid(uncertainty_json)),
  created_at_us INTEGER NOT NULL,
  CHECK (due_on_us > calibrated_on_us)
);
CREATE INDEX reference_standards_by_station
  ON reference_standards(station_id, calibrated_on_us);
CREATE TABLE blobs (
  hash TEXT PRIMARY KEY CHECK (length(hash) = 64),
  size_bytes INTEGER NOT NULL CHECK (size_bytes >= 0),
  created_at_us INTEGER NOT NULL
);
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  request_id TEXT NOT NULL UNIQUE,
  job_type TEXT NOT NULL,
  dut_id INTEGER NOT NULL REFERENCES duts(id),
  parameters_json TEXT NOT NULL CHECK (json_valid(parameters_json)),
  priority INTEGER NOT NULL,
  plan_id TEXT,
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'analyzing', 'completed',
                                       'failed', 'cancelled', 'interrupted')),
  station_id TEXT REFERENCES stations(id),
  attempts INTEGER NOT NULL DEFAULT 0,
  lease_owner TEXT,
  lease_expires_at_us INTEGER,
  epoch INTEGER NOT NULL DEFAULT 0,
  submitted_by TEXT NOT NULL,
  submitted_at_us INTEGER NOT NULL,
  updated_at_us INTEGER NOT NULL,
  cancel_requested_at_us INTEGER,
  message TEXT NOT NULL DEFAULT ''
);
CREATE INDEX jobs_claim_order ON jobs(state, priority DESC, submitted_at_us, id);
CREATE INDEX jobs_by_station ON jobs(station_id, state);
CREATE INDEX jobs_by_plan ON jobs(plan_id);
CREATE TABLE job_steps (
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  step_index INTEGER NOT NULL CHECK (step_index >= 0),
  state TEXT NOT NULL CHECK (state IN ('pending', 'running', 'done', 'failed')),
  raw_blob_hash TEXT REFERENCES blobs(hash),
  message TEXT NOT NULL DEFAULT '',
  updated_at_us INTEGER NOT NULL,
  PRIMARY KEY (job_id, step_index)
);
CREATE TABLE results (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id INTEGER REFERENCES jobs(id),
  dut_id INTEGER NOT NULL REFERENCES duts(id),
  summary_json TEXT NOT NULL CHECK (json_valid(summary_json)),
  software_version TEXT NOT NULL,
  reference_certificate TEXT NOT NULL,
  verdicts_json TEXT NOT NULL CHECK (json_valid(verdicts_json)),
  pass INTEGER NOT NULL CHECK (pass IN (0, 1)),
  supersedes INTEGER REFERENCES results(id),
  created_at_us INTEGER NOT NULL,
  content_hash TEXT NOT NULL
);
CREATE INDEX results_by_job ON results(job_id);
CREATE INDEX results_by_dut ON results(dut_id, created_at_us);
CREATE TABLE result_blobs (
  result_id INTEGER NOT NULL REFERENCES results(id),
  position INTEGER NOT NULL,
  blob_hash TEXT NOT NULL REFERENCES blobs(hash),
  PRIMARY KEY (result_id, position)
);
CREATE TABLE metrics (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  result_id INTEGER NOT NULL REFERENCES results(id),
  dut_id INTEGER NOT NULL REFERENCES duts(id),
  model_id INTEGER NOT NULL REFERENCES dut_models(id),
  metric TEXT NOT NULL,
  value REAL NOT NULL,
  unit TEXT NOT NULL,
  uncertainty REAL NOT NULL,
  measured_at_us INTEGER NOT NULL
);
CREATE INDEX metrics_trend ON metrics(model_id, metric, measured_at_us);
CREATE INDEX metrics_by_result ON metrics(result_id);
CREATE TABLE audit_log (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  at_us INTEGER NOT NULL,
  actor TEXT NOT NULL,
  action TEXT NOT NULL,
  entity_type TEXT NOT NULL,
  entity_id TEXT NOT NULL,
  reason TEXT NOT NULL,
  details_json TEXT NOT NULL,
  prev_hash TEXT NOT NULL,
  entry_hash TEXT NOT NULL UNIQUE
);
CREATE INDEX audit_by_entity ON audit_log(entity_type, entity_id);
)sql";

// Each metric row carries its verdict (NULL: no limit applied) so a trend query needs no
// JSON per point. Existing rows are filled from their result's verdicts; the update
// trigger is lifted only inside this migration's transaction.
constexpr const char* kMigration2 = R"sql(
ALTER TABLE metrics ADD COLUMN pass INTEGER CHECK (pass IN (0, 1));
DROP TRIGGER metrics_no_update;
UPDATE metrics SET pass = (
  SELECT json_extract(v.value, '$.pass') FROM results r, json_each(r.verdicts_json) v
  WHERE r.id = metrics.result_id AND json_extract(v.value, '$.metric') = metrics.metric LIMIT 1);
CREATE TRIGGER metrics_no_update BEFORE UPDATE ON metrics
  BEGIN SELECT RAISE(ABORT, 'metrics rows are immutable'); END;
)sql";

// A model's manufacturer, display name and named channels (docs/storage.md). Models stored
// before this migration keep '' and no channel rows: they are read with the count only.
constexpr const char* kMigration3 = R"sql(
ALTER TABLE dut_models ADD COLUMN manufacturer TEXT NOT NULL DEFAULT '';
ALTER TABLE dut_models ADD COLUMN display_name TEXT NOT NULL DEFAULT '';
CREATE TABLE dut_model_channels (
  model_id INTEGER NOT NULL REFERENCES dut_models(id),
  position INTEGER NOT NULL CHECK (position >= 0),
  name TEXT NOT NULL,
  unit TEXT NOT NULL,
  PRIMARY KEY (model_id, position),
  UNIQUE (model_id, name)
);
)sql";

// A DUT runs one job at a time: the claim looks up the DUT's active job.
constexpr const char* kMigration4 = R"sql(
CREATE INDEX jobs_by_dut ON jobs(dut_id, state);
)sql";

// Exactly-once results: a job has at most one result that supersedes none (a correction
// names the result it supersedes). A trigger rather than a unique index, so that a store
// already holding a duplicate (written before this migration) still migrates; gyrocal verify
// reports such duplicates.
constexpr const char* kMigration5 = R"sql(
CREATE TRIGGER results_one_per_job BEFORE INSERT ON results
WHEN NEW.job_id IS NOT NULL AND NEW.supersedes IS NULL AND EXISTS (
  SELECT 1 FROM results WHERE job_id = NEW.job_id AND supersedes IS NULL)
BEGIN SELECT RAISE(ABORT, 'a job has one result; a correction supersedes it'); END;
)sql";

// A metric's uncertainty states its coverage factor and effective degrees of freedom, and
// whether it was evaluated at all (docs/storage.md, "metrics"). Rows stored before read NULL
// for both numbers (k = 2, dof unknown) and 1 for evaluated, which is how they were meant;
// their content hashes do not change (the canonical form adds these fields only when they
// differ from those defaults). Adding columns fires no UPDATE trigger.
constexpr const char* kMigration6 = R"sql(
ALTER TABLE metrics ADD COLUMN coverage_factor REAL CHECK (coverage_factor > 0);
ALTER TABLE metrics ADD COLUMN dof REAL CHECK (dof > 0);
ALTER TABLE metrics ADD COLUMN uncertainty_evaluated INTEGER NOT NULL DEFAULT 1
  CHECK (uncertainty_evaluated IN (0, 1));
)sql";

// Spec limits by revision, each with its decision rule (docs/storage.md "Spec limit
// revisions"): a model's limits are replaced by a new revision, never edited, so that every
// result keeps the limits it was judged against (results.limits_revision). The limits of
// every existing model become its revision 1, by the actor and reason of its
// create_dut_model audit entry; spec_limits is left as it was and is no longer written or
// read. metrics.verdict states the decision in full (metrics.pass is 1 for PASS and
// CONDITIONAL_PASS); existing rows, all simple acceptance, are filled from their pass, the
// update trigger lifted only inside this migration's transaction as in migration 2.
constexpr const char* kMigration7 = R"sql(
CREATE TABLE spec_limit_revisions (
  model_id INTEGER NOT NULL REFERENCES dut_models(id),
  revision INTEGER NOT NULL CHECK (revision >= 1),
  created_at_us INTEGER NOT NULL,
  actor TEXT NOT NULL,
  reason TEXT NOT NULL,
  PRIMARY KEY (model_id, revision)
);
CREATE TABLE spec_limits_by_revision (
  model_id INTEGER NOT NULL,
  revision INTEGER NOT NULL,
  metric TEXT NOT NULL,
  unit TEXT NOT NULL,
  lower_limit REAL,
  upper_limit REAL,
  decision_rule TEXT NOT NULL CHECK (decision_rule IN ('simple_acceptance', 'guard_band')),
  guard_band_multiple REAL NOT NULL DEFAULT 0,
  CHECK ((decision_rule = 'simple_acceptance' AND guard_band_multiple = 0) OR
         (decision_rule = 'guard_band' AND guard_band_multiple > 0)),
  PRIMARY KEY (model_id, revision, metric),
  FOREIGN KEY (model_id, revision) REFERENCES spec_limit_revisions(model_id, revision)
);
INSERT INTO spec_limit_revisions(model_id, revision, created_at_us, actor, reason)
  SELECT m.id, 1, m.created_at_us,
    coalesce((SELECT a.actor FROM audit_log a WHERE a.action = 'create_dut_model' AND
              a.entity_type = 'dut_model' AND a.entity_id = CAST(m.id AS TEXT)
              ORDER BY a.id LIMIT 1), ''),
    coalesce((SELECT a.reason FROM audit_log a WHERE a.action = 'create_dut_model' AND
              a.entity_type = 'dut_model' AND a.entity_id = CAST(m.id AS TEXT)
              ORDER BY a.id LIMIT 1), '')
  FROM dut_models m;
INSERT INTO spec_limits_by_revision(model_id, revision, metric, unit, lower_limit,
                                    upper_limit, decision_rule, guard_band_multiple)
  SELECT model_id, 1, metric, unit, lower_limit, upper_limit, 'simple_acceptance', 0
  FROM spec_limits;
ALTER TABLE results ADD COLUMN limits_revision INTEGER CHECK (limits_revision >= 1);
ALTER TABLE metrics ADD COLUMN verdict TEXT CHECK (verdict IN ('PASS', 'FAIL',
  'CONDITIONAL_PASS', 'CONDITIONAL_FAIL', 'NOT_EVALUATED'));
DROP TRIGGER metrics_no_update;
UPDATE metrics SET verdict = CASE pass WHEN 1 THEN 'PASS' WHEN 0 THEN 'FAIL' END;
CREATE TRIGGER metrics_no_update BEFORE UPDATE ON metrics
  BEGIN SELECT RAISE(ABORT, 'metrics rows are immutable'); END;
)sql";

// The immutability triggers of `table`: a BEFORE UPDATE and a BEFORE DELETE that abort.
std::string ImmutabilityTriggers(const char* table) {
  std::string out;
  for (const char* op : {"UPDATE", "DELETE"}) {
    out += std::string("CREATE TRIGGER ") + table + "_no_" + (op[0] == 'U' ? "update" : "delete") +
           " BEFORE " + op + " ON " + table + " BEGIN SELECT RAISE(ABORT, '" + table +
           " rows are immutable'); END;\n";
  }
  return out;
}

// A model's noise per channel (docs/storage.md): the terms the multi-position fit turns into
// the covariance of its stop means. Models stored before have no rows: no noise model.
constexpr const char* kMigration8 = R"sql(
CREATE TABLE dut_model_noise (
  model_id INTEGER NOT NULL REFERENCES dut_models(id),
  position INTEGER NOT NULL CHECK (position >= 0),
  channel TEXT NOT NULL,
  white REAL NOT NULL CHECK (white >= 0),
  white_unit TEXT NOT NULL,
  bias_instability REAL NOT NULL CHECK (bias_instability >= 0),
  bias_instability_unit TEXT NOT NULL,
  correlation_time_s REAL NOT NULL CHECK (correlation_time_s >= 0),
  rate_random_walk REAL NOT NULL CHECK (rate_random_walk >= 0),
  rate_random_walk_unit TEXT NOT NULL,
  PRIMARY KEY (model_id, position),
  UNIQUE (model_id, channel)
);
)sql";

}  // namespace

const std::vector<Migration>& Migrations() {
  static const std::vector<Migration> kMigrations = [] {
    std::vector<Migration> m;
    std::string one = kMigration1;
    // The immutability triggers: the same pair for each append-only table.
    for (const char* table : {"results", "result_blobs", "metrics", "blobs", "audit_log"}) {
      one += ImmutabilityTriggers(table);
    }
    m.push_back({1, "initial schema", std::move(one)});
    m.push_back({2, "metric verdicts", kMigration2});
    m.push_back({3, "model manufacturer, display name and channels", kMigration3});
    m.push_back({4, "jobs by DUT", kMigration4});
    m.push_back({5, "one result per job", kMigration5});
    m.push_back({6, "metric coverage factor, dof and evaluated", kMigration6});
    // Versions increase but need not be contiguous: SqliteStore::Migrate applies each one
    // the database has not recorded.
    m.push_back({7, "spec limit revisions and decision rules",
                 std::string(kMigration7) + ImmutabilityTriggers("spec_limit_revisions") +
                     ImmutabilityTriggers("spec_limits_by_revision")});
    m.push_back({8, "model noise per channel", kMigration8});
    return m;
  }();
  return kMigrations;
}

}  // namespace gyrocal::storage::internal
