// Durable file writes: the one implementation of the OS sequence that makes a file appear
// under its final name complete or not at all (temporary, fsync, rename, fsync of the
// directory), and of durable directory creation. The record writers (writers.h) and the
// store's blob files (docs/storage.md, Blobs) are built on it.
//
// The bytes go to "<path>.tmp"; Commit() flushes them to disk, renames the temporary over
// `path` and fsyncs the directory, so a crash or a failed write never leaves a half-written
// file under the final name, and an existing file there is replaced only on success. A file
// whose name is known only once its last byte is written (a content-addressed blob, named by
// its hash) is written to a temporary of the caller's choosing (CreateTemporary) and named at
// CommitAs, by the same sequence.
//
// Errors name the file and carry the codes of ErrnoError (os_error.h).
//
// Thread-safety: writers of distinct paths are independent; two writers of the same path
// at once share the temporary name and must be serialised by the caller. An
// AtomicFileWriter is move-only and not thread-safe.
#pragma once

#include <sys/types.h>

#include <functional>
#include <string>
#include <string_view>
#include <utility>

#include "gyrocal/common/status.h"

namespace gyrocal::io {

struct AtomicFileOptions {
  mode_t mode = 0644;  // permission bits of the new file (the umask applies)
  // true: Commit fails when the directory cannot be fsynced after the rename (the file is
  // then complete under its name, but a power loss could still undo the rename). false:
  // that fsync is best effort.
  bool require_directory_sync = false;
  // Test seam for file-system faults: called before each OS call of the write ("create",
  // "write", "fsync", "rename", "fsync directory") with the call's name and the file's path;
  // a non-zero return is taken as that call's errno (ENOSPC, EIO, ...), and the call fails
  // as the OS would have failed it. Empty: no faults.
  std::function<int(std::string_view call, const std::string& path)> fault;
};

class AtomicFileWriter {
 public:
  // Creates "<path>.tmp" as a new file with options.mode; a temporary left there (by a
  // crash, say) is removed first.
  static Result<AtomicFileWriter> Create(std::string path, AtomicFileOptions options = {});
  // Creates `tmp_path` as a new file with options.mode, with no final name yet: CommitAs
  // gives it one. The caller picks a name no other writer uses (ALREADY_EXISTS when the
  // file exists: it is never removed here, it may be another writer's). The directory of
  // `tmp_path` must be on the file system of the final name's (rename(2)).
  static Result<AtomicFileWriter> CreateTemporary(std::string tmp_path,
                                                  AtomicFileOptions options = {});

  ~AtomicFileWriter();  // removes the temporary unless committed
  AtomicFileWriter(AtomicFileWriter&& o) noexcept;
  AtomicFileWriter& operator=(AtomicFileWriter&&) = delete;
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  // Writes all of `bytes` (unbuffered: callers pass large blocks).
  Status Append(std::string_view bytes);
  // fsyncs what was appended so far, so that the fsync of Commit has little left to do (a
  // caller can flush a large file before it takes a lock for the rename). On an error the
  // temporary is removed: the writer is spent (no Append or Commit may follow).
  Status Sync();
  // fsync, close, rename over the final path, then fsync the directory. On an error before
  // the rename the temporary is removed and `path` is as it was. Only for a writer made by
  // Create.
  Status Commit();
  // Commit under `path` (for a writer made by CreateTemporary, or another name than
  // Create's): the directory of `path` is fsynced as by Commit, the temporary's directory too
  // when it is another one (best effort: the rename is durable once `path`'s is).
  Status CommitAs(const std::string& path);

  const std::string& temporary_path() const { return tmp_path_; }

 private:
  AtomicFileWriter(std::string path, std::string tmp_path, int fd, AtomicFileOptions options)
      : path_(std::move(path)),
        tmp_path_(std::move(tmp_path)),
        fd_(fd),
        options_(std::move(options)) {}
  // The injected errno of `call`, or 0.
  int Fault(std::string_view call) const;
  const std::string& tmp_path() const { return tmp_path_; }
  void Abandon();

  std::string path_;  // empty until CommitAs for a writer made by CreateTemporary
  std::string tmp_path_;
  int fd_ = -1;  // -1 once closed
  AtomicFileOptions options_;
  bool committed_ = false;
};

// Create, Append(bytes), Commit.
Status WriteFileAtomically(const std::string& path, std::string_view bytes,
                           AtomicFileOptions options = {});

// Creates the directory `path` (mode 0755, the umask applies) and fsyncs its parent, so
// that the new entry survives a crash. OK when `path` exists already.
Status CreateDirectoryDurably(const std::string& path);

// fsyncs the directory `path`: the entries created, renamed or removed in it survive a
// crash.
Status SyncDirectory(const std::string& path);

}  // namespace gyrocal::io
