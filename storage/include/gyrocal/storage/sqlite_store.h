// SqliteStore: the embedded Store (docs/storage.md). One database file
// "<data_dir>/gyrocal.db" (WAL, synchronous=FULL, foreign keys on, busy timeout 5 s) and
// blob files under "<data_dir>/blobs/". Migrations run at Open. Errors of the data
// directory and the blob files carry the codes of the io errno map (gyrocal/io/os_error.h:
// PERMISSION_DENIED, RESOURCE_EXHAUSTED, NOT_FOUND, ...).
//
// Thread-safety: all methods are safe from any thread; one connection is shared and
// every call is serialised by a mutex (a single writer; write transactions use BEGIN
// IMMEDIATE). Concurrent writes are group-committed: several calls share one transaction
// and one fsync, each in its own savepoint, and each returns after that commit. Only one
// SqliteStore per data directory per process; other processes may read (gyrocal verify).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "gyrocal/common/status.h"
#include "gyrocal/storage/store.h"

namespace gyrocal::storage {

struct SqliteStoreOptions {
  // Test seam for file-system faults in the blob files (io::AtomicFileOptions::fault): a
  // non-zero return is the errno of that OS call (ENOSPC: RESOURCE_EXHAUSTED, EIO:
  // UNAVAILABLE, as gyrocal/io/os_error.h maps them). Empty: none.
  std::function<int(std::string_view call, const std::string& path)> blob_fault;
  // Remove the temporaries of streamed blobs (Store::BeginBlob) that an earlier process left
  // in "<data_dir>/blobs/incoming/" when it died mid-write. Only for the process that owns
  // the directory's writes (gyrocal serve, under its serve.lock): another process's
  // temporaries may still be in use.
  bool remove_stale_temporaries = false;
};

// Creates `data_dir` (one level) when missing, opens or creates the database, and applies
// pending migrations. FAILED_PRECONDITION when the database is newer than this binary.
Result<std::unique_ptr<Store>> OpenSqliteStore(const std::string& data_dir,
                                               SqliteStoreOptions options = {});

// The database file inside a data directory.
std::string SqliteDbPath(const std::string& data_dir);

}  // namespace gyrocal::storage
