#include "front.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <spdlog/spdlog.h>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

namespace pare::server::detail {

using Clock = std::chrono::steady_clock;

struct Connection {
  int fd = -1;
  std::string peer;  // the client's address: the unit of the per-client cap
  std::string buf;   // read and not yet consumed by a request
  Clock::time_point deadline;
  bool returning = false;  // back from a request (already counted), not new
  int served = 0;
};
using ConnectionPtr = std::unique_ptr<Connection>;

namespace {

char lower(char c) { return c >= 'A' && c <= 'Z' ? char(c - 'A' + 'a') : c; }

bool starts_with_ci(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (std::size_t i = 0; i < prefix.size(); ++i)
    if (lower(s[i]) != prefix[i]) return false;
  return true;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// A reply the front writes itself (the request never reached a route):
// best effort on a non-blocking socket, then the connection is closed.
void reply_and_forget(int fd, int status, const char* reason, const std::string& message) {
  const std::string body = "{\"error\":\"" + message + "\"}";
  const std::string out =
      "HTTP/1.1 " + std::to_string(status) + " " + reason +
      "\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: " + std::to_string(body.size()) +
      "\r\n\r\n" + body;
  [[maybe_unused]] const ssize_t n = ::send(fd, out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

void close_fd(int fd) {
  ::shutdown(fd, SHUT_RDWR);
  ::close(fd);
}

// note: a reset, not a FIN: a dropped connection leaves no TIME_WAIT behind,
// so a client reopening as fast as it is dropped does not use up loopback's
// ephemeral ports, which every other client of the machine shares.
void reset_fd(int fd) {
  const linger now{1, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_LINGER, &now, sizeof now);
  ::close(fd);
}

std::string peer_of(int fd) {
  sockaddr_storage a{};
  socklen_t len = sizeof a;
  if (::getpeername(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) return "?";
  char text[INET6_ADDRSTRLEN] = "?";
  if (a.ss_family == AF_INET)
    ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(&a)->sin_addr, text, sizeof text);
  else if (a.ss_family == AF_INET6)
    ::inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(&a)->sin6_addr, text, sizeof text);
  else
    return "local";
  return text;
}

bool wait_for(int fd, short events, int timeout_ms) {
  pollfd p{fd, events, 0};
  for (;;) {
    const int r = ::poll(&p, 1, timeout_ms);
    if (r < 0 && errno == EINTR) continue;
    return r > 0 && (p.revents & (events | POLLHUP | POLLERR));
  }
}

// The socket as httplib's parser sees it: the bytes the front read first,
// then the socket, each wait bounded. Sockets stay non-blocking throughout.
class BufferedStream final : public httplib::Stream {
 public:
  BufferedStream(int fd, std::string& buf, int read_timeout_ms, int write_timeout_ms)
      : fd_(fd), buf_(buf), read_ms_(read_timeout_ms), write_ms_(write_timeout_ms) {}
  ~BufferedStream() override { buf_.erase(0, pos_); }

  bool is_readable() const override { return pos_ < buf_.size() || wait_for(fd_, POLLIN, read_ms_); }
  bool is_writable() const override { return wait_for(fd_, POLLOUT, write_ms_); }

  ssize_t read(char* ptr, size_t size) override {
    if (pos_ < buf_.size()) {
      const std::size_t n = std::min(size, buf_.size() - pos_);
      std::memcpy(ptr, buf_.data() + pos_, n);
      pos_ += n;
      return ssize_t(n);
    }
    for (;;) {
      const ssize_t n = ::recv(fd_, ptr, size, 0);
      if (n >= 0) return n;
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return -1;
      if (!wait_for(fd_, POLLIN, read_ms_)) return -1;
    }
  }

  ssize_t write(const char* ptr, size_t size) override {
    // note: the head of the response is the first write; a route that said
    // "Connection: close" (a refusal before its body was read) must be taken
    // at its word, or the unread body would be parsed as the next request.
    if (!seen_head_) {
      seen_head_ = true;
      said_close_ = std::string_view(ptr, size).find("\r\nConnection: close\r\n") != std::string_view::npos;
    }
    for (;;) {
      const ssize_t n = ::send(fd_, ptr, size, MSG_NOSIGNAL);
      if (n >= 0) return n;
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return -1;
      if (!wait_for(fd_, POLLOUT, write_ms_)) return -1;
    }
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(::getpeername, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(::getsockname, ip, port); }
  socket_t socket() const override { return fd_; }

  bool said_close() const { return said_close_; }

 private:
  template <class F>
  void address(F get, std::string& ip, int& port) const {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    ip.clear();
    port = 0;
    if (get(fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0) return;
    char text[INET6_ADDRSTRLEN] = "";
    if (a.ss_family == AF_INET) {
      const auto* in = reinterpret_cast<sockaddr_in*>(&a);
      ::inet_ntop(AF_INET, &in->sin_addr, text, sizeof text);
      port = ntohs(in->sin_port);
    } else if (a.ss_family == AF_INET6) {
      const auto* in = reinterpret_cast<sockaddr_in6*>(&a);
      ::inet_ntop(AF_INET6, &in->sin6_addr, text, sizeof text);
      port = ntohs(in->sin6_port);
    }
    ip = text;
  }

  int fd_;
  std::string& buf_;
  std::size_t pos_ = 0;
  int read_ms_, write_ms_;
  bool seen_head_ = false, said_close_ = false;
};

// A request held in memory, its answer collected: answer()'s stream.
class MemoryStream final : public httplib::Stream {
 public:
  explicit MemoryStream(std::string_view in) : in_(in) {}
  bool is_readable() const override { return true; }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, size_t size) override {
    const std::size_t n = std::min(size, in_.size());
    std::memcpy(ptr, in_.data(), n);
    in_.remove_prefix(n);
    return ssize_t(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    out_.append(ptr, size);
    return ssize_t(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override { ip = "127.0.0.1", port = 1; }
  void get_local_ip_and_port(std::string& ip, int& port) const override { ip = "127.0.0.1", port = 2; }
  socket_t socket() const override { return 0; }
  std::string& out() { return out_; }

 private:
  std::string_view in_;
  std::string out_;
};

}  // namespace

RequestHead scan_request_head(std::string_view bytes, std::size_t max_bytes) {
  RequestHead h;
  const std::size_t end = bytes.substr(0, max_bytes).find("\r\n\r\n");
  if (end == std::string_view::npos) {
    if (bytes.size() >= max_bytes) h.state = RequestHead::State::TooLarge;
    return h;
  }
  h.state = RequestHead::State::Complete;
  h.size = end + 4;
  std::string_view rest = bytes.substr(0, end + 2);
  std::string_view target;
  for (bool first = true; !rest.empty(); first = false) {
    const std::size_t eol = rest.find("\r\n");
    const std::string_view line = rest.substr(0, eol);
    rest.remove_prefix(eol + 2);
    if (first) {
      const std::size_t a = line.find(' ');
      const std::size_t b = a == std::string_view::npos ? a : line.find(' ', a + 1);
      if (a != std::string_view::npos) target = line.substr(a + 1, b == std::string_view::npos ? b : b - a - 1);
    } else if (starts_with_ci(line, "content-length:")) {
      const std::string_view v = trim(line.substr(15));
      h.has_body = h.has_body || v.find_first_not_of('0') != std::string_view::npos;
    } else if (starts_with_ci(line, "transfer-encoding:")) {
      h.has_body = true;
    }
  }
  const std::string_view path = target.substr(0, target.find('?'));
  // note: the page's views and downloads build or re-encode meshes for seconds, and its
  // files are the largest answers: they go with the streams, never ahead of /health.
  h.streams = h.has_body || (path.size() >= 7 && path.substr(path.size() - 7) == "/result") ||
              path.find("/view/") != std::string_view::npos || path.find("/download/") != std::string_view::npos ||
              path.substr(0, 5) == "/web/";
  return h;
}

// A fixed set of threads over a queue of connections whose head is read.
class Pool {
 public:
  Pool(int threads, std::function<void(ConnectionPtr)> serve) : serve_(std::move(serve)) {
    for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { run(); });
  }
  ~Pool() { stop(); }

  void push(ConnectionPtr c) {
    {
      std::lock_guard lock(mutex_);
      queue_.push_back(std::move(c));
    }
    cv_.notify_one();
  }

  // Requests in progress finish; connections still queued are closed.
  void stop() {
    std::deque<ConnectionPtr> dropped;
    {
      std::lock_guard lock(mutex_);
      if (stopped_) return;
      stopped_ = true;
      dropped.swap(queue_);
    }
    cv_.notify_all();
    for (ConnectionPtr& c : dropped) close_fd(c->fd);
    for (std::thread& t : threads_) t.join();
  }

 private:
  void run() {
    for (;;) {
      ConnectionPtr c;
      {
        std::unique_lock lock(mutex_);
        cv_.wait(lock, [&] { return stopped_ || !queue_.empty(); });
        if (queue_.empty()) return;
        c = std::move(queue_.front());
        queue_.pop_front();
      }
      serve_(std::move(c));
    }
  }

  std::function<void(ConnectionPtr)> serve_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<ConnectionPtr> queue_;
  bool stopped_ = false;
  std::vector<std::thread> threads_;
};

struct GuardedServer::Front {
  Front(GuardedServer& server, const FrontLimits& limits) : server_(server), limits_(limits) {}
  ~Front() { stop(); }

  void start() {
    std::lock_guard lock(inbox_mutex_);
    if (running_ || stopping_) return;
    epoll_ = ::epoll_create1(EPOLL_CLOEXEC);
    wake_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = wake_;
    ::epoll_ctl(epoll_, EPOLL_CTL_ADD, wake_, &ev);
    auto run_one = [this](ConnectionPtr c) { this->serve(std::move(c)); };
    quick_ = std::make_unique<Pool>(std::max(1, limits_.quick_threads), run_one);
    stream_ = std::make_unique<Pool>(std::max(1, limits_.stream_threads), run_one);
    running_ = true;
    loop_ = std::thread([this] { run(); });
  }

  void stop() {
    {
      std::lock_guard lock(inbox_mutex_);
      if (!running_ || stopping_) return;
      stopping_ = true;
    }
    wake();
    loop_.join();
    quick_->stop();
    stream_->stop();
    for (ConnectionPtr& c : take_inbox()) close_fd(c->fd);
    ::close(epoll_);
    ::close(wake_);
  }

  // From the accept thread, and from workers between requests.
  void hand_in(ConnectionPtr c) {
    {
      std::lock_guard lock(inbox_mutex_);
      if (!stopping_) {
        inbox_.push_back(std::move(c));
        c = nullptr;
      }
    }
    if (c) close_fd(c->fd);
    wake();
  }

  void closed(const std::string& peer) {
    {
      std::lock_guard lock(inbox_mutex_);
      closed_.push_back(peer);
    }
    wake();
  }

  bool stopping() {
    std::lock_guard lock(inbox_mutex_);
    return stopping_;
  }

  FrontCounters counters() const {
    std::lock_guard lock(inbox_mutex_);
    return counters_;
  }

 private:
  void wake() {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_, &one, sizeof one);
  }

  std::vector<ConnectionPtr> take_inbox() {
    std::lock_guard lock(inbox_mutex_);
    std::vector<ConnectionPtr> v;
    v.swap(inbox_);
    return v;
  }

  void count(void (*bump)(FrontCounters&)) {
    std::lock_guard lock(inbox_mutex_);
    bump(counters_);
  }

  void run() {
    std::vector<epoll_event> events(64);
    Clock::time_point next_sweep = Clock::now();
    for (;;) {
      const int n = ::epoll_wait(epoll_, events.data(), int(events.size()), 50);
      if (stopping()) break;
      for (int i = 0; i < n; ++i) {
        const int fd = events[std::size_t(i)].data.fd;
        if (fd == wake_) {
          std::uint64_t v = 0;
          [[maybe_unused]] const ssize_t r = ::read(wake_, &v, sizeof v);
          continue;
        }
        on_readable(fd);
      }
      take_closed();
      for (ConnectionPtr& c : take_inbox()) admit(std::move(c));
      if (Clock::now() >= next_sweep) {
        sweep();
        next_sweep = Clock::now() + std::chrono::milliseconds(100);
      }
    }
    for (auto& [fd, c] : pending_) close_fd(fd);
    pending_.clear();
  }

  void take_closed() {
    std::vector<std::string> peers;
    {
      std::lock_guard lock(inbox_mutex_);
      peers.swap(closed_);
    }
    for (const std::string& p : peers) forget(p);
  }

  void forget(const std::string& peer) {
    if (auto it = per_client_.find(peer); it != per_client_.end() && --it->second <= 0) per_client_.erase(it);
    --total_;
  }

  // The connection to give up for a new one: of `peer` (or of anyone), one
  // waiting for its head. First one that sent part of a head and stalled
  // (what a slow client holds), then one that sent nothing yet, then one
  // between requests; the oldest first. note: a new connection that has
  // not been read yet is never the first choice, so a client reopening
  // hundreds of stalled connections cannot crowd out a quick request.
  Connection* oldest_pending(const std::string* peer) {
    Connection* best = nullptr;
    auto rank = [](const Connection& c) {
      return std::make_pair(c.buf.empty() ? (c.served > 0 ? 2 : 1) : 0, c.deadline);
    };
    for (auto& [fd, c] : pending_)
      if ((!peer || c->peer == *peer) && (!best || rank(*c) < rank(*best))) best = c.get();
    return best;
  }

  void admit(ConnectionPtr c) {
    if (!c->returning) {
      const bool client_full = per_client_[c->peer] >= limits_.max_per_client;
      const bool all_full = total_ >= limits_.max_connections;
      if (client_full || all_full) {
        Connection* victim = oldest_pending(client_full ? &c->peer : nullptr);
        if (!victim) {
          reply_and_forget(c->fd, 503, "Service Unavailable",
                           "too many connections from " + c->peer + " at once (at most " +
                               std::to_string(limits_.max_per_client) + " per client, " +
                               std::to_string(limits_.max_connections) + " in all)");
          close_fd(c->fd);
          count([](FrontCounters& k) { ++k.refused; });
          return;
        }
        drop(victim->fd, true);
        count([](FrontCounters& k) { ++k.evicted; });
      }
      ++per_client_[c->peer];
      ++total_;
      c->deadline = Clock::now() + std::chrono::milliseconds(limits_.header_timeout_ms);
      count([](FrontCounters& k) { ++k.accepted; });
    } else {
      c->deadline = Clock::now() +
                    std::chrono::milliseconds(c->buf.empty() ? limits_.idle_timeout_ms : limits_.header_timeout_ms);
    }
    const int fd = c->fd;
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    if (::epoll_ctl(epoll_, EPOLL_CTL_ADD, fd, &ev) != 0) {
      close_counted(std::move(c));
      return;
    }
    pending_[fd] = std::move(c);
    // A pipelined request may already be whole in what the last one left.
    if (!pending_[fd]->buf.empty()) try_dispatch(fd);
  }

  void close_counted(ConnectionPtr c, bool reset = false) {
    (reset ? reset_fd : close_fd)(c->fd);
    forget(c->peer);
  }

  void drop(int fd, bool reset = false) {
    auto it = pending_.find(fd);
    if (it == pending_.end()) return;
    ConnectionPtr c = std::move(it->second);
    pending_.erase(it);
    ::epoll_ctl(epoll_, EPOLL_CTL_DEL, fd, nullptr);
    close_counted(std::move(c), reset);
  }

  void on_readable(int fd) {
    auto it = pending_.find(fd);
    if (it == pending_.end()) return;
    Connection& c = *it->second;
    const bool was_idle = c.buf.empty();
    bool ended = false;
    char chunk[4096];
    for (;;) {
      const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
      if (n > 0) {
        c.buf.append(chunk, std::size_t(n));
        if (c.buf.size() > limits_.max_header_bytes) break;
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
      ended = true;  // closed by the client (maybe only its half, after a whole request), or an error
      break;
    }
    if (ended && scan_request_head(c.buf, limits_.max_header_bytes).state != RequestHead::State::Complete)
      return drop(fd);
    if (was_idle && !c.buf.empty())
      c.deadline = std::min(c.deadline, Clock::now() + std::chrono::milliseconds(limits_.header_timeout_ms));
    try_dispatch(fd);
  }

  void try_dispatch(int fd) {
    auto it = pending_.find(fd);
    Connection& c = *it->second;
    const RequestHead head = scan_request_head(c.buf, limits_.max_header_bytes);
    if (head.state == RequestHead::State::Partial) return;
    if (head.state == RequestHead::State::TooLarge) {
      reply_and_forget(fd, 431, "Request Header Fields Too Large",
                       "request head larger than " + std::to_string(limits_.max_header_bytes) + " bytes");
      count([](FrontCounters& k) { ++k.too_large; });
      return drop(fd);
    }
    ConnectionPtr owned = std::move(it->second);
    pending_.erase(it);
    ::epoll_ctl(epoll_, EPOLL_CTL_DEL, fd, nullptr);
    (head.streams ? stream_ : quick_)->push(std::move(owned));
  }

  void sweep() {
    const Clock::time_point now = Clock::now();
    std::vector<int> late;
    for (auto& [fd, c] : pending_)
      if (c->deadline <= now) late.push_back(fd);
    for (int fd : late) {
      if (!pending_[fd]->buf.empty()) {
        reply_and_forget(fd, 408, "Request Timeout",
                         "request head not complete within " + std::to_string(limits_.header_timeout_ms) + " ms");
        count([](FrontCounters& k) { ++k.header_timeouts; });
      }
      drop(fd);
    }
  }

  void serve(ConnectionPtr c) {
    bool keep = false;
    server_.serve_one(*c, stopping(), keep);
    if (keep) {
      c->returning = true;
      hand_in(std::move(c));
      return;
    }
    close_fd(c->fd);
    closed(c->peer);
  }

  GuardedServer& server_;
  const FrontLimits limits_;
  int epoll_ = -1, wake_ = -1;
  std::thread loop_;
  std::unique_ptr<Pool> quick_, stream_;

  mutable std::mutex inbox_mutex_;
  std::vector<ConnectionPtr> inbox_;
  std::vector<std::string> closed_;
  bool running_ = false, stopping_ = false;
  FrontCounters counters_;

  // The loop thread's alone.
  std::unordered_map<int, ConnectionPtr> pending_;
  std::unordered_map<std::string, int> per_client_;
  int total_ = 0;
};

namespace {

// listen_internal hands each accepted socket to process_and_close_socket
// through this queue; it runs the call at once, on the accept thread, and
// the override only passes the socket to the front.
class InlineQueue final : public httplib::TaskQueue {
 public:
  explicit InlineQueue(GuardedServer::Front& front) : front_(front) { front_.start(); }
  void enqueue(std::function<void()> fn) override { fn(); }
  void shutdown() override { front_.stop(); }

 private:
  GuardedServer::Front& front_;
};

}  // namespace

GuardedServer::GuardedServer(const FrontLimits& limits)
    : limits_(limits), front_(std::make_unique<Front>(*this, limits)) {
  new_task_queue = [this] { return new InlineQueue(*front_); };
}

GuardedServer::~GuardedServer() { front_->stop(); }

bool GuardedServer::process_and_close_socket(socket_t sock) {
  const int flags = ::fcntl(sock, F_GETFL);
  ::fcntl(sock, F_SETFL, flags | O_NONBLOCK);
  const int one = 1;
  ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  auto c = std::make_unique<Connection>();
  c->fd = sock;
  c->peer = peer_of(sock);
  front_->hand_in(std::move(c));
  return true;
}

void GuardedServer::serve_one(Connection& c, bool stopping, bool& keep) {
  BufferedStream strm(c.fd, c.buf, limits_.body_timeout_s * 1000, limits_.body_timeout_s * 1000);
  const bool close_connection = stopping || c.served + 1 >= limits_.keep_alive_max;
  bool connection_closed = false;
  const bool ok = process_request(strm, close_connection, connection_closed, nullptr);
  ++c.served;
  keep = ok && !close_connection && !connection_closed && !strm.said_close();
}

std::string GuardedServer::answer(std::string_view request) {
  MemoryStream strm(request);
  bool connection_closed = false;
  process_request(strm, true, connection_closed, nullptr);
  return std::move(strm.out());
}

FrontCounters GuardedServer::counters() const { return front_->counters(); }

void GuardedServer::widen_backlog(int backlog) {
  // note: listen() again on a listening socket only changes its backlog (Linux).
  if (svr_sock_ != INVALID_SOCKET) ::listen(svr_sock_, backlog);
}

}  // namespace pare::server::detail
