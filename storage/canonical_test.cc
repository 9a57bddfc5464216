// The canonical forms are a published format (docs/storage.md): pin them byte for byte.
#include "gyrocal/storage/canonical.h"

#include <gtest/gtest.h>

#include <limits>

namespace gyrocal::storage {
namespace {

TEST(Canonical, Sha256MatchesTheFips180Vector) {
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Canonical, AuditEntryFormIsNetstringsInFixedOrder) {
  AuditEntry e{
      7, -5, "alice", "submit_job", "job", "12", "", R"({"a":1})", std::string(kGenesisHash), ""};
  EXPECT_EQ(AuditCanonical(e),
            "gyrocal-audit-v1"
            "1:7,"
            "2:-5,"
            "5:alice,"
            "10:submit_job,"
            "3:job,"
            "2:12,"
            "0:,"
            "7:{\"a\":1},");
  EXPECT_EQ(AuditEntryHash(e), Sha256Hex(std::string(kGenesisHash) + AuditCanonical(e)));
  AuditEntry f = e;
  f.prev_hash = AuditEntryHash(e);
  EXPECT_NE(AuditEntryHash(f), AuditEntryHash(e));  // the link is part of the hash
}

// A result of one verdict and one metric, each with only the fields every form has.
StoredResult OneVerdictOneMetric() {
  StoredResult s;
  s.id = 3;
  s.created_at_us = 10;
  s.r.job_id = 2;
  s.r.dut_id = 1;
  s.r.summary_json = "{}";
  s.r.software_version = "v";
  s.r.reference_certificate = "C";
  s.r.pass = true;
  s.r.verdicts = {{"k", 1.5, "u", std::nullopt, 2.0, true}};
  s.r.metrics = {{"k", 1.5, "u", 0.25, 10}};
  return s;
}
// Its canonical fields after the prefix, the metric's v1 fields last.
constexpr const char* kOneVerdictOneMetricV1 =
    "1:3,1:2,1:1,2:10,2:{},1:v,1:C,1:1,0:,"  // id … supersedes
    "1:0,"                                   // no raw hashes
    "1:1,1:k,3:1.5,1:u,0:,1:2,1:1,"          // one verdict
    "1:1,1:k,3:1.5,1:u,4:0.25,2:10,";        // one metric

// A result whose metrics read as rows stored before migration 6 (k = 2, dof unknown,
// evaluated) keeps the v1 form, byte for byte; anything more makes every metric carry the
// three fields of v2.
TEST(Canonical, ResultFormIsV1UntilAMetricSaysMore) {
  StoredResult s = OneVerdictOneMetric();
  s.r.raw_blob_hashes = {"ab"};
  const std::string head =
      "1:3,1:2,1:1,2:10,2:{},1:v,1:C,1:1,0:,"
      "1:1,2:ab,"
      "1:1,1:k,3:1.5,1:u,0:,1:2,1:1,"
      "1:1,1:k,3:1.5,1:u,4:0.25,2:10,";
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v1" + head);
  s.r.metrics[0].dof = 4;
  s.r.metrics[0].coverage_factor = 2.7764451051977987;
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v2" + head + "18:2.7764451051977987,1:4,1:1,");
  s.r.metrics[0].dof = std::numeric_limits<double>::infinity();
  s.r.metrics[0].coverage_factor = 2;
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v2" + head + "1:2,3:inf,1:1,");
  s.r.metrics[0].dof.reset();
  s.r.metrics[0].uncertainty_evaluated = false;
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v2" + head + "1:2,0:,1:0,");
  s.r.metrics[0].uncertainty_evaluated = true;
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v1" + head);
}

TEST(Canonical, DoublesUseTheShortestRoundTripForm) {
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(FormatDouble(-2.5e-7), "-2.5e-07");
  EXPECT_EQ(FormatDouble(3.0), "3");
}

// A result's form byte for byte: the original fields alone while it has no decision-rule
// data (so results stored before decision rules keep their hash), then the "decisions-v1"
// fields once it has a limits revision or a verdict beyond PASS/FAIL by simple acceptance.
TEST(Canonical, ResultFormAppendsTheDecisionsOnlyWhenThereAreAny) {
  StoredResult s = OneVerdictOneMetric();
  const std::string original = "gyrocal-result-v1" + std::string(kOneVerdictOneMetricV1);
  EXPECT_EQ(ResultCanonical(s), original);
  s.r.verdicts[0].decision = Decision::kPass;  // stated, but as before: the same form
  EXPECT_EQ(ResultCanonical(s), original);

  s.r.limits_revision = 2;
  EXPECT_EQ(ResultCanonical(s), original +
                                    "12:decisions-v1,1:2,1:1,"
                                    "4:PASS,17:simple_acceptance,1:0,1:0,1:0,0:,");
  s.r.limits_revision.reset();
  s.r.verdicts[0] = {
      "k", 1.5, "u", std::nullopt, 2.0, true, Decision::kConditionalPass, DecisionRule::kGuardBand,
      1,   0.5, 0.5};
  EXPECT_EQ(ResultCanonical(s), original +
                                    "12:decisions-v1,0:,1:1,"
                                    "16:CONDITIONAL_PASS,10:guard_band,1:1,3:0.5,3:0.5,0:,");
  const std::string conditional = ResultContentHash(s);
  s.r.verdicts[0].decision = Decision::kPass;  // every decision field is covered
  EXPECT_NE(ResultContentHash(s), conditional);
}

// Both additions at once: the v2 metrics (migration 6) first, then the decisions trailer
// (migration 7). Each is decided on its own, so a result keeps the form it was stored in:
// v1, v1 with the trailer (decision rules before migration 6), v2, v2 with the trailer.
TEST(Canonical, ResultFormPutsTheV2MetricsBeforeTheDecisions) {
  StoredResult s = OneVerdictOneMetric();
  const std::string head = kOneVerdictOneMetricV1;
  const std::string v2_metric = "18:2.7764451051977987,1:4,1:1,";
  const std::string decisions =
      "12:decisions-v1,1:1,1:1,"
      "16:CONDITIONAL_PASS,10:guard_band,1:1,3:0.5,3:0.5,0:,";
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v1" + head);

  s.r.limits_revision = 1;
  s.r.verdicts[0] = {
      "k", 1.5, "u", std::nullopt, 2.0, true, Decision::kConditionalPass, DecisionRule::kGuardBand,
      1,   0.5, 0.5};
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v1" + head + decisions);

  s.r.metrics[0].coverage_factor = 2.7764451051977987;  // k(4), docs/methods.md §10
  s.r.metrics[0].dof = 4;
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v2" + head + v2_metric + decisions);

  s.r.limits_revision.reset();
  s.r.verdicts[0] = {"k", 1.5, "u", std::nullopt, 2.0, true};
  EXPECT_EQ(ResultCanonical(s), "gyrocal-result-v2" + head + v2_metric);
}

}  // namespace
}  // namespace gyrocal::storage
