// Store conformance: entities, uniqueness, blobs, results, audit chain, reopen.
#include "store_test_suite.h"

#include <gmock/gmock.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "gyrocal/storage/canonical.h"

namespace gyrocal::storage::testing {

using ::testing::HasSubstr;

std::int64_t StoreTest::MakeDut(const std::string& serial) {
  Result<std::vector<DutModel>> models = store().ListDutModels();
  std::int64_t model_id = 0;
  if (models.ok() && !models->empty()) {
    model_id = models->front().id;
  } else {
    DutModel m{0, "FOG-100", "fog", 3,  {{"scale_factor_ppm", "ppm", -50.0, 50.0}},
               0, "",        "",    {}, {}};
    auto created = store().CreateDutModel(m, Ctx(kT0));
    EXPECT_TRUE(created.ok()) << created.status();
    model_id = created.ok() ? created->id : 0;
  }
  auto dut = store().CreateDut(model_id, serial, Ctx(kT0));
  EXPECT_TRUE(dut.ok()) << dut.status();
  return dut.ok() ? dut->id : 0;
}

void StoreTest::MakeStation(const std::string& id, std::vector<std::string> types,
                            TimeUs cert_due) {
  Station st{id, "rate_table", "127.0.0.1:1502", std::move(types), R"({"axes":1})", 0};
  ASSERT_TRUE(store().CreateStation(st, Ctx(kT0)).ok());
  ReferenceStandard ref{
      0, id, "CERT-" + id, "NMI", kT0 - 100 * kDay, cert_due, R"({"k":2,"angle_arcsec":0.5})", 0};
  ASSERT_TRUE(store().AddReferenceStandard(ref, Ctx(kT0)).ok());
}

std::int64_t StoreTest::Submit(std::int64_t dut, const std::string& request,
                               const std::string& type, int priority, TimeUs at) {
  auto r = store().SubmitJob({request, type, dut, R"({"positions":8})", priority, ""}, Ctx(at));
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? r->job.id : 0;
}

namespace {

TEST_P(StoreTest, ModelsRoundTripAndNamesAreUnique) {
  DutModel m{
      0,
      "MEMS-6",
      "mems_imu",
      6,
      {{"bias_dph", "deg/h", std::nullopt, 10.0}, {"scale_factor_ppm", "ppm", -500.0, 500.0}},
      0,
      "",
      "",
      {},
      {}};
  auto created = store().CreateDutModel(m, Ctx(kT0));
  ASSERT_TRUE(created.ok()) << created.status();
  auto got = store().GetDutModel(created->id);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->name, "MEMS-6");
  EXPECT_EQ(got->channels, 6);
  ASSERT_EQ(got->spec_limits.size(), 2u);
  EXPECT_EQ(got->spec_limits[0].metric, "bias_dph");
  EXPECT_FALSE(got->spec_limits[0].lower.has_value());
  EXPECT_EQ(got->spec_limits[0].upper, 10.0);
  EXPECT_EQ(got->created_at_us, kT0);
  EXPECT_EQ(store().CreateDutModel(m, Ctx(kT0)).status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(store().GetDutModel(created->id + 100).status().code(), StatusCode::kNotFound);
  DutModel bad = m;
  bad.name = "other";
  bad.spec_limits.push_back(bad.spec_limits[0]);
  EXPECT_EQ(store().CreateDutModel(bad, Ctx(kT0)).status().code(), StatusCode::kInvalidArgument);
  bad.spec_limits = {{"x", "u", 2.0, 1.0}};
  EXPECT_EQ(store().CreateDutModel(bad, Ctx(kT0)).status().code(), StatusCode::kInvalidArgument);
  // The failed creations left nothing behind (their transactions rolled back).
  EXPECT_EQ(store().ListDutModels()->size(), 1u);
}

// A model's limits are replaced by new revisions, each checked, audited with its actor and
// reason, and kept: an older one reads back as it was, and a result keeps the revision it
// was judged against.
TEST_P(StoreTest, SpecLimitsAreRevisedAndEveryRevisionIsKept) {
  const std::int64_t dut = MakeDut();  // FOG-100: scale_factor_ppm in [-50, 50]
  const std::int64_t model = store().GetDut(dut)->model_id;
  EXPECT_EQ(store().GetDutModel(model)->limits_revision, 1);
  auto first = store().GetSpecLimitRevision(model, 1);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->actor, "test");
  EXPECT_EQ(first->reason, "unit test");
  EXPECT_EQ(first->created_at_us, kT0);
  ASSERT_EQ(first->spec_limits.size(), 1u);
  EXPECT_EQ(first->spec_limits[0].rule, DecisionRule::kSimpleAcceptance);

