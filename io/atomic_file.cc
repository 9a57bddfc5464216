#include "gyrocal/io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <utility>

#include "gyrocal/io/os_error.h"

namespace gyrocal::io {

namespace {

// The directory that holds `path` (a path without a trailing '/').
std::string ParentDirectory(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

}  // namespace

Result<AtomicFileWriter> AtomicFileWriter::Create(std::string path, AtomicFileOptions options) {
  const std::string tmp = path + ".tmp";
  // A fresh file every time (O_EXCL after the unlink): O_CREAT keeps the mode of a file
  // that exists, and a stale read-only temporary would refuse O_WRONLY.
  ::unlink(tmp.c_str());
  if (options.fault) {
    if (const int e = options.fault("create", tmp); e != 0) return ErrnoError(e, "create", tmp);
  }
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, options.mode);
  if (fd < 0) return ErrnoError(errno, "create", tmp);
  return AtomicFileWriter(std::move(path), tmp, fd, std::move(options));
}

Result<AtomicFileWriter> AtomicFileWriter::CreateTemporary(std::string tmp_path,
                                                           AtomicFileOptions options) {
  if (options.fault) {
    if (const int e = options.fault("create", tmp_path); e != 0) {
      return ErrnoError(e, "create", tmp_path);
    }
  }
  const int fd = ::open(tmp_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, options.mode);
  if (fd < 0) return ErrnoError(errno, "create", tmp_path);
  return AtomicFileWriter("", std::move(tmp_path), fd, std::move(options));
}

AtomicFileWriter::AtomicFileWriter(AtomicFileWriter&& o) noexcept
    : path_(std::move(o.path_)),
      tmp_path_(std::move(o.tmp_path_)),
      fd_(std::exchange(o.fd_, -1)),
      options_(std::move(o.options_)),
      committed_(std::exchange(o.committed_, true)) {}

int AtomicFileWriter::Fault(std::string_view call) const {
  return options_.fault ? options_.fault(call, tmp_path()) : 0;
}

AtomicFileWriter::~AtomicFileWriter() {
  if (!committed_) Abandon();
}

void AtomicFileWriter::Abandon() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ::unlink(tmp_path().c_str());
  committed_ = true;  // nothing left to clean up
}

Status AtomicFileWriter::Append(std::string_view bytes) {
  GYROCAL_CHECK(fd_ >= 0, "AtomicFileWriter::Append after Commit");
  if (const int e = Fault("write"); e != 0) return ErrnoError(e, "write", tmp_path());
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return ErrnoError(errno, "write", tmp_path());
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return Status::Ok();
}

Status AtomicFileWriter::Sync() {
  GYROCAL_CHECK(fd_ >= 0, "AtomicFileWriter::Sync after Commit or a failed Sync");
  // After a failed fsync the kernel may have dropped the dirty pages: what the file holds is
  // unknown, so it is never committed.
  if (const int e = Fault("fsync"); e != 0 || ::fsync(fd_) != 0) {
    Status s = ErrnoError(e != 0 ? e : errno, "write", tmp_path());
    Abandon();
    return s;
  }
  return Status::Ok();
}

Status AtomicFileWriter::Commit() {
  GYROCAL_CHECK(!path_.empty(), "AtomicFileWriter::Commit of a temporary without a name");
  return CommitAs(path_);
}

Status AtomicFileWriter::CommitAs(const std::string& path) {
  GYROCAL_CHECK(fd_ >= 0, "AtomicFileWriter::Commit twice");
  path_ = path;
  // Without the fsync a power loss after the rename can leave an empty file under the
  // final name (the rename reaches the disk before the data).
  GYROCAL_RETURN_IF_ERROR(Sync());
  const int fd = std::exchange(fd_, -1);
  if (::close(fd) != 0) {
    Status s = ErrnoError(errno, "write", tmp_path());
    Abandon();
    return s;
  }
  if (const int e = Fault("rename"); e != 0 || ::rename(tmp_path().c_str(), path_.c_str()) != 0) {
    Status s = ErrnoError(e != 0 ? e : errno, "rename '" + tmp_path() + "' to", path_);
    Abandon();
    return s;
  }
  committed_ = true;
  // Make the rename itself durable. A caller that promises the file to others (the store
  // inserts a row naming it) needs this to succeed; for the others the file is already
  // complete under its name, and failing here would lose nothing that was promised.
  Status synced = SyncDirectory(ParentDirectory(path_));
  if (const int e = Fault("fsync directory"); e != 0) {
    synced = ErrnoError(e, "fsync directory", ParentDirectory(path_));
  }
  // The temporary's own entry is gone once the rename is durable; its directory's fsync only
  // hurries that along.
  if (ParentDirectory(tmp_path()) != ParentDirectory(path_)) {
    (void)SyncDirectory(ParentDirectory(tmp_path()));
  }
  return options_.require_directory_sync ? synced : Status::Ok();
}

Status WriteFileAtomically(const std::string& path, std::string_view bytes,
                           AtomicFileOptions options) {
  GYROCAL_ASSIGN_OR_RETURN(AtomicFileWriter w, AtomicFileWriter::Create(path, options));
  GYROCAL_RETURN_IF_ERROR(w.Append(bytes));
  return w.Commit();
}

Status CreateDirectoryDurably(const std::string& path) {
  if (::mkdir(path.c_str(), 0755) == 0) return SyncDirectory(ParentDirectory(path));
  if (errno == EEXIST) return Status::Ok();
  return ErrnoError(errno, "create directory", path);
}

Status SyncDirectory(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return ErrnoError(errno, "open directory", path);
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  return rc == 0 ? Status::Ok() : ErrnoError(err, "fsync directory", path);
}

}  // namespace gyrocal::io
