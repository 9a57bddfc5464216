#include "blob_files.h"

#include <dirent.h>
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

std::string IncomingDirectory(const std::string& root) { return root + "/incoming"; }

Status CreateBlobDirectories(const std::string& root, std::string_view hash) {
  const std::string d1 = root + "/" + std::string(hash.substr(0, 2));
  const std::string d2 = d1 + "/" + std::string(hash.substr(2, 2));
  GYROCAL_RETURN_IF_ERROR(io::CreateDirectoryDurably(root));
  GYROCAL_RETURN_IF_ERROR(io::CreateDirectoryDurably(d1));
  return io::CreateDirectoryDurably(d2);
}

Result<int> RemoveStaleTemporaries(const std::string& root) {
  const std::string dir = IncomingDirectory(root);
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) {
    if (errno == ENOENT) return 0;
    return ErrnoError(errno, "open directory", dir);
  }
  int removed = 0;
  Status failed;
  while (const dirent* e = ::readdir(d)) {
    const std::string_view name(e->d_name);
    if (name.size() < 4 || name.substr(name.size() - 4) != ".tmp") continue;
    const std::string path = dir + "/" + std::string(name);
    if (::unlink(path.c_str()) == 0) {
      ++removed;
    } else if (errno != ENOENT && failed.ok()) {
      failed = ErrnoError(errno, "remove", path);
    }
  }
  ::closedir(d);
  GYROCAL_RETURN_IF_ERROR(failed);
  if (removed > 0) GYROCAL_RETURN_IF_ERROR(io::SyncDirectory(dir));
  return removed;
}

Sha256Stream::Sha256Stream() : ctx_(EVP_MD_CTX_new(), EVP_MD_CTX_free) {
  GYROCAL_CHECK(ctx_ && EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) == 1,
                "EVP_DigestInit_ex(SHA-256) failed");
}

void Sha256Stream::Update(const void* data, std::size_t n) {
  EVP_DigestUpdate(ctx_.get(), data, n);
}

std::string Sha256Stream::HexDigest() {
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx_.get(), md.data(), &len);
  return LowerHex(md.data(), len);
}

Status WriteBlobFile(const std::string& root, std::string_view hash, std::string_view bytes,
                     const std::function<int(std::string_view, const std::string&)>& fault) {
  GYROCAL_RETURN_IF_ERROR(CreateBlobDirectories(root, hash));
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
  Sha256Stream sha;
  FileDigest d;
  GYROCAL_RETURN_IF_ERROR(ReadChunks(path, [&](const char* p, std::size_t n) {
    sha.Update(p, n);
    d.size_bytes += static_cast<std::int64_t>(n);
  }));
  d.sha256_hex = sha.HexDigest();
  return d;
}

}  // namespace gyrocal::storage::internal