  const SpecLimit guarded{"scale_factor_ppm", "ppm", -40.0, 40.0, DecisionRule::kGuardBand, 2};
  const Context admin{"admin:root", "tighter after the supplier change", kT0 + 10};
  // Refused: no reason; the checks of CreateDutModel.
  EXPECT_EQ(
      store().ReviseSpecLimits(model, {guarded}, 0, Context{"admin:root", "", kT0}).status().code(),
      StatusCode::kInvalidArgument);
  for (const SpecLimit& bad : std::vector<SpecLimit>{
           {"scale_factor_ppm", "ppm", 2.0, 1.0},                                // lower > upper
           {"scale_factor_ppm", "ppm", -1.0, 1.0, DecisionRule::kGuardBand, 0},  // no multiple
           {"scale_factor_ppm", "ppm", -1.0, 1.0, DecisionRule::kGuardBand, -1},
           {"scale_factor_ppm", "ppm", -1.0, 1.0, DecisionRule::kSimpleAcceptance, 2},
           {"", "ppm", -1.0, 1.0}}) {
    EXPECT_EQ(store().ReviseSpecLimits(model, {bad}, 0, admin).status().code(),
              StatusCode::kInvalidArgument)
        << bad.metric << " " << bad.guard_band_multiple;
  }
  EXPECT_EQ(store().ReviseSpecLimits(model, {guarded, guarded}, 0, admin).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(store().ReviseSpecLimits(model + 100, {guarded}, 0, admin).status().code(),
            StatusCode::kNotFound);
  EXPECT_EQ(store().GetDutModel(model)->limits_revision, 1);  // nothing was stored

  auto revised = store().ReviseSpecLimits(model, {guarded}, 1, admin);
  ASSERT_TRUE(revised.ok()) << revised.status();
  EXPECT_EQ(revised->limits_revision, 2);
  ASSERT_EQ(revised->spec_limits.size(), 1u);
  EXPECT_EQ(revised->spec_limits[0].rule, DecisionRule::kGuardBand);
  EXPECT_EQ(revised->spec_limits[0].guard_band_multiple, 2);
  EXPECT_EQ(revised->spec_limits[0].upper, 40.0);
  // Revised meanwhile: a revision based on 1 is refused.
  auto stale = store().ReviseSpecLimits(model, {}, 1, admin);
  EXPECT_EQ(stale.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(stale.status().message(), HasSubstr("at revision 2, not 1"));
  auto entries = store().ListAudit(0, 100);
  ASSERT_TRUE(entries.ok());
  const AuditEntry& last = entries->back();
  EXPECT_EQ(last.action, "revise_spec_limits");
  EXPECT_EQ(last.entity_id, std::to_string(model));
  EXPECT_EQ(last.actor, "admin:root");
  EXPECT_EQ(last.reason, "tighter after the supplier change");
  EXPECT_THAT(last.details_json, HasSubstr(R"("limits_revision":2)"));
  EXPECT_THAT(last.details_json, HasSubstr(R"("decision_rule":"guard_band")"));

  // Results judged against either revision; one naming a revision the model lacks is refused.
  NewResult r;
  r.dut_id = dut;
  r.software_version = "0.1.0";
  r.reference_certificate = "CERT-X";
  r.verdicts = {{"scale_factor_ppm", 39.0, "ppm", -50.0, 50.0, true}};
  r.pass = true;
  r.metrics = {{"scale_factor_ppm", 39.0, "ppm", 0.25, kT0 + 20}};
  r.limits_revision = 1;
  auto old_result = store().AddResult(r, std::nullopt, Ctx(kT0 + 20));
  ASSERT_TRUE(old_result.ok()) << old_result.status();
  // Revision 2: 39 is inside 40 by less than w = 2 · 0.5.
  r.verdicts = {{"scale_factor_ppm", 39.0, "ppm", -40.0, 40.0, true, Decision::kConditionalPass,
                 DecisionRule::kGuardBand, 2, 0.5, 1.0}};
  r.pass = false;
  r.metrics[0].measured_at_us = kT0 + 30;
  r.limits_revision = 3;
  EXPECT_EQ(store().AddResult(r, std::nullopt, Ctx(kT0 + 30)).status().code(),
            StatusCode::kNotFound);
  r.limits_revision = 2;
  r.verdicts[0].pass = false;  // disagrees with CONDITIONAL_PASS
  EXPECT_EQ(store().AddResult(r, std::nullopt, Ctx(kT0 + 30)).status().code(),
            StatusCode::kInvalidArgument);
  r.verdicts[0].pass = true;
  auto new_result = store().AddResult(r, std::nullopt, Ctx(kT0 + 30));
  ASSERT_TRUE(new_result.ok()) << new_result.status();

  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) Reopen();
    EXPECT_EQ(store().GetSpecLimitRevision(model, 1)->spec_limits.at(0).upper, 50.0);
    auto current = store().GetSpecLimitRevision(model, 0);
    ASSERT_TRUE(current.ok());
    EXPECT_EQ(current->revision, 2);
    EXPECT_EQ(current->actor, "admin:root");
    EXPECT_EQ(current->created_at_us, kT0 + 10);
    EXPECT_EQ(store().GetSpecLimitRevision(model, 3).status().code(), StatusCode::kNotFound);
    EXPECT_EQ(store().GetResult(old_result->id)->r.limits_revision, 1);
    auto got = store().GetResult(new_result->id);
    ASSERT_TRUE(got.ok());
    EXPECT_EQ(got->r.limits_revision, 2);
    const Verdict& v = got->r.verdicts.at(0);
    EXPECT_EQ(v.decision, Decision::kConditionalPass);
    EXPECT_EQ(v.rule, DecisionRule::kGuardBand);
    EXPECT_EQ(v.guard_band_multiple, 2);
    EXPECT_EQ(v.expanded_uncertainty, 0.5);
    EXPECT_EQ(v.guard_band, 1.0);
    EXPECT_TRUE(v.pass);
    EXPECT_FALSE(got->r.pass);
    EXPECT_EQ(got->content_hash, ResultContentHash(*got));
    auto trend = store().QueryTrend(model, "scale_factor_ppm", kT0, kT0 + 100, 10);
    ASSERT_TRUE(trend.ok());
    ASSERT_EQ(trend->size(), 2u);
    EXPECT_EQ((*trend)[0].decision, Decision::kPass);
    EXPECT_EQ((*trend)[1].decision, Decision::kConditionalPass);
    EXPECT_EQ((*trend)[1].pass, std::optional<bool>(true));  // within the limits
  }
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

// A model with its manufacturer, display name and two named channels.
DutModel NamedChannelModel() {
  DutModel m;
  m.name = "IMU-2";
  m.kind = "mems_imu";
  m.manufacturer = "ACME Inertial";
  m.display_name = "ACME two-axis rate sensor";
  m.channel_list = {{"gx", "deg/s"}, {"ax", "m/s^2"}};
  m.spec_limits = {{"bias_dph", "deg/h", std::nullopt, 10.0}};
  return m;
}

TEST_P(StoreTest, ModelManufacturerDisplayNameAndChannelsRoundTrip) {
  auto created = store().CreateDutModel(NamedChannelModel(), Ctx(kT0));
  ASSERT_TRUE(created.ok()) << created.status();
  EXPECT_EQ(created->channels, 2);  // the count follows the list
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) Reopen();
    auto got = store().GetDutModel(created->id);
    ASSERT_TRUE(got.ok()) << got.status();
    EXPECT_EQ(got->manufacturer, "ACME Inertial");
    EXPECT_EQ(got->display_name, "ACME two-axis rate sensor");
    EXPECT_EQ(got->channels, 2);
    // Channel order is the caller's, not alphabetical.
    EXPECT_EQ(got->channel_list, (std::vector<DutChannel>{{"gx", "deg/s"}, {"ax", "m/s^2"}}));
    auto all = store().ListDutModels();
    ASSERT_TRUE(all.ok());
    ASSERT_EQ(all->size(), 1u);
    EXPECT_EQ(all->front().channel_list, got->channel_list);
    EXPECT_EQ(all->front().manufacturer, "ACME Inertial");
  }
  // A model given by count only keeps working: no names, empty texts.
  DutModel counted{0, "FOG-1", "fog", 1, {}, 0, "", "", {}, {}};
  auto c = store().CreateDutModel(counted, Ctx(kT0));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->channels, 1);
  EXPECT_TRUE(c->channel_list.empty());
  EXPECT_EQ(c->manufacturer, "");
  // The audit entry carries the new fields.
  auto entries = store().ListAudit(0, 100);
  ASSERT_TRUE(entries.ok());
  ASSERT_EQ(entries->size(), 2u);
  EXPECT_EQ((*entries)[0].action, "create_dut_model");
  EXPECT_THAT((*entries)[0].details_json, HasSubstr("\"manufacturer\":\"ACME Inertial\""));
  EXPECT_THAT((*entries)[0].details_json,
              HasSubstr("\"display_name\":\"ACME two-axis rate sensor\""));
  EXPECT_THAT(
      (*entries)[0].details_json,
      HasSubstr(R"("channel_list":[{"name":"gx","unit":"deg/s"},{"name":"ax","unit":"m/s^2"}])"));
}

