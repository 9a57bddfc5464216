// SqliteStore: open and migrate, the audit append, models, DUTs, stations and reference
// standards.
#include "sqlite_store_impl.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "gyrocal/io/os_error.h"
#include "gyrocal/storage/canonical.h"
#include "gyrocal/storage/sqlite_store.h"
#include "sqlite_schema.h"

namespace gyrocal::storage {

std::string SqliteDbPath(const std::string& data_dir) { return data_dir + "/gyrocal.db"; }

Result<std::unique_ptr<Store>> OpenSqliteStore(const std::string& data_dir,
                                               SqliteStoreOptions options) {
  if (data_dir.empty()) return InvalidArgumentError("data directory: empty path");
  if (::mkdir(data_dir.c_str(), 0755) != 0 && errno != EEXIST) {
    return io::ErrnoError(errno, "create data directory", data_dir);
  }
  GYROCAL_ASSIGN_OR_RETURN(std::unique_ptr<internal::Db> db,
                           internal::Db::Open(SqliteDbPath(data_dir)));
  auto store = std::make_unique<internal::SqliteStore>(data_dir, std::move(db));
  store->set_blob_fault(std::move(options.blob_fault));
  GYROCAL_RETURN_IF_ERROR(store->Migrate());
  if (options.remove_stale_temporaries) GYROCAL_RETURN_IF_ERROR(store->RemoveStaleTemporaries());
  return std::unique_ptr<Store>(std::move(store));
}

namespace internal {

using nlohmann::json;

Status SqliteStore::Migrate() {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_RETURN_IF_ERROR(
      db_->Exec("CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, "
                "name TEXT NOT NULL)"));
  // Every migration the database has not recorded is applied, in order. The versions are
  // increasing but not necessarily contiguous (a version may be appended after a later one
  // was released on another branch), so neither the count nor the maximum is "the" version.
  const auto& all = Migrations();
  std::set<std::int64_t> applied;
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT version FROM schema_migrations"));
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      applied.insert(q->Int(0));
    }
  }
  for (const std::int64_t v : applied) {
    const bool known =
        std::any_of(all.begin(), all.end(), [v](const Migration& m) { return m.version == v; });
    if (!known) {
      return FailedPreconditionError("database schema version " + std::to_string(v) +
                                     " is not known to this gyrocal (it knows up to " +
                                     std::to_string(all.back().version) +
                                     "): a newer one wrote it");
    }
  }
  for (const Migration& m : all) {
    if (applied.count(m.version) != 0) continue;
    GYROCAL_RETURN_IF_ERROR(db_->Exec("BEGIN IMMEDIATE"));
    Status s = db_->ExecScript(m.sql);
    if (s.ok()) {
      GYROCAL_ASSIGN_OR_RETURN(auto ins, db_->Prepare("INSERT INTO schema_migrations(version, "
                                                      "name) VALUES (?, ?)"));
      s = ins->Bind(1, m.version).Bind(2, m.name).Run();
    }
    if (s.ok()) s = db_->Exec("COMMIT");
    if (!s.ok()) {
      (void)db_->Exec("ROLLBACK");
      return s.WithContext("migration " + std::to_string(m.version));
    }
  }
  return Status::Ok();
}

void SqliteStore::RunWrite(PendingWrite* w) {
  // At most this many bodies share one transaction (bounds the latency of the last one).
  constexpr std::size_t kMaxBatch = 64;
  std::unique_lock<std::mutex> q(queue_mu_);
  queue_.push_back(w);
  while (!w->done) {
    if (committing_) {
      queue_cv_.wait(q);
      continue;
    }
    committing_ = true;
    const std::size_t n = std::min(queue_.size(), kMaxBatch);
    std::vector<PendingWrite*> batch(queue_.begin(), queue_.begin() + static_cast<long>(n));
    queue_.erase(queue_.begin(), queue_.begin() + static_cast<long>(n));
    q.unlock();
    CommitBatch(batch);
    q.lock();
    for (PendingWrite* p : batch) p->done = true;
    committing_ = false;
    queue_cv_.notify_all();
  }
}

