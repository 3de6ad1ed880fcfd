// The daemon's access rules (server/src/access.h) on requests built here:
// each refusal, and what passes.
#include "access.h"

#include <gtest/gtest.h>

#include <string>

namespace pare::server::detail {
namespace {

const AccessConfig kConfig{"0123456789abcdef0123456789abcdef", 4321};

httplib::Request request(const std::string& method, const std::string& path,
                         const std::string& host = "127.0.0.1:4321") {
  httplib::Request r;
  r.method = method;
  r.path = path;
  if (!host.empty()) r.headers.emplace("Host", host);
  return r;
}

std::string header(const AccessDecision& d, const std::string& name) {
  for (const auto& [k, v] : d.headers)
    if (k == name) return v;
  return "";
}

void bearer(httplib::Request& r) { r.headers.emplace("Authorization", "Bearer " + kConfig.token); }
void cookie(httplib::Request& r) { r.headers.emplace("Cookie", "other=1; pare_token_4321=" + kConfig.token); }

TEST(Access, LoopbackHostNamesOnly) {
  for (const char* ok : {"127.0.0.1", "127.0.0.1:4321", "localhost:4321", "LocalHost", "[::1]:4321", "[::1]"})
    EXPECT_TRUE(is_loopback_host(ok)) << ok;
  for (const char* bad : {"", "evil.example", "evil.example:4321", "127.0.0.1.evil.example", "localhost.evil:1",
                          "127.0.0.2:4321", "[::2]:1", "127.0.0.1:80x", "127.0.0.1:", "[::1"})
    EXPECT_FALSE(is_loopback_host(bad)) << bad;
}

TEST(Access, ForeignHostIs403EvenWithTheToken) {
  httplib::Request r = request("GET", "/jobs", "rebound.evil.example:4321");
  bearer(r);
  const AccessDecision d = check_access(r, kConfig);
  EXPECT_EQ(d.status, 403);
  EXPECT_NE(d.message.find("loopback"), std::string::npos) << d.message;
  httplib::Request none = request("GET", "/jobs", "");
  bearer(none);
  EXPECT_EQ(check_access(none, kConfig).status, 403) << "a request without Host";
}

TEST(Access, NoOrWrongTokenIs401OnPageAndApi) {
  for (const char* path : {"/", "/web/app.js", "/jobs", "/options", "/jobs/0123456789abcdef/view/result"}) {
    httplib::Request r = request("GET", path);
    EXPECT_EQ(check_access(r, kConfig).status, 401) << path;
    r.headers.emplace("Authorization", "Bearer wrong");
    r.headers.emplace("Cookie", "pare_token_4321=wrong");
    r.params.emplace("token", "wrong");
    const AccessDecision d = check_access(r, kConfig);
    EXPECT_EQ(d.status, 401) << path;
    EXPECT_FALSE(header(d, "WWW-Authenticate").empty());
  }
  // Another daemon's cookie (another port) is not this one's.
  httplib::Request r = request("GET", "/jobs");
  r.headers.emplace("Cookie", "pare_token_9999=" + kConfig.token);
  EXPECT_EQ(check_access(r, kConfig).status, 401);
}

TEST(Access, TokenUrlRedirectsAndSetsAStrictHttpOnlyCookie) {
  httplib::Request r = request("GET", "/");
  r.params.emplace("token", kConfig.token);
  const AccessDecision d = check_access(r, kConfig);
  EXPECT_EQ(d.status, 302);
  EXPECT_EQ(header(d, "Location"), "/");
  const std::string c = header(d, "Set-Cookie");
  EXPECT_EQ(c.rfind("pare_token_4321=" + kConfig.token + ";", 0), 0u) << c;
  EXPECT_NE(c.find("HttpOnly"), std::string::npos) << c;
  EXPECT_NE(c.find("SameSite=Strict"), std::string::npos) << c;
  EXPECT_EQ(header(d, "Referrer-Policy"), "no-referrer");

  httplib::Request page = request("GET", "/");
  cookie(page);
  EXPECT_EQ(check_access(page, kConfig).status, 0);
}

TEST(Access, StateChangeNeedsJsonTypeOrACustomHeader) {
  // What a cross-site <form> can send: a simple content type, the cookie, the token in the query.
  for (const char* type : {"application/x-www-form-urlencoded", "multipart/form-data; boundary=x", "text/plain", ""}) {
    for (const char* method : {"POST", "DELETE", "PUT"}) {
      httplib::Request r = request(method, "/jobs");
      cookie(r);
      if (*type) r.headers.emplace("Content-Type", type);
      const AccessDecision d = check_access(r, kConfig);
      EXPECT_EQ(d.status, 403) << method << " " << type;
      EXPECT_NE(d.message.find("X-Pare-Client"), std::string::npos);
    }
  }
  // The token in the query never authorises a state change.
  httplib::Request q = request("POST", "/jobs");
  q.params.emplace("token", kConfig.token);
  q.headers.emplace("Content-Type", "application/json");
  EXPECT_EQ(check_access(q, kConfig).status, 401);

  httplib::Request json = request("POST", "/jobs");
  cookie(json);
  json.headers.emplace("Content-Type", "application/json; charset=utf-8");
  EXPECT_EQ(check_access(json, kConfig).status, 0);
  httplib::Request page = request("DELETE", "/jobs/0123456789abcdef");
  cookie(page);
  page.headers.emplace("X-Pare-Client", "page");
  EXPECT_EQ(check_access(page, kConfig).status, 0);
  httplib::Request cli = request("POST", "/jobs");
  bearer(cli);
  cli.headers.emplace("Content-Type", "application/octet-stream");
  EXPECT_EQ(check_access(cli, kConfig).status, 0) << "an upload with the bearer header (curl, pare submit)";
}

}  // namespace
}  // namespace pare::server::detail
