// Small pieces the daemon and the client share: randomness for ids and
// tokens, a constant-time comparison, wall-clock stamps, input path checks
// and a streaming atomic file.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "pare/core/errno_text.h"
#include "pare/core/status.h"

namespace pare::server::detail {

// `bytes` random bytes from the kernel (getrandom), as lowercase hex.
std::string random_hex(std::size_t bytes);

// Time independent of where the strings first differ, so a token cannot be
// guessed one byte at a time from response latency.
bool constant_time_equal(std::string_view a, std::string_view b);

std::int64_t now_ms();                 // Unix time, milliseconds
std::string iso_utc(std::int64_t ms);  // 2024-05-01T12:00:00.123Z

using ::pare::errno_text;  // core's thread-safe strerror

// The input rule when a job starts: an absolute path whose realpath is a
// regular file this process can open for reading, or a directory (a DICOM
// folder). Devices, FIFOs and sockets are refused, so a job can never block
// on or read from anything but a file. (Submission checks more: input_check.h.)
Result<std::string> checked_input_path(const std::string& path);

Result<std::string> read_small_file(const std::string& path, std::size_t max_bytes);

// A file written in pieces and renamed into place only by commit(); the
// destructor removes an uncommitted temporary.
class StreamingFile {
 public:
  StreamingFile() = default;
  ~StreamingFile();
  StreamingFile(const StreamingFile&) = delete;
  StreamingFile& operator=(const StreamingFile&) = delete;

  Status open(const std::string& path);
  Status write(const char* data, std::size_t size);
  Status commit();  // fsync, rename
  void abort();

 private:
  std::string path_, temp_;
  int fd_ = -1;
};

}  // namespace pare::server::detail