void SqliteStore::CommitBatch(const std::vector<PendingWrite*>& batch) {
  std::lock_guard<std::mutex> lock(mu_);
  if (Status s = db_->Exec("BEGIN IMMEDIATE"); !s.ok()) {
    for (PendingWrite* p : batch) p->status = s;
    return;
  }
  std::vector<PendingWrite*> applied;
  for (std::size_t i = 0; i < batch.size(); ++i) {
    PendingWrite* p = batch[i];
    p->status = db_->Exec("SAVEPOINT store_write");
    if (p->status.ok()) {
      try {
        p->status = p->run();
      } catch (const std::exception& e) {
        p->status = InternalError(std::string("store write: ") + e.what());
      } catch (...) {
        p->status = InternalError("store write: unknown exception");
      }
      if (!p->status.ok()) (void)db_->Exec("ROLLBACK TO store_write");
      if (Status r = db_->Exec("RELEASE store_write"); !r.ok() && p->status.ok()) p->status = r;
    }
    if (sqlite3_get_autocommit(db_->raw()) != 0) {
      // SQLite rolled the whole transaction back (I/O error, out of memory, ...): nothing
      // of this batch is stored.
      const Status lost =
          UnavailableError("write transaction rolled back: " +
                           (p->status.ok() ? std::string("unknown reason") : p->status.message()));
      for (PendingWrite* a : applied) a->status = lost;
      if (p->status.ok()) p->status = lost;
      for (std::size_t k = i + 1; k < batch.size(); ++k) batch[k]->status = lost;
      return;
    }
    if (p->status.ok()) applied.push_back(p);
  }
  if (Status c = db_->Exec("COMMIT"); !c.ok()) {
    (void)db_->Exec("ROLLBACK");
    for (PendingWrite* a : applied) a->status = c;
  }
}

Status SqliteStore::Audit(std::string_view action, std::string_view entity_type,
                          std::string_view entity_id, std::string details_json,
                          const Context& ctx) {
  AuditEntry e;
  e.at_us = ctx.now_us;
  e.actor = ctx.actor;
  e.action = action;
  e.entity_type = entity_type;
  e.entity_id = entity_id;
  e.reason = ctx.reason;
  e.details_json = std::move(details_json);
  {
    GYROCAL_ASSIGN_OR_RETURN(auto last, db_->Prepare("SELECT id, entry_hash FROM audit_log "
                                                     "ORDER BY id DESC LIMIT 1"));
    GYROCAL_ASSIGN_OR_RETURN(const bool row, last->Step());
    // Ids are dense (rows are never deleted; a rolled-back insert takes its id with it),
    // so the id is known before the insert and can be part of the hash.
    e.id = row ? last->Int(0) + 1 : 1;
    e.prev_hash = row ? last->Text(1) : std::string(kGenesisHash);
  }
  e.entry_hash = AuditEntryHash(e);
  GYROCAL_ASSIGN_OR_RETURN(
      auto ins, db_->Prepare("INSERT INTO audit_log(id, at_us, actor, action, entity_type, "
                             "entity_id, reason, details_json, prev_hash, entry_hash) VALUES "
                             "(?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"));
  return ins->Bind(1, e.id)
      .Bind(2, e.at_us)
      .Bind(3, e.actor)
      .Bind(4, e.action)
      .Bind(5, e.entity_type)
      .Bind(6, e.entity_id)
      .Bind(7, e.reason)
      .Bind(8, e.details_json)
      .Bind(9, e.prev_hash)
      .Bind(10, e.entry_hash)
      .Run();
}

// --- DUT models and DUTs ---

