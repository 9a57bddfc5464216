// ErrnoError: the one errno → Status map of gyrocal's file I/O (the gyrocal::io readers
// and writers, atomic_file.h, and through it the store's blob files and data directory).
//
//   errno                                   code                 the condition
//   ENOENT, ENOTDIR                         NOT_FOUND            a path component is missing
//                                                                or is not a directory
//   EACCES, EPERM, EROFS                    PERMISSION_DENIED    permission bits, or a
//                                                                read-only file system
//   EISDIR, ELOOP, ENAMETOOLONG, EINVAL     INVALID_ARGUMENT     the path cannot name such
//                                                                a file
//   ENOSPC, EDQUOT, ENOMEM, EFBIG           RESOURCE_EXHAUSTED   disk, quota, memory, size
//   EEXIST                                  ALREADY_EXISTS
//   any other (EIO, EINTR, EAGAIN, EBUSY,   UNAVAILABLE          may pass if tried again
//   EMFILE, ...)
//
// Thread-safe.
#pragma once

#include <string_view>

#include "gyrocal/common/status.h"

namespace gyrocal::io {

// "cannot <verb> '<path>': <strerror text>", with the code of the table above.
Status ErrnoError(int err, std::string_view verb, std::string_view path);

}  // namespace gyrocal::io
