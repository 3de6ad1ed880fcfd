#include "termination.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "pare/core/temp_files.h"

namespace pare::cli {
namespace {

void say(const char* s) {
  // write(2) is async-signal-safe; a short write to stderr is not worth retrying.
  ssize_t r = ::write(2, s, std::strlen(s));
  (void)r;
}

void on_termination(int sig) {
  const int saved_errno = errno;
  say(sig == SIGINT   ? "\npare: interrupted (SIGINT)\n"
      : sig == SIGHUP ? "\npare: hung up (SIGHUP)\n"
                      : "\npare: terminated (SIGTERM)\n");
  remove_registered_temporaries();
  errno = saved_errno;
  // SA_RESETHAND restored the default action; the re-raised signal is
  // delivered when this handler returns and ends the process with it.
  ::raise(sig);
}

}  // namespace

void remove_temporaries_on_termination() {
  struct sigaction sa {};
  sa.sa_handler = on_termination;
  sa.sa_flags = SA_RESETHAND;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGTERM, SIGINT, SIGHUP}) sigaddset(&sa.sa_mask, sig);
  for (int sig : {SIGTERM, SIGINT, SIGHUP}) ::sigaction(sig, &sa, nullptr);
}

}  // namespace pare::cli