namespace {

// The channel count of `model` after checking its channel list (names [a-z0-9_]{1,32},
// unique; units non-empty, at most 32 characters). A list overrides a zero count.
Result<int> CheckChannels(const DutModel& model) {
  constexpr std::size_t kMaxChannelText = 32;
  const auto& list = model.channel_list;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string field = "model.channels[" + std::to_string(i) + "]";
    const std::string& name = list[i].name;
    const bool name_ok = !name.empty() && name.size() <= kMaxChannelText &&
                         std::all_of(name.begin(), name.end(), [](char c) {
                           return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
                         });
    if (!name_ok) {
      return InvalidArgumentError(field + ".name: must match [a-z0-9_]{1,32}, got '" + name + "'");
    }
    for (std::size_t k = 0; k < i; ++k) {
      if (list[k].name == name) {
        return InvalidArgumentError(field + ".name: '" + name + "' is also channels[" +
                                    std::to_string(k) + "]");
      }
    }
    if (list[i].unit.empty()) return InvalidArgumentError(field + ".unit: must not be empty");
    if (list[i].unit.size() > kMaxChannelText) {
      return InvalidArgumentError(field + ".unit: at most 32 characters");
    }
  }
  if (list.empty()) {
    if (model.channels < 1) return InvalidArgumentError("model.channels: must be >= 1");
    return model.channels;
  }
  const int n = static_cast<int>(list.size());
  if (model.channels != 0 && model.channels != n) {
    return InvalidArgumentError("model.channels: " + std::to_string(model.channels) +
                                " but the channel list has " + std::to_string(n));
  }
  return n;
}

// The noise model's entries (migration 8): each names a channel of the model, at most once;
// every term finite and >= 0, at least one positive, a positive one with its unit. The
// units themselves are the server's to check (they depend on the channel's quantity).
Status CheckNoiseModel(const DutModel& model) {
  const auto& list = model.noise_model;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string field = "model.noise_model.channels[" + std::to_string(i) + "]";
    const ChannelNoise& n = list[i];
    const bool known = std::any_of(model.channel_list.begin(), model.channel_list.end(),
                                   [&](const DutChannel& c) { return c.name == n.channel; });
    if (!known) {
      return InvalidArgumentError(field + ".channel: '" + n.channel +
                                  "' is not a channel of the model");
    }
    for (std::size_t k = 0; k < i; ++k) {
      if (list[k].channel == n.channel) {
        return InvalidArgumentError(field + ".channel: '" + n.channel + "' is also channels[" +
                                    std::to_string(k) + "]");
      }
    }
    const std::pair<double, const std::string*> terms[] = {
        {n.white, &n.white_unit},
        {n.bias_instability, &n.bias_instability_unit},
        {n.rate_random_walk, &n.rate_random_walk_unit}};
    const char* names[] = {"white", "bias_instability", "rate_random_walk"};
    bool any = false;
    for (int t = 0; t < 3; ++t) {
      const auto& [v, unit] = terms[t];
      if (!std::isfinite(v) || v < 0) {
        return InvalidArgumentError(field + "." + names[t] + ": must be finite and >= 0");
      }
      if (v > 0 && unit->empty()) {
        return InvalidArgumentError(field + "." + names[t] + ".unit: must not be empty");
      }
      any = any || v > 0;
    }
    if (!any) return InvalidArgumentError(field + ": states no noise term (all are 0)");
    if (!std::isfinite(n.correlation_time_s) || n.correlation_time_s < 0) {
      return InvalidArgumentError(field + ".correlation_time_s: must be finite and >= 0");
    }
  }
  return Status();
}

// The spec limits of a model or revision, checked (Store::CreateDutModel), as the audit
// entry's JSON.
Result<json> CheckedLimits(const std::vector<SpecLimit>& spec_limits) {
  json limits = json::array();
  for (std::size_t i = 0; i < spec_limits.size(); ++i) {
    const SpecLimit& l = spec_limits[i];
    if (l.metric.empty()) return InvalidArgumentError("spec_limits.metric: must not be empty");
    if ((l.lower && !std::isfinite(*l.lower)) || (l.upper && !std::isfinite(*l.upper))) {
      return InvalidArgumentError("spec_limits[" + l.metric + "]: limits must be finite");
    }
    if (l.lower && l.upper && *l.lower > *l.upper) {
      return InvalidArgumentError("spec_limits[" + l.metric + "]: lower > upper");
    }
    const bool guard = l.rule == DecisionRule::kGuardBand;
    if (guard && !(std::isfinite(l.guard_band_multiple) && l.guard_band_multiple > 0)) {
      return InvalidArgumentError("spec_limits[" + l.metric +
                                  "]: a guard band's multiple must be finite and > 0");
    }
    if (!guard && l.guard_band_multiple != 0) {
      return InvalidArgumentError("spec_limits[" + l.metric +
                                  "]: a guard band multiple needs the guard_band rule");
    }
    for (std::size_t k = 0; k < i; ++k) {
      if (spec_limits[k].metric == l.metric) {
        return InvalidArgumentError("spec_limits: metric '" + l.metric + "' given twice");
      }
    }
    json j = {{"metric", l.metric},
              {"unit", l.unit},
              {"lower", l.lower ? json(*l.lower) : json()},
              {"upper", l.upper ? json(*l.upper) : json()},
              {"decision_rule", DecisionRuleName(l.rule)}};
    if (guard) j["guard_band_multiple"] = l.guard_band_multiple;
    limits.push_back(std::move(j));
  }
  return limits;
}

}  // namespace

