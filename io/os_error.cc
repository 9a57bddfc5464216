#include "gyrocal/io/os_error.h"

#include <cerrno>
#include <cstring>
#include <string>

namespace gyrocal::io {

namespace {

StatusCode CodeFor(int err) {
  switch (err) {
    case ENOENT:
    case ENOTDIR:
      return StatusCode::kNotFound;
    case EACCES:
    case EPERM:
    case EROFS:
      return StatusCode::kPermissionDenied;
    case EISDIR:
    case ELOOP:
    case ENAMETOOLONG:
    case EINVAL:
      return StatusCode::kInvalidArgument;
    case ENOSPC:
    case EDQUOT:
    case ENOMEM:
    case EFBIG:
      return StatusCode::kResourceExhausted;
    case EEXIST:
      return StatusCode::kAlreadyExists;
    default:
      // I/O errors, interrupted or busy calls, descriptor limits: none says that the
      // request was wrong, and UNAVAILABLE is the code that callers retry.
      return StatusCode::kUnavailable;
  }
}

}  // namespace

Status ErrnoError(int err, std::string_view verb, std::string_view path) {
  // The GNU strerror_r (glibc with _GNU_SOURCE, which g++ defines) returns the text,
  // possibly a static string rather than `buf`; unlike strerror it is thread-safe.
  char buf[128];
  const char* text = strerror_r(err, buf, sizeof buf);
  std::string message = "cannot ";
  message += verb;
  message += " '";
  message += path;
  message += "': ";
  message += text;
  return Status(CodeFor(err), std::move(message));
}

}  // namespace gyrocal::io
