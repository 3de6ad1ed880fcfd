// Who may talk to the daemon, decided before any route runs (docs/api.md,
// "Security"). A local service reachable from a browser must defend against
// other web pages the same browser has open, not only other users:
// - DNS rebinding: a hostile name that resolves to 127.0.0.1 reaches the port
//   with the hostile Host header. Only loopback names are served.
// - Cross-site requests: the token is needed on every request (a bearer
//   header, the page's cookie, or ?token= on the URL `pare serve` prints);
//   the cookie is HttpOnly and SameSite=Strict, and a state-changing request
//   must also carry something a cross-site <form> cannot send (a JSON content
//   type, an Authorization header or an X-Pare-Client header).
// Pure: takes the request's parts, returns the decision; http_api.cpp applies it.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <httplib.h>

namespace pare::server::detail {

struct AccessConfig {
  std::string token;
  int port = 0;  // names the cookie, so two daemons on one host keep theirs apart
};

// The page's cookie for a daemon on `port`.
std::string session_cookie_name(int port);

struct AccessDecision {
  int status = 0;  // 0: go on to the route; else reply with this status
  std::string message;
  std::vector<std::pair<std::string, std::string>> headers;  // to set in either case
};

// True for "127.0.0.1", "localhost", "[::1]", with or without ":PORT".
bool is_loopback_host(std::string_view host_header);

// The rules in order: Host, then token, then the state-changing guard. The
// page URL with a right ?token= (GET /) is answered by a redirect to "/" that
// sets the cookie, so the token leaves the address bar and the history.
AccessDecision check_access(const httplib::Request& req, const AccessConfig& config);

}  // namespace pare::server::detail