Status SqliteStore::InsertSpecLimitRevision(std::int64_t model_id, std::int64_t revision,
                                            const std::vector<SpecLimit>& limits,
                                            const Context& ctx) {
  GYROCAL_ASSIGN_OR_RETURN(auto rev, db_->Prepare("INSERT INTO spec_limit_revisions(model_id, "
                                                  "revision, created_at_us, actor, reason) "
                                                  "VALUES (?,?,?,?,?)"));
  GYROCAL_RETURN_IF_ERROR(rev->Bind(1, model_id)
                              .Bind(2, revision)
                              .Bind(3, ctx.now_us)
                              .Bind(4, ctx.actor)
                              .Bind(5, ctx.reason)
                              .Run());
  for (const SpecLimit& l : limits) {
    GYROCAL_ASSIGN_OR_RETURN(
        auto li, db_->Prepare("INSERT INTO spec_limits_by_revision(model_id, revision, metric, "
                              "unit, lower_limit, upper_limit, decision_rule, "
                              "guard_band_multiple) VALUES (?,?,?,?,?,?,?,?)"));
    GYROCAL_RETURN_IF_ERROR(li->Bind(1, model_id)
                                .Bind(2, revision)
                                .Bind(3, l.metric)
                                .Bind(4, l.unit)
                                .Bind(5, l.lower)
                                .Bind(6, l.upper)
                                .Bind(7, DecisionRuleName(l.rule))
                                .Bind(8, l.guard_band_multiple)
                                .Run());
  }
  return Status::Ok();
}

