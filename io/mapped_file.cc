#include "gyrocal/io/mapped_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <utility>

#include "gyrocal/io/os_error.h"

namespace gyrocal::io {

namespace {

// Closes a descriptor on every return path of Open.
class FdCloser {
 public:
  explicit FdCloser(int fd) : fd_(fd) {}
  ~FdCloser() { ::close(fd_); }
  FdCloser(const FdCloser&) = delete;
  FdCloser& operator=(const FdCloser&) = delete;

 private:
  int fd_;
};

}  // namespace

MappedFile::~MappedFile() {
  if (data_ != nullptr) ::munmap(const_cast<std::byte*>(data_), size_);
}

MappedFile::MappedFile(MappedFile&& o) noexcept
    : data_(std::exchange(o.data_, nullptr)),
      size_(std::exchange(o.size_, 0)),
      path_(std::move(o.path_)) {}

MappedFile& MappedFile::operator=(MappedFile&& o) noexcept {
  if (this != &o) {
    if (data_ != nullptr) ::munmap(const_cast<std::byte*>(data_), size_);
    data_ = std::exchange(o.data_, nullptr);
    size_ = std::exchange(o.size_, 0);
    path_ = std::move(o.path_);
  }
  return *this;
}

Result<MappedFile> MappedFile::Open(const std::string& path, bool populate) {
  // O_NONBLOCK so that opening a FIFO by mistake returns (and is rejected below) instead
  // of waiting for a writer; it has no effect on regular files.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return ErrnoError(errno, "open", path);
  FdCloser closer(fd);

  struct stat st {};
  if (::fstat(fd, &st) != 0) return ErrnoError(errno, "stat", path);
  // Linux opens a directory read-only without complaint; mmap would then fail obscurely.
  if (S_ISDIR(st.st_mode)) return ErrnoError(EISDIR, "open", path);
  if (!S_ISREG(st.st_mode)) {
    return InvalidArgumentError("cannot open '" + path + "': not a regular file");
  }

  MappedFile file;
  file.path_ = path;
  if (st.st_size == 0) return file;  // mmap of length 0 is an error; an empty span is not.

  const auto size = static_cast<std::size_t>(st.st_size);
  const int flags = MAP_PRIVATE | (populate ? MAP_POPULATE : 0);
  void* p = ::mmap(nullptr, size, PROT_READ, flags, fd, 0);
  if (p == MAP_FAILED) return ErrnoError(errno, "map", path);
  // Advisory: every reader in this library walks the file front to back.
  (void)::madvise(p, size, MADV_SEQUENTIAL);
  file.data_ = static_cast<const std::byte*>(p);
  file.size_ = size;
  return file;
}

void MappedFile::Release(std::size_t offset, std::size_t length) const {
  if (data_ == nullptr || offset >= size_) return;
  length = std::min(length, size_ - offset);
  const std::size_t page = PageSize();
  const std::size_t begin = (offset + page - 1) / page * page;
  std::size_t end = offset + length;
  // The mapping covers the last page whole; nothing past the end of the file is data.
  end = end == size_ ? (end + page - 1) / page * page : end / page * page;
  if (begin >= end) return;
  // MADV_DONTNEED on a read-only private file mapping only unmaps clean pages; a later
  // read faults them in again from the page cache. Failure leaves the pages resident,
  // which costs memory, not correctness.
  (void)::madvise(const_cast<std::byte*>(data_) + begin, end - begin, MADV_DONTNEED);
}

std::size_t MappedFile::PageSize() {
  static const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
  return page;
}

}  // namespace gyrocal::io
