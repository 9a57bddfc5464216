// The canonical forms are a published format (docs/storage.md): pin them byte for byte.
#include "gyrocal/storage/canonical.h"

#include <gtest/gtest.h>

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

TEST(Canonical, DoublesUseTheShortestRoundTripForm) {
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(FormatDouble(-2.5e-7), "-2.5e-07");
  EXPECT_EQ(FormatDouble(3.0), "3");
}

}  // namespace
}  // namespace gyrocal::storage