Result<DutModel> SqliteStore::CreateDutModel(const DutModel& model, const Context& ctx) {
  if (model.name.empty()) return InvalidArgumentError("model.name: must not be empty");
  if (model.kind.empty()) return InvalidArgumentError("model.kind: must not be empty");
  GYROCAL_ASSIGN_OR_RETURN(const int channels, CheckChannels(model));
  json channel_list = json::array();
  for (const DutChannel& c : model.channel_list) {
    channel_list.push_back({{"name", c.name}, {"unit", c.unit}});
  }
  GYROCAL_RETURN_IF_ERROR(CheckNoiseModel(model));
  json noise = json::array();
  for (const ChannelNoise& n : model.noise_model) {
    noise.push_back({{"channel", n.channel},
                     {"white", n.white},
                     {"white_unit", n.white_unit},
                     {"bias_instability", n.bias_instability},
                     {"bias_instability_unit", n.bias_instability_unit},
                     {"correlation_time_s", n.correlation_time_s},
                     {"rate_random_walk", n.rate_random_walk},
                     {"rate_random_walk_unit", n.rate_random_walk_unit}});
  }
  GYROCAL_ASSIGN_OR_RETURN(const json limits, CheckedLimits(model.spec_limits));
  return Write([&]() -> Result<DutModel> {
    GYROCAL_ASSIGN_OR_RETURN(auto ins, db_->Prepare("INSERT INTO dut_models(name, kind, "
                                                    "channels, created_at_us, manufacturer, "
                                                    "display_name) VALUES (?,?,?,?,?,?)"));
    Status s = ins->Bind(1, model.name)
                   .Bind(2, model.kind)
                   .Bind(3, channels)
                   .Bind(4, ctx.now_us)
                   .Bind(5, model.manufacturer)
                   .Bind(6, model.display_name)
                   .Run();
    if (s.code() == StatusCode::kAlreadyExists) {
      return AlreadyExistsError("DUT model '" + model.name + "' already exists");
    }
    GYROCAL_RETURN_IF_ERROR(s);
    const std::int64_t id = db_->LastInsertId();
    for (std::size_t i = 0; i < model.channel_list.size(); ++i) {
      GYROCAL_ASSIGN_OR_RETURN(auto ci, db_->Prepare("INSERT INTO dut_model_channels(model_id, "
                                                     "position, name, unit) VALUES (?,?,?,?)"));
      const DutChannel& c = model.channel_list[i];
      GYROCAL_RETURN_IF_ERROR(ci->Bind(1, id)
                                  .Bind(2, static_cast<std::int64_t>(i))
                                  .Bind(3, c.name)
                                  .Bind(4, c.unit)
                                  .Run());
    }
    for (std::size_t i = 0; i < model.noise_model.size(); ++i) {
      GYROCAL_ASSIGN_OR_RETURN(
          auto ni, db_->Prepare("INSERT INTO dut_model_noise(model_id, position, channel, white, "
                                "white_unit, bias_instability, bias_instability_unit, "
                                "correlation_time_s, rate_random_walk, rate_random_walk_unit) "
                                "VALUES (?,?,?,?,?,?,?,?,?,?)"));
      const ChannelNoise& n = model.noise_model[i];
      GYROCAL_RETURN_IF_ERROR(ni->Bind(1, id)
                                  .Bind(2, static_cast<std::int64_t>(i))
                                  .Bind(3, n.channel)
                                  .Bind(4, n.white)
                                  .Bind(5, n.white_unit)
                                  .Bind(6, n.bias_instability)
                                  .Bind(7, n.bias_instability_unit)
                                  .Bind(8, n.correlation_time_s)
                                  .Bind(9, n.rate_random_walk)
                                  .Bind(10, n.rate_random_walk_unit)
                                  .Run());
    }
    // The limits given at creation are revision 1 (migration 7: spec_limits is not written).
    GYROCAL_RETURN_IF_ERROR(InsertSpecLimitRevision(id, 1, model.spec_limits, ctx));
    GYROCAL_RETURN_IF_ERROR(Audit("create_dut_model", "dut_model", std::to_string(id),
                                  json{{"name", model.name},
                                       {"kind", model.kind},
                                       {"manufacturer", model.manufacturer},
                                       {"display_name", model.display_name},
                                       {"channels", channels},
                                       {"channel_list", channel_list},
                                       {"spec_limits", limits},
                                       {"noise_model", noise},
                                       {"limits_revision", 1}}
                                      .dump(-1, ' ', false, json::error_handler_t::replace),
                                  ctx));
    return LoadModel(id);
  });
}

Result<DutModel> SqliteStore::ReviseSpecLimits(std::int64_t model_id,
                                               const std::vector<SpecLimit>& spec_limits,
                                               std::int64_t base_revision, const Context& ctx) {
  if (ctx.reason.empty()) {
    return InvalidArgumentError("reason: a revision of the spec limits must say why");
  }
  GYROCAL_ASSIGN_OR_RETURN(const json limits, CheckedLimits(spec_limits));
  return Write([&]() -> Result<DutModel> {
    GYROCAL_ASSIGN_OR_RETURN(const DutModel before, LoadModel(model_id));
    if (base_revision != 0 && base_revision != before.limits_revision) {
      return FailedPreconditionError(
          "model '" + before.name + "': the spec limits are at revision " +
          std::to_string(before.limits_revision) + ", not " + std::to_string(base_revision) +
          " (revised meanwhile: read them again)");
    }
    const std::int64_t revision = before.limits_revision + 1;
    GYROCAL_RETURN_IF_ERROR(InsertSpecLimitRevision(model_id, revision, spec_limits, ctx));
    GYROCAL_RETURN_IF_ERROR(Audit("revise_spec_limits", "dut_model", std::to_string(model_id),
                                  json{{"limits_revision", revision},
                                       {"previous_revision", before.limits_revision},
                                       {"spec_limits", limits}}
                                      .dump(-1, ' ', false, json::error_handler_t::replace),
                                  ctx));
    return LoadModel(model_id);
  });
}

