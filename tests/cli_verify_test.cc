// `gyrocal verify` as a user runs it: a data directory written by the store, checked by
// the binary; exit 0 when clean, 1 naming what is wrong, 2 when there is no store.
#include <sys/stat.h>

#include <fstream>
#include <memory>

#include "gyrocal/storage/sqlite_store.h"
#include "tests/cli_test_util.h"

namespace gyrocal::clitest {
namespace {

using ::testing::HasSubstr;

class VerifyCliTest : public CliTest {
 protected:
  // A store with a model, a DUT, a blob and a result referencing it; returns the blob hash.
  std::string Populate(const std::string& dir) {
    auto opened = storage::OpenSqliteStore(dir);
    EXPECT_TRUE(opened.ok()) << opened.status();
    if (!opened.ok()) return "";
    storage::Store& s = **opened;
    const storage::Context ctx{"test", "cli test", 1'700'000'000'000'000};
    auto model = s.CreateDutModel({0, "FOG-1", "fog", 1, {}, 0, "", "", {}, {}}, ctx);
    EXPECT_TRUE(model.ok());
    auto dut = s.CreateDut(model->id, "SN1", ctx);
    EXPECT_TRUE(dut.ok());
    auto blob = s.PutBlob("raw samples", ctx);
    EXPECT_TRUE(blob.ok());
    storage::NewResult r;
    r.dut_id = dut->id;
    r.raw_blob_hashes = {blob->hash};
    EXPECT_TRUE(s.AddResult(r, std::nullopt, ctx).ok());
    return blob->hash;
  }
};

TEST_F(VerifyCliTest, CleanDataDirPasses) {
  const std::string dir = File("data");
  Populate(dir);
  const ProcessResult r = RunGyrocal({"verify", "--data-dir", dir});
  EXPECT_TRUE(r.ExitedWith(0)) << ::testing::PrintToString(r);
  EXPECT_THAT(r.out, HasSubstr("ok: audit chain (4 entries)"));
  EXPECT_THAT(r.out, HasSubstr("ok: blobs (1 blobs)"));
  EXPECT_THAT(r.out, HasSubstr("all 4 checks passed"));
  EXPECT_EQ(r.err, "");
}

TEST_F(VerifyCliTest, DataDirFromTheEnvironment) {
  const std::string dir = File("envdata");
  Populate(dir);
  const ProcessResult r = testing::RunProcess(
      "/usr/bin/env", {"GYROCAL_DATA_DIR=" + dir, GYROCAL_BINARY, "verify"}, kRunTimeout);
  EXPECT_TRUE(r.ExitedWith(0)) << ::testing::PrintToString(r);
  EXPECT_THAT(r.out, HasSubstr(dir));
}

TEST_F(VerifyCliTest, TamperedBlobFailsNamingIt) {
  const std::string dir = File("data");
  const std::string hash = Populate(dir);
  const std::string path =
      dir + "/blobs/" + hash.substr(0, 2) + "/" + hash.substr(2, 2) + "/" + hash;
  ::chmod(path.c_str(), 0644);
  std::ofstream(path, std::ios::trunc) << "raw sampleZ";
  const ProcessResult r = RunGyrocal({"verify", "--data-dir", dir});
  EXPECT_TRUE(r.ExitedWith(1)) << ::testing::PrintToString(r);
  EXPECT_THAT(r.out, HasSubstr("FAILED: blobs: blob " + hash + ": content hash is"));
  EXPECT_THAT(r.out, HasSubstr("ok: audit chain"));
  EXPECT_THAT(r.out, HasSubstr("1 problem found"));
}

TEST_F(VerifyCliTest, MissingDataDirIsBadInput) {
  const ProcessResult r = RunGyrocal({"verify", "--data-dir", File("nowhere")});
  EXPECT_THAT(r, IsBadInput(HasSubstr("is not a gyrocal data directory")));
  // verify must not create a store where there was none.
  struct stat st {};
  EXPECT_NE(::stat(File("nowhere").c_str(), &st), 0);
}

}  // namespace
}  // namespace gyrocal::clitest
