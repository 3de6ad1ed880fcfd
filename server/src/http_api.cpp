#include "http_api.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <spdlog/spdlog.h>
#include <cerrno>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "input_check.h"
#include "access.h"
#include "pare/io/mesh_io.h"
#include "pare/pipeline/options.h"
#include "util.h"

namespace pare::server::detail {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr std::size_t kReadBlock = 256u << 10;
constexpr int kFollowPollMs = 100;

void reply_json(httplib::Response& res, int status, const std::string& body) {
  res.status = status;
  res.set_content(body, "application/json");
}

// note: a message may quote what a client sent (a path, a key, an id), which
// need not be UTF-8; replaced, not thrown, so a refusal never becomes a 500.
void reply_error(httplib::Response& res, int status, const std::string& message) {
  reply_json(res, status, json{{"error", message}}.dump(-1, ' ', false, json::error_handler_t::replace));
}

bool valid_id(const std::string& id) {
  return id.size() == 16 && id.find_first_not_of("0123456789abcdef") == std::string::npos;
}

// An id as quoted back: never longer than a real one by much.
std::string shown_id(const std::string& id) {
  if (id.size() <= 24) return id;
  return id.substr(0, 16) + "... (" + std::to_string(id.size()) + " bytes; ids are 16 hex digits)";
}

void reply_no_job(httplib::Response& res, const std::string& id) {
  reply_error(res, 404, "no job '" + shown_id(id) + "'");
}

// A request path (as decoded) the routes never serve: a '..' or '.' segment
// (plain or percent-encoded; httplib has decoded it), a NUL or a backslash.
std::optional<std::string> path_refusal(const std::string& path) {
  if (path.find('\0') != std::string::npos) return "the request path holds a NUL byte";
  if (path.find('\\') != std::string::npos) return "the request path holds a backslash";
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    const std::string_view seg = std::string_view(path).substr(start, end - start);
    if (seg == ".." || seg == ".") return "the request path has a '" + std::string(seg) + "' segment";
    start = end + 1;
  }
  return std::nullopt;
}

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

void reply_queue_full(httplib::Response& res, const std::string& message) {
  res.set_header("Retry-After", "5");
  reply_error(res, 503, message);
}

// Applies the access rules (access.h); true when the request may go on to its route.
bool admitted(const httplib::Request& req, httplib::Response& res, const ApiConfig& config) {
  const AccessDecision d = check_access(req, AccessConfig{config.token, config.port});
  for (const auto& [name, value] : d.headers) res.set_header(name, value);
  if (d.status == 0) return true;
  if (d.status == 302)
    res.status = 302;
  else
    reply_error(res, d.status, d.message);
  return false;
}

bool is_upload_route(const httplib::Request& req) { return req.method == "POST" && req.path == "/jobs"; }

class Api {
 public:
  Api(JobManager& jobs, const ApiConfig& config) : jobs_(jobs), config_(config) {}

  void submit(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    const std::string type = req.get_header_value("Content-Type");
    if (type.rfind("application/json", 0) == 0)
      submit_json(req, res, reader);
    else
      submit_upload(req, res, reader);
  }

  void status(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const auto body = valid_id(id) ? jobs_.status_json(id) : std::nullopt;
    if (!body) return reply_no_job(res, id);
    reply_json(res, 200, *body);
  }

  void remove(const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const DeleteOutcome out = valid_id(id) ? jobs_.remove(id) : DeleteOutcome::NotFound;
    switch (out) {
      case DeleteOutcome::NotFound: return reply_no_job(res, id);
      case DeleteOutcome::CancelRequested:
        return reply_json(res, 202, json{{"id", id}, {"cancel", "requested"}}.dump());
      case DeleteOutcome::Removed: return reply_json(res, 200, json{{"id", id}, {"deleted", true}}.dump());
    }
  }

  void result(const httplib::Request& req, httplib::Response& res);

 private:
  // Shared by both kinds of submission once the input is on disk and checked.
  void enqueue(httplib::Response& res, NewJob job) {
    const std::string id = job.id;
    std::string message;
    switch (jobs_.submit(std::move(job), &message)) {
      case SubmitOutcome::Accepted:
        res.set_header("Location", "/jobs/" + id);
        return reply_json(res, 202, json{{"id", id}, {"state", "queued"}, {"status", "/jobs/" + id}}.dump());
      case SubmitOutcome::QueueFull: return reply_queue_full(res, message);
      case SubmitOutcome::ShuttingDown: return reply_error(res, 503, message);
      case SubmitOutcome::IoFailed: return reply_error(res, 500, message);
    }
  }