// The noise model (migration 8) round-trips in the caller's order, and its audit entry
// carries it; entries that name no channel of the model, repeat one, or state no term (or a
// negative one, or a term without its unit) are refused naming the field.
TEST_P(StoreTest, ModelNoiseModelRoundTripsAndIsValidated) {
  DutModel m = NamedChannelModel();
  m.noise_model = {{"gx", 0.05, "deg/sqrt(h)", 0.5, "deg/h", 63.4, 0.3, "deg/h/sqrt(h)"},
                   {"ax", 4.9e-4, "m/s^2/sqrt(Hz)", 2.5e-4, "m/s^2", 0, 0, ""}};
  auto created = store().CreateDutModel(m, Ctx(kT0));
  ASSERT_TRUE(created.ok()) << created.status();
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) Reopen();
    auto got = store().GetDutModel(created->id);
    ASSERT_TRUE(got.ok()) << got.status();
    EXPECT_EQ(got->noise_model, m.noise_model);
  }
  auto entries = store().ListAudit(0, 100);
  ASSERT_TRUE(entries.ok());
  EXPECT_THAT(
      entries->back().details_json,
      HasSubstr(R"("noise_model":[{"bias_instability":0.5,"bias_instability_unit":"deg/h")"));
  // A model without one has none.
  DutModel plain = NamedChannelModel();
  plain.name = "IMU-3";
  auto p = store().CreateDutModel(plain, Ctx(kT0));
  ASSERT_TRUE(p.ok());
  EXPECT_TRUE(p->noise_model.empty());
  struct Case {
    ChannelNoise entry;
    std::string message;
  };
  const Case cases[] = {
      {{"gz", 0.05, "deg/sqrt(h)", 0, "", 0, 0, ""},
       "model.noise_model.channels[1].channel: 'gz' is not a channel of the model"},
      {{"gx", 0.05, "deg/sqrt(h)", 0, "", 0, 0, ""},
       "model.noise_model.channels[1].channel: 'gx' is also channels[0]"},
      {{"ax", 0, "", 0, "", 0, 0, ""}, "model.noise_model.channels[1]: states no noise term"},
      {{"ax", -1, "m/s/sqrt(h)", 0, "", 0, 0, ""},
       "model.noise_model.channels[1].white: must be finite and >= 0"},
      {{"ax", 0, "", 1e-4, "", 0, 0, ""},
       "model.noise_model.channels[1].bias_instability.unit: must not be empty"},
      {{"ax", 0, "", 1e-4, "m/s^2", -5, 0, ""},
       "model.noise_model.channels[1].correlation_time_s: must be finite and >= 0"},
  };
  for (const Case& c : cases) {
    DutModel bad = NamedChannelModel();
    bad.name = "BAD";
    bad.noise_model = {m.noise_model[0], c.entry};
    Status st = store().CreateDutModel(bad, Ctx(kT0)).status();
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << c.message;
    EXPECT_THAT(st.message(), HasSubstr(c.message));
  }
  EXPECT_EQ(store().ListDutModels()->size(), 2u);
}

