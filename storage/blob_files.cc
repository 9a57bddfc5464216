#include "blob_files.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <memory>

#include "gyrocal/io/atomic_file.h"
#include "gyrocal/io/os_error.h"
#include "gyrocal/storage/canonical.h"

namespace gyrocal::storage::internal {

namespace {

using io::ErrnoError;

// Reads the file at `path` to its end in 64 KiB chunks, each handed to `chunk`.
template <typename F>
Status ReadChunks(const std::string& path, F&& chunk) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return ErrnoError(errno, "open", path);
  std::array<char, 1 << 16> buf{};
  while (true) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      Status s = ErrnoError(errno, "read", path);
      ::close(fd);
      return s;
    }
    if (n == 0) break;
    chunk(buf.data(), static_cast<std::size_t>(n));
  }
  ::close(fd);
  return Status::Ok();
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

Status WriteBlobFile(const std::string& root, std::string_view hash, std::string_view bytes,
                     const std::function<int(std::string_view, const std::string&)>& fault) {
  const std::string d1 = root + "/" + std::string(hash.substr(0, 2));
  const std::string d2 = d1 + "/" + std::string(hash.substr(2, 2));
  GYROCAL_RETURN_IF_ERROR(io::CreateDirectoryDurably(root));
  GYROCAL_RETURN_IF_ERROR(io::CreateDirectoryDurably(d1));
  GYROCAL_RETURN_IF_ERROR(io::CreateDirectoryDurably(d2));
  // Data before the rename, the rename before the row that promises the file exists: the
  // directory fsync is required. Blobs are immutable, so read-only.
  io::AtomicFileOptions o;
  o.mode = 0444;
  o.require_directory_sync = true;
  o.fault = fault;
  return io::WriteFileAtomically(BlobPath(root, hash), bytes, o);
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
