#include "gyrocal/io/mapped_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdio>

#include "gyrocal/io/os_error.h"
#include "test_util.h"

namespace gyrocal::io {
namespace {

using testing::MappingResidentBytes;
using testing::ScratchDir;
using testing::WriteBytes;

TEST(MappedFileTest, MapsTheWholeFile) {
  ScratchDir dir;
  const std::string path = dir.File("a.bin");
  WriteBytes(path, std::string("hello\0world", 11));
  auto f = MappedFile::Open(path);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->size(), 11u);
  EXPECT_EQ(f->path(), path);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(f->bytes().data()), f->size()),
            std::string("hello\0world", 11));
  MappedFile moved = std::move(f).value();
  EXPECT_EQ(moved.size(), 11u);
  EXPECT_EQ(static_cast<char>(moved.bytes()[6]), 'w');
}

TEST(MappedFileTest, EmptyFileIsAnEmptySpan) {
  ScratchDir dir;
  const std::string path = dir.File("empty");
  WriteBytes(path, "");
  auto f = MappedFile::Open(path, /*populate=*/true);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->size(), 0u);
  EXPECT_TRUE(f->bytes().empty());
  f->Release(0, 100);  // harmless
}

TEST(MappedFileTest, MissingFileIsNotFoundWithPathAndReason) {
  ScratchDir dir;
  const std::string path = dir.File("x.csv");
  auto f = MappedFile::Open(path);
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(f.status().message(), "cannot open '" + path + "': No such file or directory");
}

TEST(MappedFileTest, DirectoryIsInvalidArgument) {
  ScratchDir dir;
  auto f = MappedFile::Open(dir.path());
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(f.status().message(), "cannot open '" + dir.path() + "': Is a directory");
}

TEST(MappedFileTest, FifoIsRejectedWithoutBlocking) {
  ScratchDir dir;
  const std::string path = dir.File("fifo");
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  auto f = MappedFile::Open(path);
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(f.status().message(), "cannot open '" + path + "': not a regular file");
}

TEST(MappedFileTest, UnreadableFileIsPermissionDenied) {
  ScratchDir dir;
  ASSERT_EQ(::chmod(dir.path().c_str(), 0755), 0);  // only the file itself is unreadable
  const std::string path = dir.File("secret.csv");
  WriteBytes(path, "a\n1\n");
  ASSERT_EQ(::chmod(path.c_str(), 0), 0);
  const auto check = [&path] {
    auto f = MappedFile::Open(path);
    const bool as_expected =
        !f.ok() && f.status().code() == StatusCode::kPermissionDenied &&
        f.status().message() == "cannot open '" + path + "': Permission denied";
    if (!as_expected) std::fprintf(stderr, "got %s\n", f.status().ToString().c_str());
    return as_expected;
  };
  testing::ExpectTrueWithoutRoot(check);  // root reads any file whatever its mode
}

TEST(MappedFileTest, ErrnoMapsToCodes) {
  // The mapping itself, for the errors a test cannot provoke portably (e.g. as root).
  const std::pair<int, StatusCode> cases[] = {
      {ENOENT, StatusCode::kNotFound},         {ENOTDIR, StatusCode::kNotFound},
      {EACCES, StatusCode::kPermissionDenied}, {EPERM, StatusCode::kPermissionDenied},
      {EISDIR, StatusCode::kInvalidArgument},  {ENOSPC, StatusCode::kResourceExhausted},
      {EEXIST, StatusCode::kAlreadyExists},    {EIO, StatusCode::kUnavailable},
  };
  for (auto [err, code] : cases) EXPECT_EQ(ErrnoError(err, "open", "p").code(), code);
  // The rest of the table in os_error.h.
  const std::pair<int, StatusCode> rest[] = {
      {EROFS, StatusCode::kPermissionDenied},   {ELOOP, StatusCode::kInvalidArgument},
      {EINVAL, StatusCode::kInvalidArgument},   {ENAMETOOLONG, StatusCode::kInvalidArgument},
      {EDQUOT, StatusCode::kResourceExhausted}, {ENOMEM, StatusCode::kResourceExhausted},
      {EFBIG, StatusCode::kResourceExhausted},  {EINTR, StatusCode::kUnavailable},
      {EAGAIN, StatusCode::kUnavailable},       {EBUSY, StatusCode::kUnavailable},
      {EMFILE, StatusCode::kUnavailable},
  };
  for (auto [err, code] : rest) EXPECT_EQ(ErrnoError(err, "write", "p").code(), code) << err;
  EXPECT_EQ(ErrnoError(EACCES, "open", "x.csv").message(),
            "cannot open 'x.csv': Permission denied");
}

TEST(MappedFileTest, ReleaseGivesBackResidentPagesAndKeepsTheData) {
  ScratchDir dir;
  const std::string path = dir.File("big.bin");
  constexpr std::size_t kBytes = std::size_t{32} << 20;
  std::string content(kBytes, '\0');
  for (std::size_t i = 0; i < kBytes; i += 4096) content[i] = static_cast<char>(i / 4096);
  WriteBytes(path, content);
  auto f = MappedFile::Open(path, /*populate=*/true);
  ASSERT_TRUE(f.ok()) << f.status();
  const void* base = f->bytes().data();
  // MAP_POPULATE made all 32 MiB resident; all of it must go.
  EXPECT_EQ(MappingResidentBytes(base), kBytes);
  f->Release(0, f->size());
  EXPECT_EQ(MappingResidentBytes(base), 0u);
  // The data read back unchanged (faulted in again from the page cache).
  for (std::size_t i = 0; i < kBytes; i += 4096) {
    ASSERT_EQ(static_cast<char>(f->bytes()[i]), static_cast<char>(i / 4096)) << i;
  }
}

TEST(MappedFileTest, ReleaseRoundsInward) {
  ScratchDir dir;
  const std::string path = dir.File("three_pages.bin");
  const std::size_t page = MappedFile::PageSize();
  WriteBytes(path, std::string(3 * page - 100, 'x'));  // the last page is partial
  auto f = MappedFile::Open(path, /*populate=*/true);
  ASSERT_TRUE(f.ok());
  const void* base = f->bytes().data();
  ASSERT_EQ(MappingResidentBytes(base), 3 * page);
  f->Release(1, page);  // covers no whole page
  EXPECT_EQ(MappingResidentBytes(base), 3 * page);
  f->Release(page / 2, 2 * page);  // covers page 1 only
  EXPECT_EQ(MappingResidentBytes(base), 2 * page);
  f->Release(2 * page, page - 100);  // reaches the end of the file: the partial page goes
  EXPECT_EQ(MappingResidentBytes(base), page);
}

}  // namespace
}  // namespace gyrocal::io
