// The client side of `pare serve`: find the daemon of a spool through its
// daemon.json and talk to it. Used by `pare submit/status/jobs/wait/cancel/fetch`.
// Bodies are JSON text; callers parse them (no JSON type crosses this header).
#pragma once

#include <memory>
#include <string>

#include "pare/core/status.h"

namespace pare::server {

struct DaemonAddress {
  std::string url;  // http://127.0.0.1:PORT
  std::string host;
  int port = 0;
  std::string token;
  std::string page_url;  // http://127.0.0.1:PORT/?token=TOKEN, what `pare open` prints
  long pid = 0;
};

// Reads SPOOL/daemon.json. A missing file, or one whose pid is no longer
// alive, is an IoError that says how to start a daemon.
Result<DaemonAddress> find_daemon(const std::string& spool);

struct HttpReply {
  int status = 0;
  std::string body;
};

class Client {
 public:
  explicit Client(DaemonAddress address);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // A transport failure (refused, timed out) is an IoError; any HTTP status is a reply.
  Result<HttpReply> get(const std::string& path);
  Result<HttpReply> post_json(const std::string& path, const std::string& json);
  Result<HttpReply> del(const std::string& path);

  // Streams GET `path` into `out_path` through a temporary beside it, renamed
  // into place only when the whole body arrived with a 200: a failure or a
  // cut stream leaves no file and an existing one untouched. On a non-200 the
  // reply's body is in the error message.
  Status download(const std::string& path, const std::string& out_path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pare::server
