// Blob files on disk (blob_files.h): read-only content-addressed files, and file errors with
// the codes of the io errno map (gyrocal/io/os_error.h), the same as the record writers'.
#include "blob_files.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <string>

#include "gyrocal/storage/canonical.h"
#include "gyrocal/testing/files.h"

namespace gyrocal::storage::internal {
namespace {

using gyrocal::testing::ScratchDir;
using gyrocal::testing::WriteBytes;

const std::string kBytes = "raw data of a step";

TEST(BlobFilesTest, WritesAReadOnlyFileUnderItsHash) {
  ScratchDir dir;
  const std::string root = dir.File("blobs");
  const std::string hash = Sha256Hex(kBytes);
  ASSERT_TRUE(WriteBlobFile(root, hash, kBytes).ok());
  const std::string path = BlobPath(root, hash);
  EXPECT_EQ(path, root + "/" + hash.substr(0, 2) + "/" + hash.substr(2, 2) + "/" + hash);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0222, 0u);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  Result<std::string> back = ReadBlobFile(root, hash);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, kBytes);
  EXPECT_TRUE(WriteBlobFile(root, hash, kBytes).ok());  // again over the read-only file
  Result<FileDigest> d = DigestFile(path);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->sha256_hex, hash);
  EXPECT_EQ(d->size_bytes, static_cast<std::int64_t>(kBytes.size()));
}

TEST(BlobFilesTest, ARootThatIsAFileIsNotFound) {
  ScratchDir dir;
  const std::string root = dir.File("blobs");
  WriteBytes(root, "not a directory");
  const std::string hash = Sha256Hex(kBytes);
  const Status s = WriteBlobFile(root, hash, kBytes);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.message(),
            "cannot create directory '" + root + "/" + hash.substr(0, 2) + "': Not a directory");
  EXPECT_EQ(ReadBlobFile(root, hash).status().code(), StatusCode::kNotFound);
}

TEST(BlobFilesTest, AReadOnlyRootIsPermissionDenied) {
  ScratchDir dir;
  const std::string root = gyrocal::testing::ReadOnlyDirectory(dir, "blobs");
  const std::string hash = Sha256Hex(kBytes);
  gyrocal::testing::ExpectErrorWithoutRoot(
      [&] { return WriteBlobFile(root, hash, kBytes); }, StatusCode::kPermissionDenied,
      "cannot create directory '" + root + "/" + hash.substr(0, 2) + "': Permission denied");
}

}  // namespace
}  // namespace gyrocal::storage::internal
