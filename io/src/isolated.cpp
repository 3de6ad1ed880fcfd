#include "isolated.h"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstring>

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define PARE_ISOLATED_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define PARE_ISOLATED_SANITIZED 1
#endif
#if defined(PARE_ISOLATED_SANITIZED) && __has_include(<sanitizer/common_interface_defs.h>)
#include <sanitizer/common_interface_defs.h>
#define PARE_ISOLATED_DEATH_CALLBACK 1
#endif

#include "pare/core/errno_text.h"

namespace pare::io::detail {
namespace {

using Clock = std::chrono::steady_clock;

// A fresh child after this many requests, so whatever the decoder leaks or
// fragments in one long-lived process (a fuzzer's millions of inputs) stays bounded.
constexpr std::size_t kCallsPerChild = 20000;

// Frames on the socket: an 8-byte little-endian length, then the bytes.
void put_length(char* out, std::uint64_t n) {
  for (int k = 0; k < 8; ++k) out[k] = char(n >> (8 * k) & 0xff);
}
std::uint64_t get_length(const char* in) {
  std::uint64_t n = 0;
  for (int k = 0; k < 8; ++k) n |= std::uint64_t(std::uint8_t(in[k])) << (8 * k);
  return n;
}

// The child's side: blocking, and any failure ends the child quietly (the parent sees EOF).
bool child_read(int fd, char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t r = ::read(fd, p, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r, n -= std::size_t(r);
  }
  return true;
}
bool child_write(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t r = ::send(fd, p, n, MSG_NOSIGNAL);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r, n -= std::size_t(r);
  }
  return true;
}

[[noreturn]] void child_main(int fd, pid_t parent, IsolatedWorker::Serve serve) {
  // Dies with the parent, and never runs the parent's handlers (a handler that
  // removes the parent's temporary files, a fuzzer's crash report): a fault here
  // must end this process only, by its own signal, for the parent to read.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(0);
  for (int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP, SIGSYS, SIGTERM, SIGHUP, SIGPIPE, SIGALRM,
                  SIGUSR1, SIGUSR2, SIGXCPU, SIGXFSZ, SIGCHLD})
    std::signal(sig, SIG_DFL);
  // A terminal's Ctrl-C reaches the whole process group: the parent decides what it means.
  std::signal(SIGINT, SIG_IGN);
  std::signal(SIGQUIT, SIG_IGN);
  sigset_t none;
  sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
#ifdef PARE_ISOLATED_DEATH_CALLBACK
  // note: under a sanitizer the death callback is the fuzzer's (it would write a
  // crash reproducer from here); a sanitizer report in the child stays the child's.
  __sanitizer_set_death_callback(nullptr);
#endif
  // Only the socket and stderr stay open: the child must not hold the parent's
  // pipes, sockets or output files open after the parent closes them.
  if (fd != 3) {
    if (::dup2(fd, 3) < 0) ::_exit(0);
    fd = 3;
  }
  ::close_range(4, ~0u, 0);
  if (const int null = ::open("/dev/null", O_RDWR); null >= 0) {
    ::dup2(null, 0), ::dup2(null, 1);
    if (null > 3) ::close(null);
  }
  std::string request;
  for (;;) {
    char head[8];
    if (!child_read(fd, head, 8)) ::_exit(0);
    request.resize(get_length(head));
    if (!child_read(fd, request.data(), request.size())) ::_exit(0);
    std::string reply;
    try {
      reply = serve(request);
    } catch (...) {
      ::_exit(70);
    }
    put_length(head, reply.size());
    if (!child_write(fd, head, 8) || !child_write(fd, reply.data(), reply.size())) ::_exit(0);
  }
}

std::string seconds_text(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", s);
  return b;
}

}  // namespace

IsolatedWorker::~IsolatedWorker() {
  if (pid_ > 0 && owner_ == ::getpid()) {
    // The child ends on EOF; reap it so no zombie outlives the worker.
    ::close(fd_);
    int st = 0;
    while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
    }
  }
}

void IsolatedWorker::close_child() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1, pid_ = -1, calls_ = 0;
}

