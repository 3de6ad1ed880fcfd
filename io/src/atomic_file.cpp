// Atomic replace on POSIX: write a uniquely named temporary in the target's
// directory (rename is only atomic within one filesystem), fsync it so the
// data is on disk before the name points at it, then rename(2) over the target.
#include "atomic_file.h"
#include "pare/core/errno_text.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace pare::io::detail {
namespace {}  // namespace

AtomicFile::~AtomicFile() {
  if (!committed_) abort();
}

Status AtomicFile::fail(std::string_view what, int err) {
  abort();
  std::string m = path_;
  m.append(": ").append(what).append(": ").append(errno_text(err));
  return Status(ErrorCode::IoError, std::move(m));
}

Status AtomicFile::open(const std::string& path) {
  path_ = path;
  if (path.empty()) return Status(ErrorCode::InvalidArgument, "write: empty output path");
  const std::size_t slash = path.rfind('/');
  dir_ = slash == std::string::npos ? std::string(".") : path.substr(0, slash == 0 ? 1 : slash);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  if (base.empty() || base == "." || base == "..")
    return Status(ErrorCode::InvalidArgument, path + ": output path names a directory");

  for (int attempt = 0; attempt < 100; ++attempt) {
    std::string tmp = (slash == std::string::npos ? std::string() : path.substr(0, slash + 1)) + "." + base + ".tmp-" +
                      unique_temp_suffix();
    // Registered before it exists, so no signal can fall between the two.
    registration_ = TempRegistration(tmp, TempKind::File);
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      fd_ = fd;
      temp_path_ = std::move(tmp);
      return Status::ok();
    }
    const int err = errno;
    registration_.release();
    if (err != EEXIST) {
      std::string m = path_;
      m.append(": cannot create a temporary file in '").append(dir_).append("': ").append(errno_text(err));
      return Status(ErrorCode::IoError, std::move(m));
    }
  }
  return Status(ErrorCode::IoError, path_ + ": cannot find a free temporary file name in '" + dir_ + "'");
}

int write_fully(int fd, std::string_view bytes) {
  const char* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    if (n == 0) return EIO;
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return 0;
}

Status AtomicFile::write(std::string_view bytes) {
  if (fd_ < 0) return Status(ErrorCode::Internal, path_ + ": write on a closed file");
  if (const int err = write_fully(fd_, bytes)) return fail("write failed", err);
  return Status::ok();
}

Status AtomicFile::commit() {
  if (fd_ < 0) return Status(ErrorCode::Internal, path_ + ": commit on a closed file");
  if (::fsync(fd_) != 0) return fail("fsync failed", errno);
  const int fd = fd_;
  fd_ = -1;
  // close can report a deferred write error (NFS, quota): then the data is not safe.
  if (::close(fd) != 0) return fail("close failed", errno);
  if (::rename(temp_path_.c_str(), path_.c_str()) != 0) return fail("rename failed", errno);
  committed_ = true;
  registration_.release();
  const int dfd = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
  return Status::ok();
}

void AtomicFile::abort() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!committed_ && !temp_path_.empty()) {
    ::unlink(temp_path_.c_str());
    registration_.release();
    temp_path_.clear();
  }
}

}  // namespace pare::io::detail
