// SqliteStore: blobs written as their bytes arrive (BeginBlob, SqliteBlobWriter) and blobs read
// in place (MapBlob). The files' layout: docs/storage.md, "Blobs".
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <optional>
#include <random>

#include "blob_files.h"
#include "gyrocal/io/atomic_file.h"
#include "gyrocal/io/mapped_file.h"
#include "sqlite_store_impl.h"

namespace gyrocal::storage::internal {

namespace {

// Appends are gathered into writes of this size (the samples of a step arrive a block of a
// few kilobytes at a time).
constexpr std::size_t kWriteBuffer = 1 << 20;
// MapBlob hashes the mapping in pieces of this size and drops each piece's pages once hashed.
constexpr std::size_t kHashPiece = 64 << 20;

// A name no other writer of this or another process uses: pid, a per-process count and a
// random number (the count alone would repeat after a restart with the same pid).
std::string TemporaryName() {
  static std::atomic<std::uint64_t> seq{0};
  static const std::uint64_t salt = [] {
    std::random_device rd;
    return (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  }();
  char buf[64];
  std::snprintf(buf, sizeof buf, "%d-%llu-%016llx.tmp", static_cast<int>(::getpid()),
                static_cast<unsigned long long>(seq.fetch_add(1)),
                static_cast<unsigned long long>(salt));
  return buf;
}

}  // namespace

class SqliteBlobWriter final : public BlobWriter {
 public:
  SqliteBlobWriter(SqliteStore& store, io::AtomicFileWriter file)
      : store_(store), file_(std::move(file)) {
    buffer_.reserve(kWriteBuffer);
  }

  Status Append(std::string_view bytes) override {
    GYROCAL_RETURN_IF_ERROR(spent_);
    if (!hash_.empty()) return FailedPreconditionError("blob writer: Append after Finish");
    sha_.Update(bytes.data(), bytes.size());
    size_ += static_cast<std::int64_t>(bytes.size());
    if (buffer_.size() + bytes.size() > kWriteBuffer) GYROCAL_RETURN_IF_ERROR(Flush());
    if (bytes.size() >= kWriteBuffer) return Spend(file_->Append(bytes));
    buffer_.append(bytes);
    return Status::Ok();
  }

  std::int64_t size() const override { return size_; }
  bool spent() const override { return !spent_.ok(); }

  Result<BlobInfo> Finish(const Context& ctx) override {
    if (done_) return *done_;
    GYROCAL_RETURN_IF_ERROR(spent_);
    if (hash_.empty()) {
      // The data reach the disk before the store's lock is taken for the rename, so that a
      // large file's fsync does not hold up every other write of the store.
      GYROCAL_RETURN_IF_ERROR(Flush());
      GYROCAL_RETURN_IF_ERROR(Spend(file_->Sync()));
      hash_ = sha_.HexDigest();
    }
    Result<BlobInfo> r = store_.Write([&]() -> Result<BlobInfo> {
      GYROCAL_ASSIGN_OR_RETURN(const std::optional<BlobInfo> row, store_.FindBlob(hash_));
      const std::string root = store_.blob_root();
      const std::string path = BlobPath(root, hash_);
      if (file_) {
        if (row && ::access(path.c_str(), F_OK) == 0) {
          file_.reset();  // the same content is stored already: ours is removed
          return *row;
        }
        // As PutBlob: the file durable under its name before its row commits (a row whose
        // file went missing gets it back).
        GYROCAL_RETURN_IF_ERROR(CreateBlobDirectories(root, hash_));
        GYROCAL_RETURN_IF_ERROR(Spend(file_->CommitAs(path)));
        file_.reset();
      }
      if (row) return *row;
      return store_.InsertBlob(hash_, size_, ctx);
    });
    if (r.ok()) done_ = *r;
    return r;
  }

 private:
  Status Flush() {
    if (buffer_.empty()) return Status::Ok();
    Status s = file_->Append(buffer_);
    buffer_.clear();
    return Spend(std::move(s));
  }
  // `s` unchanged; an error spends the writer (the temporary is removed, its bytes lost).
  Status Spend(Status s) {
    if (!s.ok() && spent_.ok()) {
      spent_ = s;
      file_.reset();
    }
    return s;
  }

  SqliteStore& store_;
  // The temporary until it is named (CommitAs) or dropped: then empty.
  std::optional<io::AtomicFileWriter> file_;
  Sha256Stream sha_;
  std::string buffer_;
  std::int64_t size_ = 0;
  Status spent_;      // the error that lost the bytes
  std::string hash_;  // set once the content is complete (Finish)
  std::optional<BlobInfo> done_;
};

Result<std::unique_ptr<BlobWriter>> SqliteStore::BeginBlob() {
  const std::string dir = IncomingDirectory(blob_root());
  GYROCAL_RETURN_IF_ERROR(io::CreateDirectoryDurably(blob_root()));
  GYROCAL_RETURN_IF_ERROR(io::CreateDirectoryDurably(dir));
  io::AtomicFileOptions o;
  o.mode = 0444;  // blobs are immutable; the writer's own descriptor may still write
  o.require_directory_sync = true;
  o.fault = blob_fault_;
  GYROCAL_ASSIGN_OR_RETURN(io::AtomicFileWriter file,
                           io::AtomicFileWriter::CreateTemporary(dir + "/" + TemporaryName(), o));
  return std::unique_ptr<BlobWriter>(new SqliteBlobWriter(*this, std::move(file)));
}

Result<MappedBlob> SqliteStore::MapBlob(const std::string& hash) {
  GYROCAL_ASSIGN_OR_RETURN(const BlobInfo info, GetBlobInfo(hash));
  Result<io::MappedFile> file = io::MappedFile::Open(BlobPath(blob_root(), hash));
  if (!file.ok()) return DataLossError("blob " + hash + ": " + file.status().message());
  if (static_cast<std::int64_t>(file->size()) != info.size_bytes) {
    return DataLossError("blob " + hash + ": the file has " + std::to_string(file->size()) +
                         " bytes, its record " + std::to_string(info.size_bytes));
  }
  // What is checked is what the caller reads: the mapping itself. Each piece's pages are
  // dropped once hashed (they stay in the page cache), so checking a blob larger than the
  // memory the process may use keeps it small.
  Sha256Stream sha;
  const std::span<const std::byte> bytes = file->bytes();
  for (std::size_t at = 0; at < bytes.size(); at += kHashPiece) {
    const std::size_t n = std::min(kHashPiece, bytes.size() - at);
    sha.Update(bytes.data() + at, n);
    file->Release(at, n);
  }
  if (sha.HexDigest() != hash) {
    return DataLossError("blob " + hash + ": file content does not match its hash");
  }
  auto owner = std::make_shared<const io::MappedFile>(*std::move(file));
  return MappedBlob{hash, owner->bytes(), owner};
}

Status SqliteStore::RemoveStaleTemporaries() {
  return internal::RemoveStaleTemporaries(blob_root()).status();
}

}  // namespace gyrocal::storage::internal
