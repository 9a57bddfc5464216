// Private to gyrocal::storage: content-addressed blob files under a directory,
// "<root>/ab/cd/<hash>" for a lowercase hex SHA-256 hash "abcd...".
//
// Thread-safety: distinct hashes may be written concurrently; the same hash must not be
// written by two threads at once (SqliteStore writes under its writer mutex).
#pragma once

#include <openssl/evp.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "gyrocal/common/status.h"

namespace gyrocal::storage::internal {

bool IsHexHash(std::string_view hash);  // 64 lowercase hex digits
std::string BlobPath(const std::string& root, std::string_view hash);

// The directory of streamed blobs' temporaries (SqliteStore::BeginBlob): "<root>/incoming".
// Nothing in it is a blob.
std::string IncomingDirectory(const std::string& root);

// Creates "<root>/ab/cd/" for `hash` as needed, each creation made durable.
Status CreateBlobDirectories(const std::string& root, std::string_view hash);

// Removes every "*.tmp" in IncomingDirectory(root) (left by a process that died while it
// streamed a blob) and fsyncs the directory; OK when the directory does not exist. The
// number removed.
Result<int> RemoveStaleTemporaries(const std::string& root);

// SHA-256 of bytes fed in pieces; HexDigest once, at the end.
class Sha256Stream {
 public:
  Sha256Stream();
  void Update(const void* data, std::size_t n);
  std::string HexDigest();  // lowercase hex

 private:
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx_;
};

// Writes `bytes` to BlobPath atomically: temporary file, fsync, rename, fsync of the
// directory (and of every directory it had to create), by gyrocal/io/atomic_file.h. Errors
// name the file and carry the codes of the io errno map (gyrocal/io/os_error.h).
// `fault`: the test seam of io::AtomicFileOptions::fault (empty: none).
Status WriteBlobFile(
    const std::string& root, std::string_view hash, std::string_view bytes,
    const std::function<int(std::string_view, const std::string&)>& fault = nullptr);

// The whole file. NOT_FOUND when it does not exist; other errors as for WriteBlobFile.
Result<std::string> ReadBlobFile(const std::string& root, std::string_view hash);

struct FileDigest {
  std::string sha256_hex;
  std::int64_t size_bytes = 0;
};
// Streams the file through SHA-256. NOT_FOUND when it does not exist.
Result<FileDigest> DigestFile(const std::string& path);

}  // namespace gyrocal::storage::internal
