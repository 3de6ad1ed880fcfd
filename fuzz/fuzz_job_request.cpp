// Fuzz target: what a client sends the daemon. An input that starts with a
// capital letter is a whole HTTP request, answered without a socket through
// the daemon's front and routes (server/src/front.h, http_api.h) over a job
// manager on a scratch spool; a '?' starts an upload query (name=value pairs
// split at '&') for parse_upload_request; anything else is a POST /jobs body
// for parse_job_request (server/job_options.h).
// Promises: every refusal has a message; no request gets a 5xx other than
// 503 (a full queue); every 4xx carries a JSON {"error": ...} of ours.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "front.h"
#include "fuzz_common.h"
#include "http_api.h"
#include "job_manager.h"
#include "pare/server/job_options.h"

namespace {

using namespace pare;

// The token the seeds carry (fuzz/make_seeds.cpp), so requests reach the routes.
constexpr const char* kToken = "fuzz";

struct Daemon {
  std::string spool;
  std::unique_ptr<server::detail::JobManager> jobs;
  server::detail::ApiConfig config;
  std::unique_ptr<server::detail::GuardedServer> http;

  Daemon() {
    char dir[] = "/tmp/pare_fuzz_http_XXXXXX";
    if (!::mkdtemp(dir)) fuzz::broken("no scratch spool");
    spool = dir;
    jobs = std::make_unique<server::detail::JobManager>(server::detail::ManagerOptions{spool, 1, 4, 0});
    if (!jobs->start()) fuzz::broken("the job manager did not start");
    config.token = kToken;
    config.allowed_dirs = {spool};  // no path outside the scratch spool may be read
    http = std::make_unique<server::detail::GuardedServer>(server::detail::FrontLimits{});
    http->set_payload_max_length(std::size_t(config.max_upload_bytes));
    server::detail::install_routes(*http, *jobs, config);
  }
  ~Daemon() {
    jobs->shutdown();
    std::error_code ec;
    std::filesystem::remove_all(spool, ec);
  }
};

// note: the server splits the request line at a tab as at a space
// ("HEAD\t\r\n" is a HEAD request, answered without a body).
bool is_head(std::string_view bytes) {
  return bytes.rfind("HEAD", 0) == 0 &&
         (bytes.size() == 4 || bytes[4] == ' ' || bytes[4] == '\t' || bytes[4] == '\r' || bytes[4] == '\n');
}

void whole_request(std::string_view bytes) {
  static Daemon daemon;
  const server::detail::RequestHead head = server::detail::scan_request_head(bytes, 16u << 10);
  if (head.state == server::detail::RequestHead::State::Complete && head.size > bytes.size())
    fuzz::broken("a request head longer than the bytes");
  const std::string reply = daemon.http->answer(bytes);
  if (reply.empty()) return;  // nothing to answer (no request line)
  if (reply.rfind("HTTP/1.1 ", 0) != 0 || reply.size() < 12) fuzz::broken("a reply that is not HTTP/1.1");
  const int status = std::atoi(reply.c_str() + 9);
  if (status >= 500 && status != 503) {
    std::fprintf(stderr, "%.300s\n", reply.c_str());
    fuzz::broken("a request got a 5xx");
  }
  // note: a reply to HEAD has no body by HTTP's rule, so its error message is
  // not checked. The server takes the method from a request line that ends in
  // CRLF even when the line has no target ("HEAD\r\n"), so HEAD may end there.
  if (status < 400 || status == 416 || is_head(bytes)) return;
  const std::size_t blank = reply.find("\r\n\r\n");
  if (blank == std::string::npos) fuzz::broken("an error reply without a body");
  const nlohmann::json body = nlohmann::json::parse(reply.substr(blank + 4), nullptr, false);
  if (!body.is_object() || !body.contains("error") || !body["error"].is_string() ||
      body["error"].get<std::string>().empty())
    fuzz::broken("an error reply without a JSON error message");
}

void upload_query(std::string_view body) {
  server::OptionList params;
  std::size_t pos = 1;
  while (pos <= body.size() && params.size() < 64) {
    std::size_t end = body.find('&', pos);
    if (end == std::string_view::npos) end = body.size();
    const std::string_view kv = body.substr(pos, end - pos);
    const std::size_t eq = kv.find('=');
    params.emplace_back(std::string(kv.substr(0, eq)),
                        eq == std::string_view::npos ? "" : std::string(kv.substr(eq + 1)));
    pos = end + 1;
  }
  Result<server::JobRequest> u = server::parse_upload_request(params);
  if (!u && u.status().message().empty()) fuzz::broken("a refused upload query has no message");
  if (u && !server::is_output_format(u->format)) fuzz::broken("an upload without a valid output format");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  if (size > 0 && data[0] >= 'A' && data[0] <= 'Z') {
    whole_request(body);
    return 0;
  }
  Result<server::JobRequest> r = server::parse_job_request(body);
  if (!r && r.status().message().empty()) fuzz::broken("a refused body has no message");
  if (r && !r->format.empty() && !server::is_output_format(r->format)) fuzz::broken("accepted an unknown format");
  if (size > 0 && data[0] == '?') upload_query(body);
  return 0;
}
