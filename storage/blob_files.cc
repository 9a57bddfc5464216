#include "blob_files.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <memory>

#include "gyrocal/storage/canonical.h"

namespace gyrocal::storage::internal {

namespace {

Status Errno(int err, std::string_view verb, const std::string& path) {
  std::string msg = "cannot " + std::string(verb) + " '" + path + "': " + std::strerror(err);
  if (err == ENOENT) return NotFoundError(std::move(msg));
  if (err == ENOSPC || err == EDQUOT) return ResourceExhaustedError(std::move(msg));
  return UnavailableError(std::move(msg));
}

// Reads the file at `path` to its end in 64 KiB chunks, each handed to `chunk`.
template <typename F>
Status ReadChunks(const std::string& path, F&& chunk) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Errno(errno, "open", path);
  std::array<char, 1 << 16> buf{};
  while (true) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      Status s = Errno(errno, "read", path);
      ::close(fd);
      return s;
    }
    if (n == 0) break;
    chunk(buf.data(), static_cast<std::size_t>(n));
  }
  ::close(fd);
  return Status::Ok();
}

Status FsyncDir(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return Errno(errno, "open directory", dir);
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  return rc == 0 ? Status::Ok() : Errno(err, "fsync directory", dir);
}

// mkdir that makes a new entry durable by syncing the parent.
Status EnsureDir(const std::string& parent, const std::string& dir) {
  if (::mkdir(dir.c_str(), 0755) == 0) return FsyncDir(parent);
  if (errno == EEXIST) return Status::Ok();
  return Errno(errno, "create directory", dir);
}

}  // namespace

bool IsHexHash(std::string_view hash) {
  if (hash.size() != 64) return false;
  for (char c : hash) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

std::string BlobPath(const std::string& root, std::string_view hash) {
  return root + "/" + std::string(hash.substr(0, 2)) + "/" + std::string(hash.substr(2, 2)) + "/" +
         std::string(hash);
}

Status WriteBlobFile(const std::string& root, std::string_view hash, std::string_view bytes) {
  const std::string d1 = root + "/" + std::string(hash.substr(0, 2));
  const std::string d2 = d1 + "/" + std::string(hash.substr(2, 2));
  const std::string parent =
      root.substr(0, root.rfind('/') == std::string::npos ? 0 : root.rfind('/'));
  GYROCAL_RETURN_IF_ERROR(EnsureDir(parent.empty() ? "." : parent, root));
  GYROCAL_RETURN_IF_ERROR(EnsureDir(root, d1));
  GYROCAL_RETURN_IF_ERROR(EnsureDir(d1, d2));
  const std::string path = d2 + "/" + std::string(hash);
  const std::string tmp = path + ".tmp";
  // A temporary left by a crash is read-only (0444) and would refuse O_WRONLY.
  ::unlink(tmp.c_str());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0444);
  if (fd < 0) return Errno(errno, "create", tmp);
  std::string_view rest = bytes;
  while (!rest.empty()) {
    const ssize_t n = ::write(fd, rest.data(), rest.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      Status s = Errno(errno, "write", tmp);
      ::close(fd);
      ::unlink(tmp.c_str());
      return s;
    }
    rest.remove_prefix(static_cast<std::size_t>(n));
  }
  // Data before the rename, the rename before the row that promises the file exists.
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    Status s = Errno(errno, "fsync", tmp);
    ::unlink(tmp.c_str());
    return s;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    Status s = Errno(errno, "rename to", path);
    ::unlink(tmp.c_str());
    return s;
  }
  return FsyncDir(d2);
}

Result<std::string> ReadBlobFile(const std::string& root, std::string_view hash) {
  std::string out;
  GYROCAL_RETURN_IF_ERROR(
      ReadChunks(BlobPath(root, hash), [&](const char* p, std::size_t n) { out.append(p, n); }));
  return out;
}

Result<FileDigest> DigestFile(const std::string& path) {
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  GYROCAL_CHECK(ctx && EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) == 1,
                "EVP_DigestInit_ex(SHA-256) failed");
  FileDigest d;
  GYROCAL_RETURN_IF_ERROR(ReadChunks(path, [&](const char* p, std::size_t n) {
    EVP_DigestUpdate(ctx.get(), p, n);
    d.size_bytes += static_cast<std::int64_t>(n);
  }));
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx.get(), md.data(), &len);
  d.sha256_hex = LowerHex(md.data(), len);
  return d;
}

}  // namespace gyrocal::storage::internal
