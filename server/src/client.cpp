#include "pare/server/client.h"

#include <signal.h>

#include <httplib.h>
#include <cerrno>
#include <nlohmann/json.hpp>

#include "util.h"

namespace pare::server {

Result<DaemonAddress> find_daemon(const std::string& spool) {
  const std::string path = spool + "/daemon.json";
  Result<std::string> text = detail::read_small_file(path, 64u << 10);
  if (!text)
    return Status(ErrorCode::IoError, "no daemon for spool " + spool + " (" + path +
                                          " not readable; start one with `pare serve --spool " + spool + "`)");
  DaemonAddress a;
  try {
    const nlohmann::json j = nlohmann::json::parse(text.value());
    a.url = j.at("url").get<std::string>();
    a.token = j.at("token").get<std::string>();
    a.pid = j.at("pid").get<long>();
    a.port = j.at("port").get<int>();
    a.page_url = j.value("page_url", a.url + "/?token=" + a.token);
  } catch (const std::exception& e) {
    return Status(ErrorCode::IoError, path + ": not a daemon.json: " + e.what());
  }
  a.host = "127.0.0.1";
  if (a.pid > 0 && ::kill(pid_t(a.pid), 0) != 0 && errno == ESRCH)
    return Status(ErrorCode::IoError, path + ": the daemon (pid " + std::to_string(a.pid) +
                                          ") is not running; start one with `pare serve --spool " + spool + "`");
  return a;
}

struct Client::Impl {
  DaemonAddress address;
  httplib::Client http;
  explicit Impl(DaemonAddress a) : address(std::move(a)), http(address.host, address.port) {
    http.set_bearer_token_auth(address.token.c_str());
    http.set_connection_timeout(5);
    http.set_read_timeout(60);
    http.set_write_timeout(60);
  }

  Result<HttpReply> finish(const httplib::Result& r, const std::string& what) {
    if (!r) return Status(ErrorCode::IoError, what + ": " + httplib::to_string(r.error()) + " (" + address.url + ")");
    return HttpReply{r->status, r->body};
  }
};

Client::Client(DaemonAddress address) : impl_(std::make_unique<Impl>(std::move(address))) {}
Client::~Client() = default;

Result<HttpReply> Client::get(const std::string& path) {
  return impl_->finish(impl_->http.Get(path.c_str()), "GET " + path);
}

Result<HttpReply> Client::post_json(const std::string& path, const std::string& json) {
  return impl_->finish(impl_->http.Post(path.c_str(), json, "application/json"), "POST " + path);
}

Result<HttpReply> Client::del(const std::string& path) {
  return impl_->finish(impl_->http.Delete(path.c_str()), "DELETE " + path);
}

Status Client::download(const std::string& path, const std::string& out_path) {
  detail::StreamingFile file;
  PARE_RETURN_IF_ERROR(file.open(out_path));
  int status = 0;
  std::string error_body;
  Status write_status;
  // The job may still be running: the daemon holds the stream open until it ends.
  impl_->http.set_read_timeout(3600);
  const httplib::Result r = impl_->http.Get(
      path.c_str(),
      [&](const httplib::Response& res) {
        status = res.status;
        return true;
      },
      [&](const char* data, std::size_t n) {
        if (status != 200) {
          if (error_body.size() < 64u << 10) error_body.append(data, n);
          return true;
        }
        write_status = file.write(data, n);
        return write_status.is_ok();
      });
  impl_->http.set_read_timeout(60);
  if (!write_status) return write_status;
  if (!r)
    return Status(ErrorCode::IoError,
                  "GET " + path + ": " + httplib::to_string(r.error()) +
                      " (the stream was cut: the job failed, was cancelled, or the daemon stopped)");
  if (status != 200) {
    std::string message = error_body;
    try {
      message = nlohmann::json::parse(error_body).at("error").get<std::string>();
    } catch (const std::exception&) {
    }
    return Status(ErrorCode::IoError, "GET " + path + ": HTTP " + std::to_string(status) + ": " + message);
  }
  return file.commit();
}

}  // namespace pare::server
