// A helper process for code that must not take pare down with it: a
// third-party decoder fed untrusted bytes that may abort (Debian's GDCM keeps
// its asserts), crash or loop. The child is forked once and answers requests
// with a plain function; the bytes it works on travel in the request, so it
// needs nothing of the parent's state after the fork. A child that dies or
// overruns its time becomes an error naming the file, and the next call
// starts a fresh child.
#pragma once

#include <cstddef>
#include <mutex>
#include <string>
#include <string_view>

#include <sys/types.h>

#include "pare/core/status.h"

namespace pare::io::detail {

class IsolatedWorker {
 public:
  // Runs in the child, once per request. It must not throw; what it returns is the reply.
  using Serve = std::string (*)(std::string_view request);

  // `what` names the worker in errors ("GDCM").
  IsolatedWorker(Serve serve, std::string what) : serve_(serve), what_(std::move(what)) {}
  ~IsolatedWorker();
  IsolatedWorker(const IsolatedWorker&) = delete;
  IsolatedWorker& operator=(const IsolatedWorker&) = delete;

  // One request and its reply, at most `timeout_seconds` for the round trip
  // and at most `max_reply` bytes back. `file` names the input in errors:
  //   "<file>: GDCM crashed on it (signal 6, Aborted) ..." or "... did not finish within 60 s ...".
  // One call at a time (callers from several threads queue here).
  Result<std::string> call(std::string_view request, std::string_view file, double timeout_seconds,
                           std::size_t max_reply);

  // The child's process id, or -1 when none runs (tests).
  pid_t child() const { return pid_; }

 private:
  Status start(std::string_view file);
  Status stopped(std::string_view file, const std::string& why);  // kills and reaps the child
  void close_child();

  Serve serve_;
  std::string what_;
  std::mutex mutex_;
  pid_t pid_ = -1;
  pid_t owner_ = -1;  // the process that forked the child (a forked copy of the parent must not share it)
  int fd_ = -1;
  std::size_t calls_ = 0;
};

}  // namespace pare::io::detail