Status IsolatedWorker::start(std::string_view file) {
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
    return Status(ErrorCode::IoError, std::string(file) + ": cannot start " + what_ + "'s process: socketpair: " +
                                          errno_text(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    ::close(sv[0]), ::close(sv[1]);
    return Status(ErrorCode::IoError, std::string(file) + ": cannot start " + what_ + "'s process: fork: " +
                                          errno_text(e));
  }
  if (pid == 0) {
    ::close(sv[0]);
    child_main(sv[1], parent, serve_);
  }
  ::close(sv[1]);
  ::fcntl(sv[0], F_SETFL, ::fcntl(sv[0], F_GETFL) | O_NONBLOCK);
  fd_ = sv[0], pid_ = pid, owner_ = parent, calls_ = 0;
  return Status::ok();
}

Status IsolatedWorker::stopped(std::string_view file, const std::string& why) {
  int st = 0;
  const pid_t pid = pid_;
  if (!why.empty()) ::kill(pid, SIGKILL);
  pid_t r;
  while ((r = ::waitpid(pid, &st, 0)) < 0 && errno == EINTR) {
  }
  close_child();
  std::string m(file);
  if (!why.empty()) {
    m += ": " + why;
  } else if (r == pid && WIFSIGNALED(st)) {
    m += ": " + what_ + " crashed on it (signal " + std::to_string(WTERMSIG(st)) + ", " +
         (::strsignal(WTERMSIG(st)) ? ::strsignal(WTERMSIG(st)) : "?") +
         ") in its separate process, which pare stopped: the file is damaged or hostile";
  } else if (r == pid && WIFEXITED(st)) {
    m += ": " + what_ + "'s process ended on it (exit status " + std::to_string(WEXITSTATUS(st)) +
         "): the file is damaged or hostile";
  } else {
    m += ": " + what_ + "'s process ended on it: the file is damaged or hostile";
  }
  return Status(ErrorCode::InvalidInput, std::move(m));
}

Result<std::string> IsolatedWorker::call(std::string_view request, std::string_view file, double timeout_seconds,
                                         std::size_t max_reply) {
  std::lock_guard lock(mutex_);
  // A fork of the parent inherited the socket: that child belongs to the original.
  if (pid_ > 0 && owner_ != ::getpid()) close_child();
  if (pid_ > 0 && calls_ >= kCallsPerChild) {
    ::close(fd_);
    fd_ = -1;
    int st = 0;
    while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
    }
    close_child();
  }
  if (pid_ < 0)
    if (Status s = start(file); !s) return s;
  ++calls_;

  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(timeout_seconds));
  const std::string late = what_ + " did not finish within " + seconds_text(timeout_seconds) +
                           " s on it; pare stopped its process (a damaged or hostile file?)";
  // Moves `n` bytes in or out before the deadline. 1: done, 0: the child is gone, -1: late.
  auto transfer = [&](bool out, char* p, std::size_t n) -> int {
    while (n > 0) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0) return -1;
      pollfd pfd{fd_, short(out ? POLLOUT : POLLIN), 0};
      const int ready = ::poll(&pfd, 1, int(std::min<long long>(left, 1 << 30)));
      if (ready < 0 && errno == EINTR) continue;
      if (ready < 0) return 0;
      if (ready == 0) continue;
      const ssize_t r = out ? ::send(fd_, p, n, MSG_NOSIGNAL) : ::recv(fd_, p, n, 0);
      if (r < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
      if (r <= 0) return 0;
      p += r, n -= std::size_t(r);
    }
    return 1;
  };
  auto failed = [&](int rc) { return stopped(file, rc < 0 ? late : std::string()); };

  char head[8];
  put_length(head, request.size());
  if (int rc = transfer(true, head, 8); rc != 1) return failed(rc);
  if (int rc = transfer(true, const_cast<char*>(request.data()), request.size()); rc != 1) return failed(rc);
  if (int rc = transfer(false, head, 8); rc != 1) return failed(rc);
  const std::uint64_t n = get_length(head);
  if (n > max_reply)
    return stopped(file, what_ + "'s process sent a " + std::to_string(n) + "-byte reply, more than the " +
                             std::to_string(max_reply) + " expected; pare stopped it");
  std::string reply(n, '\0');
  if (int rc = transfer(false, reply.data(), reply.size()); rc != 1) return failed(rc);
  return reply;
}

}  // namespace pare::io::detail