Result<std::vector<SpecLimit>> SqliteStore::LoadSpecLimits(std::int64_t model_id,
                                                           std::int64_t revision) {
  GYROCAL_ASSIGN_OR_RETURN(auto l, db_->Prepare("SELECT metric, unit, lower_limit, upper_limit, "
                                                "decision_rule, guard_band_multiple FROM "
                                                "spec_limits_by_revision WHERE model_id = ? AND "
                                                "revision = ? ORDER BY metric"));
  l->Bind(1, model_id).Bind(2, revision);
  std::vector<SpecLimit> out;
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool more, l->Step());
    if (!more) break;
    SpecLimit s{l->Text(0), l->Text(1), l->OptDouble(2), l->OptDouble(3)};
    // The schema admits only the two names (migration 7's CHECK).
    s.rule = ParseDecisionRule(l->Text(4)).value_or(DecisionRule::kSimpleAcceptance);
    s.guard_band_multiple = l->Double(5);
    out.push_back(std::move(s));
  }
  return out;
}

Result<SpecLimitRevision> SqliteStore::GetSpecLimitRevision(std::int64_t model_id,
                                                            std::int64_t revision) {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(const DutModel m, LoadModel(model_id));
  const std::int64_t want = revision == 0 ? m.limits_revision : revision;
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT created_at_us, actor, reason FROM "
                                                "spec_limit_revisions WHERE model_id = ? AND "
                                                "revision = ?"));
  q->Bind(1, model_id).Bind(2, want);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) {
    return NotFoundError("model '" + m.name + "' has no spec limit revision " +
                         std::to_string(want) + " (its revisions are 1 to " +
                         std::to_string(m.limits_revision) + ")");
  }
  SpecLimitRevision r{model_id, want, q->Int(0), q->Text(1), q->Text(2), {}};
  q.reset();
  GYROCAL_ASSIGN_OR_RETURN(r.spec_limits, LoadSpecLimits(model_id, want));
  return r;
}

Result<DutModel> SqliteStore::LoadModel(std::int64_t id) {
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id, name, kind, channels, created_at_us, "
                                                "manufacturer, display_name, (SELECT "
                                                "coalesce(max(revision), 0) FROM "
                                                "spec_limit_revisions WHERE model_id = "
                                                "dut_models.id) FROM dut_models WHERE id = ?"));
  q->Bind(1, id);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) return NotFoundError("DUT model " + std::to_string(id) + " not found");
  DutModel m;
  m.id = q->Int(0);
  m.name = q->Text(1);
  m.kind = q->Text(2);
  m.channels = static_cast<int>(q->Int(3));
  m.created_at_us = q->Int(4);
  m.manufacturer = q->Text(5);
  m.display_name = q->Text(6);
  m.limits_revision = q->Int(7);
  q.reset();
  // A model stored before migration 3 has no channel rows: it keeps the count only.
  GYROCAL_ASSIGN_OR_RETURN(auto c, db_->Prepare("SELECT name, unit FROM dut_model_channels "
                                                "WHERE model_id = ? ORDER BY position"));
  c->Bind(1, id);
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool more, c->Step());
    if (!more) break;
    m.channel_list.push_back({c->Text(0), c->Text(1)});
  }
  c.reset();
  // A model stored before migration 8 has no noise rows: no noise model.
  GYROCAL_ASSIGN_OR_RETURN(
      auto nq, db_->Prepare("SELECT channel, white, white_unit, bias_instability, "
                            "bias_instability_unit, correlation_time_s, rate_random_walk, "
                            "rate_random_walk_unit FROM dut_model_noise WHERE model_id = ? "
                            "ORDER BY position"));
  nq->Bind(1, id);
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool more, nq->Step());
    if (!more) break;
    m.noise_model.push_back({nq->Text(0), nq->Double(1), nq->Text(2), nq->Double(3), nq->Text(4),
                             nq->Double(5), nq->Double(6), nq->Text(7)});
  }
  nq.reset();
  GYROCAL_ASSIGN_OR_RETURN(m.spec_limits, LoadSpecLimits(id, m.limits_revision));
  return m;
}

