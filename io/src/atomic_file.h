// A file written through a temporary beside it and renamed into place on
// commit(), so readers never see a half-written file and a failure leaves an
// existing file as it was.
#pragma once

#include <string>
#include <string_view>

#include "io_common.h"
#include "pare/core/status.h"
#include "pare/core/temp_files.h"

namespace pare::io::detail {

// Writes all of `bytes` to `fd`, again after EINTR; 0, or the errno that
// stopped it (EIO for a write that made no progress).
int write_fully(int fd, std::string_view bytes);

class AtomicFile final : public ByteSink {
 public:
  AtomicFile() = default;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  // Removes the temporary unless commit() succeeded.
  ~AtomicFile() override;

  // Creates ".NAME.tmp-PID-RANDOM" in the directory of `path`.
  Status open(const std::string& path);
  Status write(std::string_view bytes) override;
  // fsync, close, rename over `path`, then fsync the directory (best effort:
  // the rename has already happened, so a failing directory fsync is not reported).
  Status commit();
  // Closes and removes the temporary; safe to call more than once.
  void abort();

  const std::string& temp_path() const { return temp_path_; }

 private:
  Status fail(std::string_view what, int err);

  std::string path_;
  std::string dir_;
  std::string temp_path_;
  TempRegistration registration_;  // removed by a terminating signal until committed
  int fd_ = -1;
  bool committed_ = false;
};

}  // namespace pare::io::detail
