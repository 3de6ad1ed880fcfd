// The daemon's connection front: what stands between a socket and a route.
//
// httplib's own loop gives every accepted connection a pool thread that then
// blocks reading its request line, so as many slow clients as threads stop
// the daemon (sixty half-sent headers held /health for 5 s). Here a
// connection costs a thread only once its whole request head is in memory:
// - one epoll thread holds every connection that is between requests or
//   still sending its head, each with a deadline (the head must arrive within
//   header_timeout_ms of the connection or of its first byte; an idle
//   keep-alive connection is dropped after idle_timeout_ms);
// - a complete head goes to one of two pools: "quick" for requests without a
//   body (health, status, list, cancel), "stream" for those that read a body
//   or follow a result, so no upload or slow reader can take the threads that
//   answer status. Within a body, silence longer than body_timeout_s ends it;
// - per client address at most max_per_client connections, and at most
//   max_connections in all: one more evicts that client's (or anyone's) oldest
//   connection still waiting for its head, or is refused with 503 when every
//   one is in a request.
// Parsing and routing stay httplib's (Server::process_request), over a stream
// that first hands out the bytes the front already read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include <httplib.h>

namespace pare::server::detail {

struct FrontLimits {
  int header_timeout_ms = 3000;
  int idle_timeout_ms = 5000;
  int body_timeout_s = 30;
  int quick_threads = 4;
  int stream_threads = 16;
  int max_per_client = 256;
  int max_connections = 512;  // note: keeps descriptors below FD_SETSIZE, which httplib's select needs
  std::size_t max_header_bytes = 16u << 10;
  int keep_alive_max = 100;  // requests on one connection
};

// What the front learns from the bytes of a request head before any thread
// is given to it.
struct RequestHead {
  enum class State { Partial, Complete, TooLarge };
  State state = State::Partial;
  std::size_t size = 0;   // the head's bytes, the blank line included (Complete only)
  bool has_body = false;  // a Content-Length other than 0, or a Transfer-Encoding
  bool streams = false;   // has_body, or a result to follow: the stream pool's
};
RequestHead scan_request_head(std::string_view bytes, std::size_t max_bytes);

struct Connection;  // front.cpp's

struct FrontCounters {
  std::uint64_t accepted = 0, evicted = 0, refused = 0, header_timeouts = 0, too_large = 0;
};

class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(const FrontLimits& limits);
  ~GuardedServer() override;

  // One request given as bytes and answered as bytes, through the same
  // routes, with no socket: for the fuzz target and tests.
  std::string answer(std::string_view request);
  FrontCounters counters() const;
  // httplib listens with a backlog of 5: a burst of connections (a slow
  // client reopening hundreds) would have the kernel drop SYNs, and a
  // dropped SYN costs the next /health a second. Call after binding.
  void widen_backlog(int backlog);

  struct Front;

 private:
  bool process_and_close_socket(socket_t sock) override;
  void serve_one(Connection& c, bool stopping, bool& keep);

  FrontLimits limits_;
  std::unique_ptr<Front> front_;
};

}  // namespace pare::server::detail