Result<DutModel> SqliteStore::GetDutModel(std::int64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  return LoadModel(id);
}

Result<std::vector<DutModel>> SqliteStore::ListDutModels() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::int64_t> ids;
  {
    GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id FROM dut_models ORDER BY id"));
    while (true) {
      GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
      if (!row) break;
      ids.push_back(q->Int(0));
    }
  }
  std::vector<DutModel> out;
  for (std::int64_t id : ids) {
    GYROCAL_ASSIGN_OR_RETURN(DutModel m, LoadModel(id));
    out.push_back(std::move(m));
  }
  return out;
}

Result<Dut> SqliteStore::CreateDut(std::int64_t model_id, const std::string& serial,
                                   const Context& ctx) {
  if (serial.empty()) return InvalidArgumentError("serial: must not be empty");
  return Write([&]() -> Result<Dut> {
    GYROCAL_ASSIGN_OR_RETURN(DutModel model, LoadModel(model_id));
    GYROCAL_ASSIGN_OR_RETURN(auto ins, db_->Prepare("INSERT INTO duts(model_id, serial, "
                                                    "created_at_us) VALUES (?,?,?)"));
    Status s = ins->Bind(1, model_id).Bind(2, serial).Bind(3, ctx.now_us).Run();
    if (s.code() == StatusCode::kAlreadyExists) {
      return AlreadyExistsError("DUT serial '" + serial + "' already exists for model '" +
                                model.name + "'");
    }
    GYROCAL_RETURN_IF_ERROR(s);
    Dut d{db_->LastInsertId(), model_id, serial, ctx.now_us};
    GYROCAL_RETURN_IF_ERROR(Audit("create_dut", "dut", std::to_string(d.id),
                                  json{{"model_id", model_id}, {"serial", serial}}.dump(
                                      -1, ' ', false, json::error_handler_t::replace),
                                  ctx));
    return d;
  });
}

Result<Dut> SqliteStore::GetDut(std::int64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id, model_id, serial, created_at_us "
                                                "FROM duts WHERE id = ?"));
  q->Bind(1, id);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) return NotFoundError("DUT " + std::to_string(id) + " not found");
  return Dut{q->Int(0), q->Int(1), q->Text(2), q->Int(3)};
}

Result<Dut> SqliteStore::FindDut(std::int64_t model_id, const std::string& serial) {
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id, model_id, serial, created_at_us "
                                                "FROM duts WHERE model_id = ? AND serial = ?"));
  q->Bind(1, model_id).Bind(2, serial);
  GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
  if (!row) {
    return NotFoundError("no DUT with serial '" + serial + "' for model " +
                         std::to_string(model_id));
  }
  return Dut{q->Int(0), q->Int(1), q->Text(2), q->Int(3)};
}

Result<std::vector<Dut>> SqliteStore::ListDuts(const DutFilter& f) {
  if (f.limit < 1 || f.limit > 1000) return InvalidArgumentError("limit: must be 1..1000");
  std::lock_guard<std::mutex> lock(mu_);
  GYROCAL_ASSIGN_OR_RETURN(auto q, db_->Prepare("SELECT id, model_id, serial, created_at_us "
                                                "FROM duts WHERE id > ? AND (? = 0 OR "
                                                "model_id = ?) ORDER BY id LIMIT ?"));
  q->Bind(1, f.after_id).Bind(2, f.model_id).Bind(3, f.model_id).Bind(4, f.limit);
  std::vector<Dut> out;
  while (true) {
    GYROCAL_ASSIGN_OR_RETURN(const bool row, q->Step());
    if (!row) break;
    out.push_back(Dut{q->Int(0), q->Int(1), q->Text(2), q->Int(3)});
  }
  return out;
}

}  // namespace internal
}  // namespace gyrocal::storage