TEST_P(StoreTest, ModelChannelsAreValidated) {
  struct Case {
    std::vector<DutChannel> channels;
    std::string field;  // the field the error names
  };
  const std::string long_name(33, 'a');
  const std::string long_unit(33, 'u');
  const std::vector<Case> cases = {
      {{{"gx", "deg/s"}, {"", "V"}}, "model.channels[1].name"},
      {{{"GX", "deg/s"}}, "model.channels[0].name"},
      {{{"g.x", "deg/s"}}, "model.channels[0].name"},
      {{{long_name, "deg/s"}}, "model.channels[0].name"},
      {{{"gx", "deg/s"}, {"ax", "m/s^2"}, {"gx", "V"}}, "model.channels[2].name"},
      {{{"gx", ""}}, "model.channels[0].unit"},
      {{{"gx", long_unit}}, "model.channels[0].unit"},
  };
  for (const Case& c : cases) {
    DutModel m = NamedChannelModel();
    m.channel_list = c.channels;
    const Status s = store().CreateDutModel(m, Ctx(kT0)).status();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.field;
    EXPECT_THAT(s.message(), HasSubstr(c.field));
  }
  // At the limits: a 32-character name and unit are fine.
  DutModel edge = NamedChannelModel();
  edge.channel_list = {{std::string(32, 'z'), std::string(32, 'u')}, {"a_0", "V"}};
  EXPECT_TRUE(store().CreateDutModel(edge, Ctx(kT0)).ok());
  // A count that contradicts the list.
  DutModel contradict = NamedChannelModel();
  contradict.name = "other";
  contradict.channels = 3;
  const Status s = store().CreateDutModel(contradict, Ctx(kT0)).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("model.channels"));
  // Only the edge model was stored; the rejected ones left no channel rows behind.
  auto all = store().ListDutModels();
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 1u);
  EXPECT_EQ(all->front().channel_list.size(), 2u);
}

