#include "access.h"

#include <algorithm>
#include <cctype>

#include "util.h"

namespace pare::server::detail {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// The value of cookie `name` in a Cookie header ("a=1; b=2"), or "".
std::string cookie_value(std::string_view header, std::string_view name) {
  while (!header.empty()) {
    const std::size_t semi = header.find(';');
    const std::string_view pair = trim(header.substr(0, semi));
    if (const std::size_t eq = pair.find('='); eq != std::string_view::npos && pair.substr(0, eq) == name)
      return std::string(pair.substr(eq + 1));
    if (semi == std::string_view::npos) break;
    header.remove_prefix(semi + 1);
  }
  return "";
}

bool changes_state(const std::string& method) { return method != "GET" && method != "HEAD" && method != "OPTIONS"; }

}  // namespace

std::string session_cookie_name(int port) { return "pare_token_" + std::to_string(port); }

bool is_loopback_host(std::string_view host) {
  host = trim(host);
  std::string_view name = host;
  if (!host.empty() && host.front() == '[') {
    const std::size_t close = host.find(']');
    if (close == std::string_view::npos) return false;
    name = host.substr(0, close + 1);
    host.remove_prefix(close + 1);
  } else {
    const std::size_t colon = host.find(':');
    name = host.substr(0, colon);
    host = colon == std::string_view::npos ? std::string_view() : host.substr(colon);
  }
  // What may follow the name: nothing, or ":" and a port number.
  if (!host.empty() &&
      (host.front() != ':' || host.size() == 1 ||
       !std::all_of(host.begin() + 1, host.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); })))
    return false;
  const std::string n = lower(name);
  return n == "127.0.0.1" || n == "localhost" || n == "[::1]";
}

AccessDecision check_access(const httplib::Request& req, const AccessConfig& config) {
  AccessDecision d;
  // Every reply: the token URL must not leak through a Referer, nor the page be framed.
  d.headers = {{"Referrer-Policy", "no-referrer"}, {"X-Content-Type-Options", "nosniff"}, {"X-Frame-Options", "DENY"}};

  const std::string host = req.get_header_value("Host");
  if (!is_loopback_host(host)) {
    d.status = 403;
    d.message = "Host '" + host + "' is not a loopback address: the daemon answers only 127.0.0.1, localhost or [::1]";
    return d;
  }

  const bool has_bearer = req.has_header("Authorization");
  const bool by_bearer =
      has_bearer && constant_time_equal(req.get_header_value("Authorization"), "Bearer " + config.token);
  const bool by_cookie =
      constant_time_equal(cookie_value(req.get_header_value("Cookie"), session_cookie_name(config.port)), config.token);
  // note: the query form is for the printed URL and links; an upload's query holds job options, not this.
  const bool by_query = !changes_state(req.method) && req.has_param("token") &&
                        constant_time_equal(req.get_param_value("token"), config.token);
  if (!by_bearer && !by_cookie && !by_query) {
    d.status = 401;
    d.message =
        "missing or wrong token: open the URL `pare serve` printed (or `pare open`), or send "
        "'Authorization: Bearer TOKEN' (the token is in daemon.json in the spool directory)";
    d.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"pare\"");
    return d;
  }

  if (changes_state(req.method) && !has_bearer && !req.has_header("X-Pare-Client") &&
      lower(req.get_header_value("Content-Type")).rfind("application/json", 0) != 0) {
    d.status = 403;
    d.message = req.method + " " + req.path +
                ": a state-changing request needs 'Content-Type: application/json', an Authorization header or an "
                "'X-Pare-Client' header (a cross-site form can send none of them)";
    return d;
  }

  if (by_query && req.path == "/") {
    d.status = 302;
    d.headers.emplace_back("Location", "/");
    d.headers.emplace_back(
        "Set-Cookie", session_cookie_name(config.port) + "=" + config.token + "; Path=/; HttpOnly; SameSite=Strict");
  }
  return d;
}

}  // namespace pare::server::detail