  void submit_json(const httplib::Request&, httplib::Response& res, const httplib::ContentReader& reader) {
    std::string body;
    bool too_big = false;
    const bool read_ok = reader([&](const char* data, std::size_t n) {
      if (body.size() + n > config_.max_json_bytes) {
        too_big = true;
        return false;
      }
      body.append(data, n);
      return true;
    });
    if (too_big)
      return reply_error(res, 413, "JSON body larger than " + std::to_string(config_.max_json_bytes) + " bytes");
    if (!read_ok) return reply_error(res, 400, "request body could not be read");
    Result<JobRequest> r = parse_job_request(body);
    if (!r) return reply_error(res, 400, r.status().message());
    std::string input;
    if (InputRefusal no; !check_job_input(r->input, config_.allowed_dirs, &input, &no))
      return reply_error(res, no.http_status, no.message);
    std::string format = r->format;
    if (format.empty()) {
      const std::string ext = lower_extension(input);
      format = is_output_format(ext) ? ext : "ply";
    }
    if (std::string why; !jobs_.queue_has_room(&why)) return reply_queue_full(res, why);
    enqueue(res, NewJob{jobs_.new_id(), input, false, format, std::move(r->options)});
  }

  void submit_upload(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
    OptionList params(req.params.begin(), req.params.end());
    Result<JobRequest> r = parse_upload_request(params);
    if (!r) return reply_error(res, 400, r.status().message());
    const std::string input_format = r->input_format;
    if (req.has_header("Content-Length") &&
        req.get_header_value<std::uint64_t>("Content-Length") > config_.max_upload_bytes)
      return reply_error(res, 413, "upload larger than " + std::to_string(config_.max_upload_bytes) + " bytes");
    // Refuse before the upload is read, rather than after.
    if (std::string why; !jobs_.queue_has_room(&why)) return reply_queue_full(res, why);

    NewJob job{jobs_.new_id(), "", true, r->format, std::move(r->options)};
    const std::string dir = jobs_.job_dir(job.id);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return reply_error(res, 500, dir + ": " + ec.message());
    // note: no extension lets the reader sniff PLY and STL by content; OBJ needs input_format.
    job.input = dir + "/input" + (input_format.empty() ? "" : "." + input_format);
    StreamingFile file;
    Status st = file.open(job.input);
    std::uint64_t received = 0;
    bool too_big = false;
    const bool read_ok = st && reader([&](const char* data, std::size_t n) {
                           received += n;
                           if (received > config_.max_upload_bytes) {
                             too_big = true;
                             return false;
                           }
                           st = file.write(data, n);
                           return st.is_ok();
                         });
    if (read_ok && st) st = file.commit();
    if (!read_ok || !st || received == 0) {
      file.abort();
      fs::remove_all(dir, ec);
      if (too_big)
        return reply_error(res, 413, "upload larger than " + std::to_string(config_.max_upload_bytes) + " bytes");
      if (!st) return reply_error(res, 500, st.message());
      if (received == 0) return reply_error(res, 400, "empty upload: send the mesh as the request body");
      return reply_error(res, 400, "upload could not be read");
    }
    if (InputRefusal no; !check_uploaded_input(job.input, input_format, &no)) {
      fs::remove_all(dir, ec);
      return reply_error(res, no.http_status, no.message);
    }
    const std::string id = job.id;
    enqueue(res, std::move(job));
    if (res.status != 202)
      fs::remove_all(dir, ec);
    else
      spdlog::info("job {}: {} bytes uploaded", id, received);
  }

  JobManager& jobs_;
  const ApiConfig& config_;
};

// What a result stream holds between calls of its provider.
struct Follow {
  JobManager* jobs = nullptr;
  std::string id, dir, final_path;
  int fd = -1;
  bool following_temp = false;
  std::vector<char> buf = std::vector<char>(kReadBlock);
  ~Follow() {
    if (fd >= 0) ::close(fd);
  }

  // The writer streams into ".result.EXT.tmp-*" and renames it into place, so
  // the temporary's inode is the result: read it as it grows.
  int open_temp() const {
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      if (name.rfind(".result.", 0) == 0 && name.find(".tmp-") != std::string::npos)
        return ::open(e.path().c_str(), O_RDONLY | O_CLOEXEC);
    }
    return -1;
  }

  bool same_file_as_final() const {
    struct stat a {
    }, b{};
    return ::fstat(fd, &a) == 0 && ::stat(final_path.c_str(), &b) == 0 && a.st_ino == b.st_ino && a.st_dev == b.st_dev;
  }

  // One provider step: send what is there, wait a little if nothing is, end
  // the stream when the job is done and the file read, or cut it (false) when
  // the job did not succeed, so a client never takes a partial file as whole.
  bool step(httplib::DataSink& sink) {
    if (fd < 0) {
      const auto view = jobs->result(id);
      if (!view || view->state == JobState::Failed || view->state == JobState::Cancelled) return false;
      if (view->state == JobState::Done) {
        fd = ::open(final_path.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0) return false;
      } else if (view->state == JobState::Running && (fd = open_temp()) >= 0) {
        following_temp = true;
      } else {
        jobs->wait_for_change(kFollowPollMs);
        return true;
      }
    }
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n > 0) return sink.write(buf.data(), std::size_t(n));
    if (n < 0) return errno == EINTR;
    const auto view = jobs->result(id);
    if (!view || view->state == JobState::Failed || view->state == JobState::Cancelled) return false;
    if (view->state == JobState::Done) {
      if (following_temp) {
        if (!same_file_as_final()) return false;
        following_temp = false;  // read once more: the last bytes may have come after our read
        return true;
      }
      sink.done();
      return true;
    }
    jobs->wait_for_change(kFollowPollMs);
    return true;
  }
};