TEST_P(StoreTest, DutSerialIsUniquePerModel) {
  const std::int64_t dut = MakeDut("SN1");
  auto d = store().GetDut(dut);
  ASSERT_TRUE(d.ok());
  const std::size_t audited = store().ListAudit(0, 1000)->size();
  EXPECT_EQ(store().CreateDut(d->model_id, "SN1", Ctx(kT0)).status().code(),
            StatusCode::kAlreadyExists);
  EXPECT_EQ(store().ListAudit(0, 1000)->size(), audited);  // a failed call audits nothing
  auto other = store().CreateDutModel({0, "FOG-200", "fog", 1, {}, 0, "", "", {}, {}}, Ctx(kT0));
  ASSERT_TRUE(other.ok());
  EXPECT_TRUE(store().CreateDut(other->id, "SN1", Ctx(kT0)).ok());
  EXPECT_EQ(store().CreateDut(9999, "SN2", Ctx(kT0)).status().code(), StatusCode::kNotFound);
  auto found = store().FindDut(d->model_id, "SN1");
  ASSERT_TRUE(found.ok());
  EXPECT_EQ(found->id, dut);
  EXPECT_EQ(store().FindDut(d->model_id, "nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store().GetDut(9999).status().code(), StatusCode::kNotFound);
}

TEST_P(StoreTest, StationsAndTheCurrentCertificate) {
  MakeStation("rt1", {"rate_scale_factor", "allan_variance"}, kT0 + 10 * kDay);
  auto st = store().GetStation("rt1");
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(st->job_types, (std::vector<std::string>{"allan_variance", "rate_scale_factor"}));
  EXPECT_EQ(st->capabilities_json, R"({"axes":1})");
  EXPECT_EQ(store().CreateStation(*st, Ctx(kT0)).status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(store().GetStation("nope").status().code(), StatusCode::kNotFound);
  Station bad{"rt2", "rate_table", "", {}, "[not json", 0};
  EXPECT_EQ(store().CreateStation(bad, Ctx(kT0)).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(store().ListStations()->size(), 1u);
  // A newer certificate becomes current once valid; the old one stays on record.
  ReferenceStandard newer{0, "rt1", "CERT-2", "NMI", kT0 + 5 * kDay, kT0 + 400 * kDay, "{}", 0};
  ASSERT_TRUE(store().AddReferenceStandard(newer, Ctx(kT0)).ok());
  EXPECT_EQ(store().CurrentReference("rt1", kT0)->certificate_number, "CERT-rt1");
  EXPECT_EQ(store().CurrentReference("rt1", kT0 + 6 * kDay)->certificate_number, "CERT-2");
  EXPECT_EQ(store().ListReferenceStandards("rt1")->size(), 2u);
  const Status expired = store().CurrentReference("rt1", kT0 + 500 * kDay).status();
  EXPECT_EQ(expired.code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(expired.message(), HasSubstr("CERT-2 expired"));
  EXPECT_EQ(store().AddReferenceStandard(newer, Ctx(kT0)).status().code(),
            StatusCode::kAlreadyExists);
  newer.certificate_number = "CERT-3";
  newer.station_id = "nope";
  EXPECT_EQ(store().AddReferenceStandard(newer, Ctx(kT0)).status().code(), StatusCode::kNotFound);
  newer.station_id = "rt1";
  newer.due_on_us = newer.calibrated_on_us;
  EXPECT_EQ(store().AddReferenceStandard(newer, Ctx(kT0)).status().code(),
            StatusCode::kInvalidArgument);
}

TEST_P(StoreTest, StationsAreUpdatedWithTheAuditKeepingBeforeAndAfter) {
  MakeStation("rt1", {"allan_variance", "rate_scale_factor"});
  Station changed{"rt1", "rate_table", "10.0.0.7:502", {"rate_scale_factor"}, R"({"axes":1})", 0};
  auto up = store().UpdateStation(changed, Ctx(kT0 + 5));
  ASSERT_TRUE(up.ok()) << up.status();
  EXPECT_EQ(up->endpoint, "10.0.0.7:502");
  EXPECT_EQ(up->job_types, std::vector<std::string>{"rate_scale_factor"});
  EXPECT_EQ(store().CurrentReference("rt1", kT0)->certificate_number, "CERT-rt1");  // kept
  auto audit = store().ListAudit(0, 1000);
  ASSERT_TRUE(audit.ok());
  const AuditEntry& last = audit->back();
  EXPECT_EQ(last.action, "update_station");
  EXPECT_THAT(last.details_json, HasSubstr("\"before\""));
  EXPECT_THAT(last.details_json, HasSubstr("127.0.0.1:1502"));  // the old endpoint
  changed.id = "nope";
  EXPECT_EQ(store().UpdateStation(changed, Ctx(kT0)).status().code(), StatusCode::kNotFound);
  changed.id = "rt1";
  changed.kind = "";
  EXPECT_EQ(store().UpdateStation(changed, Ctx(kT0)).status().code(), StatusCode::kInvalidArgument);
  // Busy: a job running on it.
  const std::int64_t dut = MakeDut();
  auto sub = store().SubmitJob({"req-u", "rate_scale_factor", dut, "{}", 0, ""}, Ctx(kT0));
  ASSERT_TRUE(sub.ok()) << sub.status();
  auto claimed = store().ClaimNextJob("w1", 60'000'000, Ctx(kT0 + 6));
  ASSERT_TRUE(claimed.ok() && claimed->has_value()) << claimed.status();
  changed.kind = "rate_table";
  EXPECT_EQ(store().UpdateStation(changed, Ctx(kT0 + 7)).status().code(),
            StatusCode::kFailedPrecondition);
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

TEST_P(StoreTest, BlobsAreContentAddressedAndIdempotent) {
  auto a = store().PutBlob("raw samples", Ctx(kT0));
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->hash, Sha256Hex("raw samples"));
  EXPECT_EQ(a->size_bytes, 11);
  auto again = store().PutBlob("raw samples", Ctx(kT0 + 1));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->created_at_us, kT0);  // the original record
  EXPECT_EQ(*store().GetBlob(a->hash), "raw samples");
  EXPECT_EQ(store().GetBlob(Sha256Hex("other")).status().code(), StatusCode::kNotFound);
  auto empty = store().PutBlob("", Ctx(kT0));
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(*store().GetBlob(empty->hash), "");
}

namespace {

// Bytes of `n` pseudo-random values: a stand-in for a step's samples.
std::string Bytes(std::size_t n, unsigned seed) {
  std::string out(n, '\0');
  unsigned x = seed;
  for (char& c : out) {
    x = x * 1103515245u + 12345u;
    c = static_cast<char>(x >> 24);
  }
  return out;
}

std::string Text(const MappedBlob& m) {
  return std::string(reinterpret_cast<const char*>(m.bytes.data()), m.bytes.size());
}

}  // namespace

TEST_P(StoreTest, AStreamedBlobIsTheBlobPutBlobStoresForTheSameBytes) {
  // Pieces of every size: many small ones (a block of samples at a time), one larger than
  // the writer's buffer, and empty ones.
  const std::string all = Bytes(3 << 20, 1);
  auto w = store().BeginBlob();
  ASSERT_TRUE(w.ok()) << w.status();
  std::size_t at = 0;
  for (std::size_t n :
       {std::size_t{0}, std::size_t{1}, std::size_t{4096}, std::size_t{2} << 20, std::size_t{7}}) {
    ASSERT_TRUE((*w)->Append(std::string_view(all).substr(at, n)).ok());
    at += n;
  }
  while (at < all.size()) {
    const std::size_t n = std::min<std::size_t>(800, all.size() - at);
    ASSERT_TRUE((*w)->Append(std::string_view(all).substr(at, n)).ok());
    at += n;
  }
  EXPECT_EQ((*w)->size(), static_cast<std::int64_t>(all.size()));
  const std::size_t audited = store().ListAudit(0, 1000)->size();
  auto info = (*w)->Finish(Ctx(kT0));
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->hash, Sha256Hex(all));
  EXPECT_EQ(info->size_bytes, static_cast<std::int64_t>(all.size()));
  EXPECT_EQ(info->created_at_us, kT0);
  auto again = (*w)->Finish(Ctx(kT0 + 5));  // done: the same record
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->created_at_us, kT0);
  EXPECT_EQ((*w)->Append("x").code(), StatusCode::kFailedPrecondition);
  auto entries = store().ListAudit(0, 1000);
  ASSERT_EQ(entries->size(), audited + 1);  // one put_blob, as PutBlob writes
  EXPECT_EQ(entries->back().action, "put_blob");
  EXPECT_EQ(entries->back().entity_id, info->hash);

  // PutBlob of the same bytes finds it; so does a second streamed write.
  auto put = store().PutBlob(all, Ctx(kT0 + 1));
  ASSERT_TRUE(put.ok()) << put.status();
  EXPECT_EQ(put->hash, info->hash);
  EXPECT_EQ(put->created_at_us, kT0);
  auto w2 = store().BeginBlob();
  ASSERT_TRUE(w2.ok());
  ASSERT_TRUE((*w2)->Append(all).ok());
  auto dup = (*w2)->Finish(Ctx(kT0 + 2));
  ASSERT_TRUE(dup.ok()) << dup.status();
  EXPECT_EQ(dup->created_at_us, kT0);
  EXPECT_EQ(store().ListAudit(0, 1000)->size(), audited + 1);
  EXPECT_EQ(*store().GetBlob(info->hash), all);

  // And a streamed blob of bytes PutBlob stored first is that blob.
  auto small = store().PutBlob("raw samples", Ctx(kT0));
  ASSERT_TRUE(small.ok());
  auto w3 = store().BeginBlob();
  ASSERT_TRUE(w3.ok());
  ASSERT_TRUE((*w3)->Append("raw ").ok() && (*w3)->Append("samples").ok());
  EXPECT_EQ((*w3)->Finish(Ctx(kT0 + 3))->hash, small->hash);
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

TEST_P(StoreTest, AnAbandonedBlobWriterLeavesNoBlob) {
  const std::size_t audited = store().ListAudit(0, 1000)->size();
  {
    auto w = store().BeginBlob();
    ASSERT_TRUE(w.ok()) << w.status();
    ASSERT_TRUE((*w)->Append("never finished").ok());
  }
  EXPECT_EQ(store().GetBlobInfo(Sha256Hex("never finished")).status().code(),
            StatusCode::kNotFound);
  EXPECT_EQ(store().ListAudit(0, 1000)->size(), audited);
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

TEST_P(StoreTest, MapBlobReadsTheContentInPlace) {
  const std::string all = Bytes(1 << 20, 2);
  auto a = store().PutBlob(all, Ctx(kT0));
  ASSERT_TRUE(a.ok());
  auto m = store().MapBlob(a->hash);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->hash, a->hash);
  EXPECT_EQ(Text(*m), all);
  const MappedBlob copy = *m;
  m = store().MapBlob(a->hash);  // the first mapping stays valid while its owner lives
  EXPECT_EQ(Text(copy), all);
  auto empty = store().PutBlob("", Ctx(kT0));
  ASSERT_TRUE(empty.ok());
  auto me = store().MapBlob(empty->hash);
  ASSERT_TRUE(me.ok()) << me.status();
  EXPECT_TRUE(me->bytes.empty());
  EXPECT_EQ(store().MapBlob(Sha256Hex("other")).status().code(), StatusCode::kNotFound);
}

TEST_P(StoreTest, CorrectionsAreNewResultsAndTrendsAreOrdered) {
  const std::int64_t dut = MakeDut();
  auto blob = store().PutBlob("data", Ctx(kT0));
  ASSERT_TRUE(blob.ok());
  NewResult r;
  r.dut_id = dut;
  r.summary_json = R"({"options":{"dwell_s":10}})";
  r.software_version = "0.1.0";
  r.reference_certificate = "CERT-X";
  r.raw_blob_hashes = {blob->hash};
  r.verdicts = {{"scale_factor_ppm", 12.5, "ppm", -50.0, 50.0, true}};
  r.pass = true;
  r.metrics = {{"scale_factor_ppm", 12.5, "ppm", 0.7, kT0 + 20}};
  auto first = store().AddResult(r, std::nullopt, Ctx(kT0));
  ASSERT_TRUE(first.ok()) << first.status();
  r.supersedes = first->id;
  r.metrics = {{"scale_factor_ppm", 11.0, "ppm", 0.7, kT0 + 10}};
  auto second = store().AddResult(r, std::nullopt, Ctx(kT0 + 1));
  ASSERT_TRUE(second.ok()) << second.status();
  auto got = store().GetResult(second->id);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->r.supersedes, first->id);
  EXPECT_EQ(got->r.verdicts.at(0).upper, 50.0);
  EXPECT_EQ(got->content_hash, ResultContentHash(*got));
  EXPECT_EQ(store().GetResult(first->id)->r.metrics.at(0).value, 12.5);  // untouched
  const std::int64_t model = store().GetDut(dut)->model_id;
  auto trend = store().QueryTrend(model, "scale_factor_ppm", kT0, kT0 + 100, 10);
  ASSERT_TRUE(trend.ok());
  ASSERT_EQ(trend->size(), 2u);
  EXPECT_EQ((*trend)[0].value, 11.0);  // measured first
  EXPECT_EQ((*trend)[1].value, 12.5);
  EXPECT_EQ(store().QueryTrend(model, "scale_factor_ppm", kT0 + 15, kT0 + 100, 10)->size(), 1u);
  r.supersedes = 999;
  EXPECT_EQ(store().AddResult(r, std::nullopt, Ctx(kT0)).status().code(), StatusCode::kNotFound);
  r.supersedes.reset();
  r.raw_blob_hashes = {Sha256Hex("never stored")};
  EXPECT_EQ(store().AddResult(r, std::nullopt, Ctx(kT0)).status().code(), StatusCode::kNotFound);
}

// A metric's coverage factor, dof and "not evaluated" round-trip through results and trends
// (docs/storage.md, "metrics"), and the store refuses values that would make them mean
// nothing.
TEST_P(StoreTest, MetricCoverageFactorDofAndNotEvaluatedRoundTrip) {
  const std::int64_t dut = MakeDut();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  NewResult r;
  r.dut_id = dut;
  r.software_version = "0.1.0";
  r.reference_certificate = "CERT-X";
  // An 8-position fit's bias (4 residual dof), a type-B-only scale factor (infinite dof) and
  // a nonlinearity whose uncertainty no method evaluates.
  r.metrics = {{"gyro.bias_x_dph", 0.5, "deg/h", 0.02, kT0, 2.7764451051977987, 4.0, true},
               {"rate.scale_factor", 6.6, "mV/(deg/s)", 6.6e-5, kT0, 1.959963984540054, kInf, true},
               {"rate.nonlinearity_ppm", 120, "ppm", 0, kT0, 2, std::nullopt, false}};
  auto stored = store().AddResult(r, std::nullopt, Ctx(kT0));
  ASSERT_TRUE(stored.ok()) << stored.status();
  auto got = store().GetResult(stored->id);
  ASSERT_TRUE(got.ok()) << got.status();
  ASSERT_EQ(got->r.metrics.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(got->r.metrics[i].coverage_factor, r.metrics[i].coverage_factor) << i;
    EXPECT_EQ(got->r.metrics[i].dof, r.metrics[i].dof) << i;
    EXPECT_EQ(got->r.metrics[i].uncertainty_evaluated, r.metrics[i].uncertainty_evaluated) << i;
  }
  EXPECT_EQ(got->content_hash, ResultContentHash(*got));
  EXPECT_EQ(ResultCanonical(*got).rfind("gyrocal-result-v2", 0), 0u);
  const std::int64_t model = store().GetDut(dut)->model_id;
  auto trend = store().QueryTrend(model, "rate.nonlinearity_ppm", kT0, kT0 + 1, 10);
  ASSERT_TRUE(trend.ok()) << trend.status();
  ASSERT_EQ(trend->size(), 1u);
  EXPECT_FALSE((*trend)[0].uncertainty_evaluated);
  EXPECT_EQ((*trend)[0].dof, std::nullopt);
  trend = store().QueryTrend(model, "gyro.bias_x_dph", kT0, kT0 + 1, 10);
  ASSERT_TRUE(trend.ok() && trend->size() == 1u);
  EXPECT_EQ((*trend)[0].coverage_factor, 2.7764451051977987);
  EXPECT_EQ((*trend)[0].dof, 4.0);
  EXPECT_TRUE((*trend)[0].uncertainty_evaluated);
  EXPECT_TRUE(store().Verify()->ok());

  const auto refused = [&](Metric m, const std::string& why) {
    NewResult bad = r;
    bad.metrics = {std::move(m)};
    Status s = store().AddResult(bad, std::nullopt, Ctx(kT0)).status();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << why;
    EXPECT_NE(s.message().find("metrics[x]"), std::string::npos) << s.message();
  };
  refused({"x", 1, "1", 0.1, kT0, 0}, "k = 0");
  refused({"x", 1, "1", 0.1, kT0, kInf}, "k = inf");
  refused({"x", 1, "1", 0.1, kT0, 2, 0.0}, "dof = 0");
  refused({"x", 1, "1", 0.1, kT0, 2, std::nan("")}, "dof NaN");
  refused({"x", 1, "1", 0.1, kT0, 2, std::nullopt, false}, "not evaluated, u = 0.1");
  refused({"x", 1, "1", 0, kT0, 2, 3.0, false}, "not evaluated with a dof");
}

TEST_P(StoreTest, ListDutsPagesByModel) {
  const std::int64_t a = MakeDut("SN1");
  const std::int64_t b = MakeDut("SN2");
  const std::int64_t model = store().GetDut(a)->model_id;
  auto other = store().CreateDutModel({0, "FOG-200", "fog", 1, {}, 0, "", "", {}, {}}, Ctx(kT0));
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(store().CreateDut(other->id, "SN1", Ctx(kT0)).ok());
  const std::int64_t c = MakeDut("SN3");
  auto all = store().ListDuts({0, 0, 100});
  ASSERT_TRUE(all.ok()) << all.status();
  EXPECT_EQ(all->size(), 4u);
  auto page1 = store().ListDuts({model, 0, 2});
  ASSERT_TRUE(page1.ok());
  ASSERT_EQ(page1->size(), 2u);
  EXPECT_EQ((*page1)[0].id, a);
  EXPECT_EQ((*page1)[1].id, b);
  auto page2 = store().ListDuts({model, (*page1)[1].id, 2});
  ASSERT_TRUE(page2.ok());
  ASSERT_EQ(page2->size(), 1u);  // the other model's DUT is skipped
  EXPECT_EQ((*page2)[0].id, c);
  EXPECT_EQ((*page2)[0].serial, "SN3");
  EXPECT_EQ(store().ListDuts({0, 0, 0}).status().code(), StatusCode::kInvalidArgument);
}

TEST_P(StoreTest, ListResultsFiltersAndTrendPointsCarrySerialAndVerdict) {
  const std::int64_t d1 = MakeDut("SN1");
  const std::int64_t d2 = MakeDut("SN2");
  MakeStation("rt1", {"allan_variance", "rate_scale_factor"});
  const std::int64_t model = store().GetDut(d1)->model_id;
  NewResult r;
  r.software_version = "0.1.0";
  r.reference_certificate = "CERT-rt1";
  r.pass = true;
  std::vector<std::int64_t> ids;
  // d1: a passing result from an allan job and a failing one without a job; d2: one more.
  const std::int64_t job = Submit(d1, "req-1", "allan_variance", 0, kT0);
  auto claimed = store().ClaimNextJob("w1", 60'000'000, Ctx(kT0));
  ASSERT_TRUE(claimed.ok() && claimed->has_value()) << claimed.status();
  ASSERT_EQ((*claimed)->job.id, job);
  for (const auto& [dut, job_id, value] :
       std::vector<std::tuple<std::int64_t, std::int64_t, double>>{
           {d1, job, 10.0}, {d1, 0, 60.0}, {d2, 0, 20.0}}) {
    r.dut_id = dut;
    r.job_id = job_id;
    r.verdicts = {{"scale_factor_ppm", value, "ppm", -50.0, 50.0, value <= 50.0}};
    r.metrics = {{"scale_factor_ppm", value, "ppm", 0.5, kT0 + static_cast<TimeUs>(ids.size())},
                 {"no_limit", 1.0, "1", 0.0, kT0}};
    const std::optional<JobFence> fence =
        job_id != 0 ? std::optional<JobFence>((*claimed)->fence()) : std::nullopt;
    auto s = store().AddResult(r, fence, Ctx(kT0));
    ASSERT_TRUE(s.ok()) << s.status();
    ids.push_back(s->id);
  }
  auto all = store().ListResults({});
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), 3u);
  EXPECT_EQ((*all)[2].r.metrics.size(), 2u);  // whole results, not summaries
  auto by_dut = store().ListResults({d1, 0, "", 0, 100});
  ASSERT_TRUE(by_dut.ok());
  ASSERT_EQ(by_dut->size(), 2u);
  EXPECT_EQ((*by_dut)[1].id, ids[1]);
  auto by_type = store().ListResults({0, model, "allan_variance", 0, 100});
  ASSERT_TRUE(by_type.ok());
  ASSERT_EQ(by_type->size(), 1u);
  EXPECT_EQ((*by_type)[0].id, ids[0]);
  auto after = store().ListResults({0, model, "", ids[0], 1});
  ASSERT_TRUE(after.ok());
  ASSERT_EQ(after->size(), 1u);
  EXPECT_EQ((*after)[0].id, ids[1]);
  EXPECT_EQ(store().ListResults({0, 0, "", 0, 1001}).status().code(), StatusCode::kInvalidArgument);

  auto trend = store().QueryTrend(model, "scale_factor_ppm", kT0, kT0 + 100, 10);
  ASSERT_TRUE(trend.ok()) << trend.status();
  ASSERT_EQ(trend->size(), 3u);
  EXPECT_EQ((*trend)[0].serial, "SN1");
  EXPECT_EQ((*trend)[0].pass, std::optional<bool>(true));
  EXPECT_EQ((*trend)[1].pass, std::optional<bool>(false));
  EXPECT_EQ((*trend)[2].serial, "SN2");
  auto unlimited = store().QueryTrend(model, "no_limit", kT0, kT0 + 100, 10);
  ASSERT_TRUE(unlimited.ok());
  ASSERT_EQ(unlimited->size(), 3u);
  EXPECT_FALSE((*unlimited)[0].pass.has_value());  // no limit applied: no verdict
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

TEST_P(StoreTest, AuditChainRecordsEveryMutationAndVerifies) {
  const std::int64_t dut = MakeDut();      // model + DUT: 2 entries
  MakeStation("rt1", {"allan_variance"});  // station + certificate: 2 entries
  Submit(dut, "req-1", "allan_variance", 0, kT0);
  auto entries = store().ListAudit(0, 100);
  ASSERT_TRUE(entries.ok());
  ASSERT_EQ(entries->size(), 5u);
  std::string prev(kGenesisHash);
  for (const AuditEntry& e : *entries) {
    EXPECT_EQ(e.prev_hash, prev);
    EXPECT_EQ(e.entry_hash, AuditEntryHash(e));
    EXPECT_EQ(e.actor, "test");
    EXPECT_EQ(e.reason, "unit test");
    prev = e.entry_hash;
  }
  EXPECT_EQ((*entries)[4].action, "submit_job");
  EXPECT_THAT((*entries)[4].details_json, HasSubstr("\"request_id\":\"req-1\""));
  auto report = store().Verify();
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->ok());
  EXPECT_EQ(report->checks.size(), 4u);
}

TEST_P(StoreTest, ReopenKeepsEverything) {
  const std::int64_t dut = MakeDut();
  MakeStation("rt1", {"allan_variance"});
  const std::int64_t job = Submit(dut, "req-1", "allan_variance", 3, kT0);
  auto blob = store().PutBlob("bytes", Ctx(kT0));
  ASSERT_TRUE(blob.ok());
  Reopen();
  EXPECT_EQ(store().GetDut(dut)->serial, "SN1");
  EXPECT_EQ(store().GetJob(job)->priority, 3);
  EXPECT_EQ(*store().GetBlob(blob->hash), "bytes");
  EXPECT_EQ(store().ListAudit(0, 100)->size(), 6u);
  // The chain continues across the reopen.
  Submit(dut, "req-2", "allan_variance", 0, kT0 + 1);
  auto report = store().Verify();
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->ok());
}

}  // namespace
}  // namespace gyrocal::storage::testing
