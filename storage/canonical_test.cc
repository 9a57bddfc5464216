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

// A result whose metrics read as rows stored before migration 6 (k = 2, dof unknown,
// evaluated) keeps the v1 form, byte for byte; anything more makes every metric carry the
// three fields of v2.
TEST(Canonical, ResultFormIsV1UntilAMetricSaysMore) {
  StoredResult s;
  s.id = 3;
  s.created_at_us = 10;
  s.r.job_id = 2;
  s.r.dut_id = 1;
  s.r.summary_json = "{}";
  s.r.software_version = "0.1";
  s.r.reference_certificate = "C";
  s.r.pass = true;
  s.r.raw_blob_hashes = {"ab"};
  s.r.verdicts = {{"m", 1.5, "u", std::nullopt, 2.0, true}};
  s.r.metrics = {{"m", 1.5, "u", 0.25, 7}};
  const std::string head =
      "1:3,1:2,1:1,2:10,2:{},3:0.1,1:C,1:1,0:,"
      "1:1,2:ab,"
      "1:1,1:m,3:1.5,1:u,0:,1:2,1:1,"
      "1:1,1:m,3:1.5,1:u,4:0.25,1:7,";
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

}  // namespace
}  // namespace gyrocal::storage
