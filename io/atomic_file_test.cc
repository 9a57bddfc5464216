// Durable writes (atomic_file.h), with the codes of the errno map (os_error.h) where the
// OS refuses; the map itself is pinned in mapped_file_test.cc.
#include "gyrocal/io/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cerrno>

#include <filesystem>

#include "test_util.h"

namespace gyrocal::io {
namespace {

using testing::ReadBytes;
using testing::ScratchDir;
using testing::WriteBytes;

mode_t Mode(const std::string& path) {
  struct stat st {};
  EXPECT_EQ(::stat(path.c_str(), &st), 0) << path;
  return st.st_mode & 07777;
}

mode_t Umask() {
  const mode_t m = ::umask(0);
  ::umask(m);
  return m;
}

TEST(AtomicFileTest, WritesTheFileWithTheRequestedModeAndNoTemporary) {
  ScratchDir dir;
  const std::string path = dir.File("a.txt");
  ASSERT_TRUE(WriteFileAtomically(path, "first").ok());
  EXPECT_EQ(ReadBytes(path), "first");
  EXPECT_EQ(Mode(path), 0644 & ~Umask());
  AtomicFileOptions read_only;
  read_only.mode = 0444;
  read_only.require_directory_sync = true;
  ASSERT_TRUE(WriteFileAtomically(path, "second", read_only).ok());  // replaces it
  EXPECT_EQ(ReadBytes(path), "second");
  EXPECT_EQ(Mode(path), 0444 & ~Umask());
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(AtomicFileTest, AStaleTemporaryIsReplacedNotReused) {
  // Left by a crash: read-only (a non-root writer could not open it for writing) and
  // longer than the new content.
  ScratchDir dir;
  const std::string path = dir.File("a.txt");
  WriteBytes(path + ".tmp", "stale bytes of an earlier run");
  ASSERT_EQ(::chmod((path + ".tmp").c_str(), 0400), 0);
  ASSERT_TRUE(WriteFileAtomically(path, "new").ok());
  EXPECT_EQ(ReadBytes(path), "new");
  EXPECT_EQ(Mode(path), 0644 & ~Umask());  // the requested mode, not the stale file's
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(AtomicFileTest, AParentThatIsAFileIsNotFound) {
  ScratchDir dir;
  WriteBytes(dir.File("plain"), "x");
  const std::string path = dir.File("plain/a.txt");
  const Status s = WriteFileAtomically(path, "x");
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.message(), "cannot create '" + path + ".tmp': Not a directory");
}

TEST(AtomicFileTest, AReadOnlyDirectoryIsPermissionDenied) {
  ScratchDir dir;
  const std::string path = testing::ReadOnlyDirectory(dir, "ro") + "/a.txt";
  testing::ExpectErrorWithoutRoot([&path] { return WriteFileAtomically(path, "x"); },
                                  StatusCode::kPermissionDenied,
                                  "cannot create '" + path + ".tmp': Permission denied");
}

TEST(AtomicFileTest, DirectoriesAreCreatedOnceAndSynced) {
  ScratchDir dir;
  const std::string d = dir.File("d");
  ASSERT_TRUE(CreateDirectoryDurably(d).ok());
  EXPECT_TRUE(std::filesystem::is_directory(d));
  EXPECT_TRUE(CreateDirectoryDurably(d).ok());  // exists: nothing to do
  EXPECT_TRUE(SyncDirectory(d).ok());
  WriteBytes(dir.File("plain"), "x");
  const Status under_file = CreateDirectoryDurably(dir.File("plain/d"));
  EXPECT_EQ(under_file.code(), StatusCode::kNotFound);
  EXPECT_EQ(under_file.message(),
            "cannot create directory '" + dir.File("plain/d") + "': Not a directory");
  const Status missing = SyncDirectory(dir.File("none"));
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_EQ(missing.message(),
            "cannot open directory '" + dir.File("none") + "': No such file or directory");
}

TEST(AtomicFileTest, ATemporaryIsNamedAtCommitInAnotherDirectory) {
  ScratchDir dir;
  ASSERT_TRUE(CreateDirectoryDurably(dir.File("incoming")).ok());
  ASSERT_TRUE(CreateDirectoryDurably(dir.File("final")).ok());
  const std::string tmp = dir.File("incoming/x.tmp");
  AtomicFileOptions o;
  o.mode = 0444;
  o.require_directory_sync = true;
  Result<AtomicFileWriter> w = AtomicFileWriter::CreateTemporary(tmp, o);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_EQ(w->temporary_path(), tmp);
  ASSERT_TRUE(w->Append("first ").ok());
  ASSERT_TRUE(w->Sync().ok());
  ASSERT_TRUE(w->Append("second").ok());
  EXPECT_EQ(ReadBytes(tmp), "first second");
  const std::string path = dir.File("final/named-by-content");
  ASSERT_TRUE(w->CommitAs(path).ok());
  EXPECT_EQ(ReadBytes(path), "first second");
  EXPECT_EQ(Mode(path), 0444 & ~Umask());
  EXPECT_FALSE(std::filesystem::exists(tmp));
}

TEST(AtomicFileTest, ATemporaryThatExistsIsNeverTakenOver) {
  // Another writer's temporary: refused, and left as it is.
  ScratchDir dir;
  const std::string tmp = dir.File("x.tmp");
  WriteBytes(tmp, "another writer's bytes");
  Result<AtomicFileWriter> w = AtomicFileWriter::CreateTemporary(tmp);
  EXPECT_EQ(w.status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(ReadBytes(tmp), "another writer's bytes");
}

TEST(AtomicFileTest, AnUncommittedOrFailedTemporaryIsRemoved) {
  ScratchDir dir;
  const std::string tmp = dir.File("x.tmp");
  {
    Result<AtomicFileWriter> w = AtomicFileWriter::CreateTemporary(tmp);
    ASSERT_TRUE(w.ok()) << w.status();
    ASSERT_TRUE(w->Append("abandoned").ok());
  }
  EXPECT_FALSE(std::filesystem::exists(tmp));
  // A failed fsync spends the writer: its bytes are never committed.
  AtomicFileOptions o;
  o.fault = [](std::string_view call, const std::string&) { return call == "fsync" ? EIO : 0; };
  Result<AtomicFileWriter> w = AtomicFileWriter::CreateTemporary(tmp, o);
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_TRUE(w->Append("bytes").ok());
  const Status s = w->Sync();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_EQ(s.message(), "cannot write '" + tmp + "': Input/output error");
  EXPECT_FALSE(std::filesystem::exists(tmp));
  // A failed rename leaves neither the temporary nor the final name.
  o.fault = [](std::string_view call, const std::string&) { return call == "rename" ? ENOSPC : 0; };
  Result<AtomicFileWriter> w2 = AtomicFileWriter::CreateTemporary(tmp, o);
  ASSERT_TRUE(w2.ok()) << w2.status();
  ASSERT_TRUE(w2->Append("bytes").ok());
  EXPECT_EQ(w2->CommitAs(dir.File("final")).code(), StatusCode::kResourceExhausted);
  EXPECT_FALSE(std::filesystem::exists(tmp));
  EXPECT_FALSE(std::filesystem::exists(dir.File("final")));
}

}  // namespace
}  // namespace gyrocal::io