void Api::result(const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  const auto view = valid_id(id) ? jobs_.result(id) : std::nullopt;
  if (!view) return reply_no_job(res, id);
  if (view->state == JobState::Failed || view->state == JobState::Cancelled)
    return reply_error(res, 409, "job " + id + " " + state_name(view->state) + ": " + view->error);
  if (view->state != JobState::Done && req.get_param_value("wait") == "0")
    return reply_error(res, 409, "job " + id + " is " + state_name(view->state) + "; the result is not ready");
  auto follow = std::make_shared<Follow>();
  follow->jobs = &jobs_;
  follow->id = id;
  follow->final_path = view->path;
  follow->dir = fs::path(view->path).parent_path().string();
  if (view->state == JobState::Done) {
    follow->fd = ::open(view->path.c_str(), O_RDONLY | O_CLOEXEC);
    if (follow->fd < 0) return reply_error(res, 410, "job " + id + ": the result is gone (" + errno_text(errno) + ")");
  }
  res.set_header("Content-Disposition", "attachment; filename=\"" + id + "." + view->format + "\"");
  res.set_chunked_content_provider("application/octet-stream",
                                   [follow](std::size_t, httplib::DataSink& sink) { return follow->step(sink); });
}

}  // namespace

void install_routes(httplib::Server& server, JobManager& jobs, const ApiConfig& config) {
  auto api = std::make_shared<Api>(jobs, config);

  // Access (Host, token, cross-site guard) first, before any body is read; then the size rule for
  // every route but the upload, whose limit the route enforces as it reads.
  server.set_pre_routing_handler([&config](const httplib::Request& req, httplib::Response& res) {
    if (!admitted(req, res, config)) {
      if (res.status != 302) res.set_header("Connection", "close");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (const auto why = path_refusal(req.path)) {
      reply_error(res, 400, *why);
      res.set_header("Connection", "close");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!is_upload_route(req)) {
      const bool chunked = req.get_header_value("Transfer-Encoding").find("chunked") != std::string::npos;
      if (chunked || (req.has_header("Content-Length") &&
                      req.get_header_value<std::uint64_t>("Content-Length") > config.max_json_bytes)) {
        reply_error(res, 413, "request body too large for " + req.path);
        res.set_header("Connection", "close");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // curl asks before sending a large upload: say no at once to a stranger.
  server.set_expect_100_continue_handler([&config](const httplib::Request& req, httplib::Response& res) {
    if (!admitted(req, res, config)) return res.status;
    return 100;
  });
  // Every error leaves as JSON, including httplib's own (404 for an unknown
  // route, 400 for a request it could not parse, 413 past the payload limit).
  server.set_error_handler(httplib::Server::HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    const char* what = res.status == 404   ? "no such route"
                       : res.status == 413 ? "request too large"
                       : res.status == 400 ? "malformed request"
                       : res.status == 414 ? "request line too long"
                       : res.status == 416 ? "unsatisfiable Range header"
                                           : "request failed";
    reply_error(res, res.status, what);
    return httplib::Server::HandlerResponse::Handled;
  }));
  server.set_exception_handler([](const httplib::Request& req, httplib::Response& res, const std::exception_ptr& ep) {
    std::string what = "unknown";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    // note: the exception's own text stays in the log; it may quote the request.
    spdlog::error("{} {}: {}", req.method, req.path, what);
    reply_error(res, 500, "internal error (the daemon's log has the details)");
  });
  server.set_logger([](const httplib::Request& req, const httplib::Response& res) {
    spdlog::debug("{} {} -> {}", req.method, req.path, res.status);
  });

  server.Get("/health",
             [&jobs](const httplib::Request&, httplib::Response& res) { reply_json(res, 200, jobs.health_json()); });
  // The job options' one table (pare/pipeline/options.h): name, type, unit,
  // default, range, help, and whether a job here accepts it.
  server.Get("/options", [](const httplib::Request&, httplib::Response& res) {
    reply_json(res, 200, pipeline::options_to_json());
  });
  server.Get("/jobs",
             [&jobs](const httplib::Request&, httplib::Response& res) { reply_json(res, 200, jobs.list_json()); });
  server.Post("/jobs", [api](const httplib::Request& req, httplib::Response& res,
                             const httplib::ContentReader& reader) { api->submit(req, res, reader); });
  server.Get(R"(/jobs/([^/]+))", [api](const httplib::Request& req, httplib::Response& res) { api->status(req, res); });
  server.Delete(R"(/jobs/([^/]+))",
                [api](const httplib::Request& req, httplib::Response& res) { api->remove(req, res); });
  server.Get(R"(/jobs/([^/]+)/result)",
             [api](const httplib::Request& req, httplib::Response& res) { api->result(req, res); });
}

}  // namespace pare::server::detail
