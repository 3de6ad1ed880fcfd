#include "util.h"

#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

namespace pare::server::detail {

std::string random_hex(std::size_t bytes) {
  std::vector<unsigned char> buf(bytes);
  std::size_t got = 0;
  while (got < bytes) {
    const ssize_t n = ::getrandom(buf.data() + got, bytes - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      std::abort();  // note: no kernel randomness means no safe token; refuse to run on
    }
    got += std::size_t(n);
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  s.reserve(bytes * 2);
  for (unsigned char c : buf) {
    s.push_back(kHex[c >> 4]);
    s.push_back(kHex[c & 15]);
  }
  return s;
}

bool constant_time_equal(std::string_view a, std::string_view b) {
  // The length is not secret (every token has the same one); the content is.
  if (a.size() != b.size()) return false;
  volatile unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff = diff | static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string iso_utc(std::int64_t ms) {
  const std::time_t secs = std::time_t(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, int(ms % 1000));
  return buf;
}

Result<std::string> checked_input_path(const std::string& path) {
  if (path.empty() || path[0] != '/')
    return Status(ErrorCode::InvalidArgument, "input '" + path + "': must be an absolute path");
  if (path.size() > PATH_MAX) return Status(ErrorCode::InvalidArgument, "input: path too long");
  char resolved[PATH_MAX];
  if (!::realpath(path.c_str(), resolved))
    return Status(ErrorCode::InvalidArgument, "input '" + path + "': " + errno_text(errno));
  struct stat st {};
  if (::stat(resolved, &st) != 0)
    return Status(ErrorCode::InvalidArgument, "input '" + path + "': " + errno_text(errno));
  if (S_ISDIR(st.st_mode)) return std::string(resolved);  // a DICOM folder: its reader lists and checks it
  if (!S_ISREG(st.st_mode)) return Status(ErrorCode::InvalidArgument, "input '" + path + "': not a regular file");
  // note: O_NONBLOCK so that a FIFO swapped in after the stat cannot hang the open.
  const int fd = ::open(resolved, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) return Status(ErrorCode::InvalidArgument, "input '" + path + "': " + errno_text(errno));
  struct stat fst {};
  const bool regular = ::fstat(fd, &fst) == 0 && S_ISREG(fst.st_mode);
  ::close(fd);
  if (!regular) return Status(ErrorCode::InvalidArgument, "input '" + path + "': not a regular file");
  return std::string(resolved);
}

Result<std::string> read_small_file(const std::string& path, std::size_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) return Status(ErrorCode::IoError, path + ": " + errno_text(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || std::size_t(st.st_size) > max_bytes) {
    ::close(fd);
    return Status(ErrorCode::IoError, path + ": not a regular file of at most " + std::to_string(max_bytes) + " bytes");
  }
  std::string out(std::size_t(st.st_size), '\0');
  std::size_t got = 0;
  while (got < out.size()) {
    const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += std::size_t(n);
  }
  ::close(fd);
  out.resize(got);
  return out;
}

StreamingFile::~StreamingFile() { abort(); }

void StreamingFile::abort() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!temp_.empty()) {
    ::unlink(temp_.c_str());
    temp_.clear();
  }
}

Status StreamingFile::open(const std::string& path) {
  abort();
  path_ = path;
  const std::size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  if (base.empty() || base == "." || base == "..")
    return Status(ErrorCode::InvalidArgument, path + ": names a directory");
  for (int attempt = 0; attempt < 16; ++attempt) {
    std::string tmp = dir + "." + base + ".tmp-" + std::to_string(::getpid()) + "-" + random_hex(6);
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      fd_ = fd;
      temp_ = std::move(tmp);
      return Status::ok();
    }
    if (errno != EEXIST) return Status(ErrorCode::IoError, path + ": " + errno_text(errno));
  }
  return Status(ErrorCode::IoError, path + ": no unique temporary name");
}

Status StreamingFile::write(const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd_, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      abort();
      return Status(ErrorCode::IoError, path_ + ": write: " + errno_text(err));
    }
    data += n;
    size -= std::size_t(n);
  }
  return Status::ok();
}

Status StreamingFile::commit() {
  if (fd_ < 0) return Status(ErrorCode::Internal, path_ + ": commit without open");
  if (::fsync(fd_) != 0 || ::close(fd_) != 0) {
    const int err = errno;
    fd_ = -1;
    abort();
    return Status(ErrorCode::IoError, path_ + ": " + errno_text(err));
  }
  fd_ = -1;
  if (::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    abort();
    return Status(ErrorCode::IoError, path_ + ": rename: " + errno_text(err));
  }
  temp_.clear();
  return Status::ok();
}

}  // namespace pare::server::detail
