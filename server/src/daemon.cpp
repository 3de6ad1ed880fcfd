#include "pare/server/daemon.h"

#include <fcntl.h>
#include <pthread.h>
#include <pwd.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <spdlog/sinks/rotating_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "front.h"
#include "http_api.h"
#include "input_check.h"
#include "job_manager.h"
#include "page.h"
#include "pare/io/mesh_io.h"
#include "util.h"

namespace pare::server {
namespace {

namespace fs = std::filesystem;

// Holds the spool's flock for the daemon's lifetime; the kernel drops it if
// the daemon dies, so a SIGKILL never leaves the spool locked.
class SpoolLock {
 public:
  ~SpoolLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  Status acquire(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (fd_ < 0) return Status(ErrorCode::IoError, path + ": " + detail::errno_text(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0)
      return Status(ErrorCode::IoError, path + ": another daemon is serving this spool");
    return Status::ok();
  }

 private:
  int fd_ = -1;
};

void set_up_logging(const std::string& spool) {
  std::vector<spdlog::sink_ptr> sinks;
  sinks.push_back(std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  try {
    sinks.push_back(std::make_shared<spdlog::sinks::rotating_file_sink_mt>(spool + "/daemon.log", 5u << 20, 3));
  } catch (const spdlog::spdlog_ex& e) {
    std::fprintf(stderr, "pare serve: no log file: %s\n", e.what());
  }
  auto logger = std::make_shared<spdlog::logger>("pare-serve", sinks.begin(), sinks.end());
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e [%l] %v");
  logger->set_level(spdlog::get_level());
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

// How long results are kept, as a person says it: "7 days", "90 s", "forever".
std::string keep_text(double seconds) {
  if (seconds <= 0) return "forever";
  constexpr struct {
    double seconds;
    const char* unit;
  } kUnits[] = {{86400, "day"}, {3600, "hour"}, {60, "minute"}};
  for (const auto& u : kUnits)
    if (seconds >= u.seconds) {
      const double n = seconds / u.seconds;
      return fmt::format("{:g} {}{}", n, u.unit, n == 1 ? "" : "s");
    }
  return fmt::format("{:g} s", seconds);
}

}  // namespace

std::string default_spool_dir() {
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && x[0] == '/') return std::string(x) + "/pare";
  const char* home = std::getenv("HOME");
  std::string h = home && home[0] == '/' ? home : "";
  if (h.empty())
    if (const passwd* pw = ::getpwuid(::getuid()); pw && pw->pw_dir) h = pw->pw_dir;
  if (h.empty()) h = "/tmp";
  return h + "/.local/state/pare";
}

std::string resolve_spool_dir(const std::string& explicit_dir) {
  if (!explicit_dir.empty()) return explicit_dir;
  if (const char* env = std::getenv("PARE_SPOOL"); env && *env) return env;
  return default_spool_dir();
}

Result<double> parse_duration(std::string_view text) {
  if (text == "forever" || text == "never") return 0.0;
  std::size_t digits = 0;
  while (digits < text.size() && (std::isdigit(static_cast<unsigned char>(text[digits])) || text[digits] == '.'))
    ++digits;
  const std::string number(text.substr(0, digits));
  const std::string_view unit = text.substr(digits);
  char* end = nullptr;
  const double v = number.empty() ? -1 : std::strtod(number.c_str(), &end);
  double mult = 0;
  if (unit.empty() || unit == "s")
    mult = 1;
  else if (unit == "m")
    mult = 60;
  else if (unit == "h")
    mult = 3600;
  else if (unit == "d")
    mult = 86400;
  if (number.empty() || end != number.c_str() + number.size() || !(v >= 0) || mult == 0 || !std::isfinite(v * mult))
    return Status(ErrorCode::InvalidArgument,
                  "'" + std::string(text) + "' is not a duration (e.g. 90s, 15m, 12h, 7d, 0 or forever)");
  return v * mult;
}

Status serve(const ServeOptions& options) {
  // Everything the daemon creates (token, results, uploads) is its user's alone.
  ::umask(077);
  Result<std::vector<std::string>> allowed = detail::resolve_allowed_dirs(options.allow);
  if (!allowed) return allowed.status();
  const std::string spool = options.spool;
  std::error_code ec;
  fs::create_directories(spool, ec);
  if (ec) return Status(ErrorCode::IoError, spool + ": " + ec.message());
  SpoolLock lock;
  PARE_RETURN_IF_ERROR(lock.acquire(spool + "/daemon.lock"));
  set_up_logging(spool);

  // The signals are taken by one thread with sigwait, so every other thread
  // (workers, httplib's pool, TBB's) must have them blocked: block before any starts.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  detail::JobManager jobs(detail::ManagerOptions{spool, options.jobs, options.queue, options.keep_results_seconds});
  PARE_RETURN_IF_ERROR(jobs.start());

  detail::FrontLimits limits;
  limits.stream_threads = std::max(2, options.http_threads);
  limits.quick_threads = std::max(1, options.status_threads);
  limits.header_timeout_ms = std::max(100, options.header_timeout_ms);
  limits.max_per_client = std::max(4, options.max_connections_per_client);
  detail::GuardedServer http(limits);
  http.set_payload_max_length(std::size_t(options.max_upload_bytes));
  // note: without it a small reply's headers and body wait on Nagle and
  // delayed ACKs, about 40 ms a request on loopback.
  http.set_tcp_nodelay(true);
  http.set_read_timeout(30);
  http.set_write_timeout(30);
  detail::ApiConfig config{detail::random_hex(32), options.max_json_bytes, options.max_upload_bytes, allowed.value()};
  detail::install_routes(http, jobs, config);
  detail::install_page_routes(http, jobs, detail::find_web_dir(options.web_dir));

  const std::string host = "127.0.0.1";
  int port = options.port;
  if (port == 0) {
    port = http.bind_to_any_port(host);
    if (port <= 0) return Status(ErrorCode::IoError, "cannot listen on " + host);
  } else if (port < 0 || port > 65535 || !http.bind_to_port(host, port)) {
    return Status(ErrorCode::IoError, "cannot listen on " + host + ":" + std::to_string(port) + " (in use?)");
  }
  http.widen_backlog(1024);
  config.port = port;
  const std::string url = "http://" + host + ":" + std::to_string(port);
  const std::string page_url = url + "/?token=" + config.token;
  nlohmann::ordered_json info{{"url", url},
                              {"page_url", page_url},
                              {"token", config.token},
                              {"pid", long(::getpid())},
                              {"port", port},
                              {"spool", spool},
                              {"version", "0.1.0"},
                              {"started", detail::iso_utc(detail::now_ms())}};
  // note: logged before daemon.json appears, which tells clients (and the
  // tests, which then read this log) that the daemon is up.
  spdlog::info("pare serve: {} (pid {}), spool {}, {} job{} at once, queue {}, results kept {}", url, ::getpid(), spool,
               options.jobs, options.jobs == 1 ? "" : "s", options.queue, keep_text(options.keep_results_seconds));
  spdlog::info("pare serve: jobs may read inputs under {}", detail::describe_allowed_dirs(config.allowed_dirs));
  const std::string info_path = spool + "/daemon.json";
  PARE_RETURN_IF_ERROR(io::write_file_atomically(info_path, info.dump(2) + "\n"));
  ::chmod(info_path.c_str(), 0600);

  if (options.on_listening) options.on_listening(page_url);

  std::atomic<bool> listening_done{false};
  std::thread signals([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    if (!listening_done) spdlog::info("signal {}: no new connections; checkpointing running jobs", sig);
    http.stop();
  });

  const bool listened = http.listen_after_bind();
  listening_done = true;
  // Wakes the signal thread if listening ended on its own; it sigwaits SIGTERM (blocked in
  // every thread), so nothing is killed.
  pthread_kill(signals.native_handle(), SIGTERM);  // NOLINT(bugprone-bad-signal-to-kill-thread)
  signals.join();

  jobs.shutdown();
  ::unlink(info_path.c_str());
  spdlog::info("pare serve: stopped; every job's state is in {}/jobs", spool);
  if (!listened) return Status(ErrorCode::IoError, "the listening socket failed");
  return Status::ok();
}

}  // namespace pare::server
