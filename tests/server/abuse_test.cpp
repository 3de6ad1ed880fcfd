// The daemon under abuse, on loopback only and bounded in time: hostile
// requests are 4xx with a message of ours, submissions that a job could not
// read are refused before 202; 200 slow clients, reopened as fast as the
// daemon drops them, leave /health answering, and then, still held, leave job
// status answering while 32 threads send 1,000 mixed requests and a job runs
// to the CLI's bytes.
//
// PARE_ABUSE_SECONDS (default 4) sets how long the slow clients are held for
// the /health measurement; the figures are printed as one "abuse:" line.
// note: GCC 12 at -O3 misreads the long strings these tests build
// ("literal" + std::string(5000, ...)) once they are inlined, as overflows
// (-Warray-bounds, -Wstringop-overflow) or overlapping copies (-Wrestrict);
// which line it picks moves with every edit, here or in the headers. The
// strings are ordinary std::string values.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#pragma GCC diagnostic ignored "-Wstringop-overflow"
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "common/shapes.h"
#include "pare/io/mesh_io.h"

extern char** environ;

namespace pare {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

int connect_loopback(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(std::uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

struct Reply {
  int status = 0;  // 0: no reply
  std::string head, body;
  std::string error() const {
    try {
      return json::parse(body).at("error").get<std::string>();
    } catch (const std::exception&) {
      return "(no JSON error in: " + body.substr(0, 200) + ")";
    }
  }
};

// One request as raw bytes on a fresh connection, read to its close: the
// bytes go out exactly as written (invalid UTF-8, traversal, odd heads).
Reply send_raw(int port, const std::string& request, int timeout_ms = 30000) {
  Reply r;
  const int fd = connect_loopback(port);
  if (fd < 0) return r;
  for (std::size_t sent = 0; sent < request.size();) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;  // the daemon may answer and close before a big body is all sent
    sent += std::size_t(n);
  }
  std::string in;
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  char buf[65536];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count());
    if (left <= 0 || ::poll(&p, 1, left) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    in.append(buf, std::size_t(n));
    // Done once the head and Content-Length bytes are in (the daemon may keep the connection).
    const std::size_t blank = in.find("\r\n\r\n");
    if (blank == std::string::npos) continue;
    const std::size_t cl = in.find("Content-Length: ");
    if (cl != std::string::npos && cl < blank &&
        in.size() >= blank + 4 + std::stoul(in.substr(cl + 16, in.find("\r\n", cl) - cl - 16)))
      break;
  }
  ::close(fd);
  const std::size_t blank = in.find("\r\n\r\n");
  if (in.rfind("HTTP/1.1 ", 0) != 0 || blank == std::string::npos) return r;
  r.status = std::atoi(in.c_str() + 9);
  r.head = in.substr(0, blank);
  r.body = in.substr(blank + 4);
  if (r.head.find("Transfer-Encoding: chunked") != std::string::npos) {
    std::string whole;
    for (std::size_t pos = 0;;) {
      const std::size_t eol = r.body.find("\r\n", pos);
      if (eol == std::string::npos) break;
      const std::size_t n = std::stoul(r.body.substr(pos, eol - pos), nullptr, 16);
      if (n == 0) break;
      whole.append(r.body, eol + 2, n);
      pos = eol + 2 + n + 2;
    }
    r.body = std::move(whole);
  }
  return r;
}

class Daemon {
 public:
  Daemon(const fs::path& dir, std::vector<std::string> extra) : dir_(dir) {
    std::vector<std::string> args = {PARE_BINARY, "serve", "--spool", (dir / "spool").string(), "--port", "0"};
    args.insert(args.end(), extra.begin(), extra.end());
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, (dir / "daemon.err").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    for (const auto end = Clock::now() + std::chrono::seconds(60); pid_ > 0 && Clock::now() < end;) {
      try {
        const json j = json::parse(read_all(dir / "spool" / "daemon.json"));
        if (j.at("pid").get<long>() == long(pid_)) {
          port_ = j.at("port").get<int>();
          token_ = j.at("token").get<std::string>();
          return;
        }
      } catch (const std::exception&) {
      }
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  ~Daemon() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool up() const { return port_ > 0; }
  bool alive() const { return pid_ > 0 && ::kill(pid_, 0) == 0; }
  int exit_code() const { return exit_code_; }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string log() const { return read_all(dir_ / "daemon.err"); }

  std::string request(const std::string& method, const std::string& target, const std::string& body = "",
                      const std::string& type = "application/json") const {
    std::string r = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + token_ +
                    "\r\nConnection: close\r\n";
    if (!body.empty() || method == "POST")
      r += "Content-Type: " + type + "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
    return r + "\r\n" + body;
  }
  Reply call(const std::string& method, const std::string& target, const std::string& body = "",
             const std::string& type = "application/json") const {
    return send_raw(port_, request(method, target, body, type));
  }
  json status(const std::string& id) const {
    const Reply r = call("GET", "/jobs/" + id);
    return r.status == 200 ? json::parse(r.body) : json();
  }
  bool finishes(const std::string& id) const {
    for (const auto end = Clock::now() + std::chrono::seconds(180); Clock::now() < end;) {
      const std::string s = status(id).value("state", "");
      if (s == "done" || s == "failed" || s == "cancelled") return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

 private:
  fs::path dir_;
  pid_t pid_ = -1;
  int port_ = 0, exit_code_ = -1;
  std::string token_;
};

class ServeAbuse : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(PARE_BINARY)) << PARE_BINARY;
    dir_ = fs::temp_directory_path() / ("pare_abuse_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "data");
    good_ = (dir_ / "data" / "good.ply").string();
    ASSERT_TRUE(io::write_mesh(test::icosphere(3, 5.0f), good_).is_ok());
  }
  void TearDown() override {
    if (!HasFailure()) {
      std::error_code ec;
      fs::remove_all(dir_, ec);
    }
  }
  std::string file(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_ / "data" / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p.string();
  }
  static std::string job(const std::string& input) { return json{{"input", input}}.dump(); }

  fs::path dir_;
  std::string good_;
};

struct Case {
  std::string what, request;
  int status;
  std::string message;
};

void expect_refused(const Daemon& d, const std::vector<Case>& cases) {
  for (const Case& c : cases) {
    const Reply r = send_raw(d.port(), c.request);
    EXPECT_EQ(r.status, c.status) << c.what << ": " << r.head << "\n" << r.body.substr(0, 300);
    EXPECT_NE(r.error().find(c.message), std::string::npos) << c.what << ": " << r.error();
    EXPECT_LT(r.body.size(), 1000u) << c.what << ": a refusal quotes too much back";
    std::printf("hostile: %-34s %d %s\n", c.what.c_str(), r.status, r.error().substr(0, 140).c_str());
  }
  EXPECT_EQ(d.call("GET", "/health").status, 200);
}

TEST_F(ServeAbuse, MalformedRequestsAre4xxWithOurMessage) {
  Daemon d(dir_, {});
  ASSERT_TRUE(d.up()) << d.log();
  const std::string deep = "{\"input\": " + std::string(5000, '[') + std::string(5000, ']') + "}";
  const std::string digits(5000, '7');
  const std::vector<Case> cases = {
      {"body not UTF-8", d.request("POST", "/jobs", "{\"input\": \"/tmp/\xff\xfe.ply\"}"), 400, "not UTF-8"},
      {"overlong UTF-8 key", d.request("POST", "/jobs", "{\"\xc0\xaf\": 1}"), 400, "not UTF-8"},
      {"nested 5,000 deep", d.request("POST", "/jobs", deep), 400, "nested deeper than"},
      {"100 KB body string", d.request("POST", "/jobs", job(std::string(100000, 'a'))), 413, "larger than"},
      {"5 KB string in a body", d.request("POST", "/jobs", job("/" + std::string(5000, 'a'))), 400, "a string of"},
      {"100 KB header value", "GET /health HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(100000, 'h') + "\r\n\r\n", 431,
       "request head"},
      {"100 KB query string", d.request("GET", "/jobs?x=" + std::string(100000, 'q')), 431, "request head"},
      {"number beyond double",
       d.request("POST", "/jobs", "{\"input\": \"" + good_ + "\", \"options\": {\"ratio\": 1e999}}"), 400,
       "beyond the range of a double"},
      {"5,000-digit number",
       d.request("POST", "/jobs", "{\"input\": \"" + good_ + "\", \"options\": {\"ratio\": " + digits + "}}"), 400,
       "a number of 5000 characters"},
      {"unknown key", d.request("POST", "/jobs", json{{"input", good_}, {"priority", 9}}.dump()), 400,
       "unknown field 'priority'"},
      {"unknown option", d.request("POST", "/jobs", json{{"input", good_}, {"options", {{"rm", "-rf"}}}}.dump()), 400,
       "unknown option 'rm'"},
      {"'..' in the URL path", d.request("GET", "/jobs/../health"), 400, "'..' segment"},
      {"encoded '..' in the URL path", d.request("GET", "/jobs/%2e%2e/%2e%2e/etc/passwd"), 400, "'..' segment"},
      {"encoded '..' as a job id", d.request("DELETE", "/jobs/%2E%2E"), 400, "'..' segment"},
      {"'..' in the input path", d.request("POST", "/jobs", job(dir_.string() + "/data/../../../proc/self/mem")), 400,
       "kernel file system"},
      {"5,000-digit id", d.request("GET", "/jobs/" + digits), 404, "ids are 16 hex digits"},
      {"5,000-digit id, result", d.request("GET", "/jobs/" + digits + "/result"), 404, "ids are 16 hex digits"},
      {"id not UTF-8", d.request("GET", "/jobs/%ff%fe%fd"), 404, "no job"},
      {"NUL in the URL path", d.request("GET", "/jobs/%00"), 400, "NUL"},
      {"request line not HTTP", "HELLO\r\n\r\n", 400, "malformed request"},
      {"no token", "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 401, "wrong token"},
      {"Host not loopback", "GET /health HTTP/1.1\r\nHost: x\r\n\r\n", 403, "not a loopback address"},
      {"JSON with trailing garbage", d.request("POST", "/jobs", job(good_) + "}}"), 400, "malformed JSON at byte"},
      {"body too big for a status route", d.request("GET", "/jobs", std::string(70000, ' ')), 413, "too large"},
  };
  expect_refused(d, cases);

  // A head that never ends is dropped with 408 after the short header timeout,
  // and costs no thread meanwhile (/health answers at once).
  const int slow = connect_loopback(d.port());
  ASSERT_GE(slow, 0);
  const std::string half = "GET /health HTTP/1.1\r\nHost: x\r\n";
  ASSERT_EQ(::send(slow, half.data(), half.size(), MSG_NOSIGNAL), ssize_t(half.size()));
  const auto t0 = Clock::now();
  EXPECT_EQ(d.call("GET", "/health").status, 200);
  char buf[512] = {};
  pollfd p{slow, POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 20000), 1);
  const ssize_t n = ::recv(slow, buf, sizeof buf - 1, 0);
  ::close(slow);
  EXPECT_GT(ms_since(t0), 1000.0);
  EXPECT_NE(std::string(buf, std::size_t(std::max<ssize_t>(n, 0))).find("408"), std::string::npos) << buf;
  EXPECT_TRUE(d.alive());
}

TEST_F(ServeAbuse, InputsAJobCannotReadAreRefusedBefore202) {
  const fs::path outside = dir_ / "outside";
  fs::create_directories(outside);
  const std::string outside_mesh = (outside / "mesh.ply").string();
  fs::copy_file(good_, outside_mesh);
  fs::create_symlink(outside_mesh, dir_ / "data" / "link.ply");
  fs::create_directories(dir_ / "data" / "not_dicom");
  file("not_dicom/readme.txt", "hello");
  const fs::path fifo = dir_ / "data" / "fifo.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);

  Daemon d(dir_, {"--allow", (dir_ / "data").string()});
  ASSERT_TRUE(d.up()) << d.log();
  EXPECT_NE(d.log().find("jobs may read inputs under " + fs::canonical(dir_ / "data").string()), std::string::npos)
      << d.log();
  const std::string stl_text =
      "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
      "endloop\nendfacet\nendsolid x\n";
  const std::vector<Case> cases = {
      {"/proc/self/mem", d.request("POST", "/jobs", job("/proc/self/mem")), 400, "under /proc, a kernel file system"},
      {"/proc/cpuinfo", d.request("POST", "/jobs", job("/proc/cpuinfo")), 400, "kernel file system"},
      {"/sys file", d.request("POST", "/jobs", job("/sys/kernel/mm/../../power/state")), 400, "kernel file system"},
      {"/dev/zero", d.request("POST", "/jobs", job("/dev/zero")), 400, "under /dev"},
      {"/etc/shadow", d.request("POST", "/jobs", job("/etc/shadow")), 403, "outside the directories"},
      {"outside --allow", d.request("POST", "/jobs", job(outside_mesh)), 403, "outside the directories"},
      {"symlink out of --allow", d.request("POST", "/jobs", job((dir_ / "data" / "link.ply").string())), 403,
       "outside the directories"},
      {"'..' out of --allow", d.request("POST", "/jobs", job((dir_ / "data" / ".." / "outside" / "mesh.ply").string())),
       403, "outside the directories"},
      {"FIFO", d.request("POST", "/jobs", job(fifo.string())), 400, "not a regular file"},
      {"missing file", d.request("POST", "/jobs", job((dir_ / "data" / "none.ply").string())), 400, "No such file"},
      {"relative path", d.request("POST", "/jobs", job("data/good.ply")), 400, "absolute path"},
      {"shadow-like text", d.request("POST", "/jobs", job(file("shadow", "root:*:19000:0:99999:7:::\n"))), 415,
       "not a format pare reads"},
      {"empty .ply", d.request("POST", "/jobs", job(file("empty.ply", ""))), 415, "empty"},
      {"STL named .ply", d.request("POST", "/jobs", job(file("stl.ply", stl_text))), 415,
       "named .ply but its first bytes are not ply (they look like stl)"},
      {"binary named .obj", d.request("POST", "/jobs", job(file("bin.obj", std::string("\0\1\2\3", 4)))), 415,
       "not obj"},
      {"text named .nii", d.request("POST", "/jobs", job(file("text.nii", "not a volume\n"))), 415, "not nifti"},
      {"folder without DICOM", d.request("POST", "/jobs", job((dir_ / "data" / "not_dicom").string())), 415,
       "none of its first 1 files is DICOM"},
      {"4-byte upload", d.request("POST", "/jobs?ratio=2", "abcd", "application/octet-stream"), 415,
       "upload: its first bytes are not a format pare reads"},
      {"upload STL as input_format=ply",
       d.request("POST", "/jobs?input_format=ply", stl_text, "application/octet-stream"), 415,
       "upload: named .ply but"},
  };
  expect_refused(d, cases);
  // Accepted: a mesh inside --allow, an OBJ by its extension, and an upload.
  for (const std::string& body : {job(good_), job(file("tri.obj", "# one\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"))}) {
    const Reply r = d.call("POST", "/jobs", body);
    EXPECT_EQ(r.status, 202) << body << " " << r.body;
  }
  EXPECT_EQ(d.call("POST", "/jobs?ratio=2", stl_text, "application/octet-stream").status, 202);
  // A folder with a DICOM file is a volume input; whether its slices make a series is the reader's to say.
  fs::create_directories(dir_ / "data" / "dicom" / "series");
  std::string slice(132, '\0');
  slice.replace(128, 4, "DICM");
  file("dicom/series/slice1", slice);
  const Reply folder = d.call("POST", "/jobs", job((dir_ / "data" / "dicom").string()));
  EXPECT_EQ(folder.status, 202) << folder.body;
  // No refused submission left a job behind.
  EXPECT_EQ(json::parse(d.call("GET", "/jobs").body).at("jobs").size(), 4u);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_ / "spool" / "jobs"), fs::directory_iterator()), 4);
  // The folder job reaches its reader (the file is no image), not a path refusal.
  const std::string folder_id = json::parse(folder.body).value("id", "");
  ASSERT_TRUE(d.finishes(folder_id));
  EXPECT_EQ(d.status(folder_id).at("error").get<std::string>().find("not a regular file"), std::string::npos)
      << d.status(folder_id).dump();
}

TEST_F(ServeAbuse, WithoutAllowTheStartLineSaysAnyDirectory) {
  {
    Daemon d(dir_, {});
    ASSERT_TRUE(d.up()) << d.log();
    EXPECT_NE(d.log().find("jobs may read inputs under any directory this user can read"), std::string::npos)
        << d.log();
    // /proc and the format rule still hold without --allow.
    EXPECT_EQ(d.call("POST", "/jobs", job("/proc/self/mem")).status, 400);
    EXPECT_EQ(d.call("POST", "/jobs", job(file("four", "abcd"))).status, 415);
  }
  Daemon bad(dir_, {"--allow", (dir_ / "no such dir").string()});
  EXPECT_FALSE(bad.up());
  EXPECT_EQ(bad.exit_code(), 2) << bad.log();
  EXPECT_NE(bad.log().find("--allow"), std::string::npos) << bad.log();
}

TEST_F(ServeAbuse, AClientPastItsConnectionCapLosesItsStalledConnectionsFirst) {
  Daemon d(dir_, {});
  ASSERT_TRUE(d.up()) << d.log();
  // 300 stalled heads from one address against a cap of 256: the first 44 are
  // dropped as the last arrive, long before the 3 s header timeout, and a
  // quick request from the same address still gets in and is answered.
  const std::string half = "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ";
  std::vector<pollfd> fds;
  const auto t0 = Clock::now();
  for (int i = 0; i < 300; ++i) {
    const int fd = connect_loopback(d.port());
    ASSERT_GE(fd, 0);
    ::send(fd, half.data(), half.size(), MSG_NOSIGNAL);
    fds.push_back({fd, POLLIN, 0});
  }
  EXPECT_EQ(d.call("GET", "/health").status, 200);
  int dropped = 0;
  for (const auto end = Clock::now() + std::chrono::milliseconds(1500); Clock::now() < end && dropped < 44;) {
    ::poll(fds.data(), fds.size(), 50);
    dropped = int(std::count_if(fds.begin(), fds.end(), [](const pollfd& p) { return p.revents != 0; }));
  }
  const double took = ms_since(t0);
  for (pollfd& p : fds) ::close(p.fd);
  EXPECT_GE(dropped, 44);
  // The earliest connections are the ones given up.
  EXPECT_NE(fds.front().revents, 0);
  EXPECT_LT(took, 2900.0) << "dropped by the header timeout, not by the cap";
  EXPECT_TRUE(d.alive());
}

// Holds `count` connections that each sent half a request head, reopening
// every one the daemon drops, until `stop`.
void hold_slow_clients(int port, int count, const std::atomic<bool>& stop, std::atomic<long>& reopened) {
  const std::string half = "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ";
  std::vector<pollfd> fds;
  auto open_one = [&] {
    const int fd = connect_loopback(port);
    if (fd >= 0) ::send(fd, half.data(), half.size(), MSG_NOSIGNAL);
    return fd;
  };
  for (int i = 0; i < count; ++i) fds.push_back({open_one(), POLLIN, 0});
  while (!stop) {
    ::poll(fds.data(), fds.size(), 20);
    for (pollfd& p : fds) {
      if (p.fd >= 0 && !(p.revents & (POLLIN | POLLHUP | POLLERR))) continue;
      if (p.fd >= 0) ::close(p.fd);
      p.fd = open_one();
      p.revents = 0;
      ++reopened;
    }
  }
  for (pollfd& p : fds)
    if (p.fd >= 0) ::close(p.fd);
}

struct Latency {
  std::vector<double> ms;
  int failed = 0;
  double pct(double q) {
    if (ms.empty()) return -1;
    std::sort(ms.begin(), ms.end());
    return ms[std::min(ms.size() - 1, std::size_t(q * double(ms.size())))];
  }
};

Latency probe_health(const Daemon& d, double seconds) {
  Latency l;
  const std::string req = d.request("GET", "/health");
  for (const auto end = Clock::now() + std::chrono::duration<double>(seconds); Clock::now() < end;) {
    const auto t = Clock::now();
    const Reply r = send_raw(d.port(), req, 10000);
    if (r.status == 200)
      l.ms.push_back(ms_since(t));
    else
      ++l.failed;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return l;
}

long vm_hwm_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

TEST_F(ServeAbuse, SlowClientsAndMixedLoadWhileAJobRuns) {
  const char* env = std::getenv("PARE_ABUSE_SECONDS");
  const double hold_seconds = env ? std::max(1.0, std::atof(env)) : 4.0;
  Mesh big = test::torus(600, 350, 40.0f, 12.0f);
  test::jitter_radial(big, 0.05f, 11);
  const std::string big_in = (dir_ / "data" / "big.ply").string();
  ASSERT_TRUE(io::write_mesh(big, big_in).is_ok());
  Daemon d(dir_, {"--jobs", "1", "--queue", "1000"});
  ASSERT_TRUE(d.up()) << d.log();

  Latency quiet = probe_health(d, std::max(1.0, hold_seconds / 3));

  std::atomic<bool> stop{false};
  std::atomic<long> reopened{0};
  std::thread slow([&] { hold_slow_clients(d.port(), 200, stop, reopened); });
  struct Stopper {
    std::atomic<bool>& stop;
    std::thread& t;
    ~Stopper() {
      stop = true;
      if (t.joinable()) t.join();
    }
  } stopper{stop, slow};
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the 200 connect
  Latency held = probe_health(d, hold_seconds);
  std::printf(
      "abuse: /health with 200 slow clients for %.0f s: %zu answered (p50 %.2f ms, p99 %.2f ms), %d not "
      "within 10 s\n",
      hold_seconds, held.ms.size(), held.pct(0.5), held.pct(0.99), held.failed);

  const json running_body = {{"input", big_in}, {"options", {{"ratio", 10}, {"threads", 1}}}};
  const Reply submitted = d.call("POST", "/jobs", running_body.dump());
  ASSERT_EQ(submitted.status, 202) << submitted.body;
  const std::string running = json::parse(submitted.body).at("id").get<std::string>();
  for (const auto end = Clock::now() + std::chrono::seconds(60);
       Clock::now() < end && d.status(running).value("state", "") == "queued";)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));

  // 1,000 mixed requests from 32 threads, the slow clients still held.
  const std::string small_in = (dir_ / "data" / "small.ply").string();
  ASSERT_TRUE(io::write_mesh(test::icosphere(2, 3.0f), small_in).is_ok());
  const std::vector<std::string> kinds = {"status",   "status",       "status",  "health",     "list",
                                          "bad_json", "hostile_path", "missing", "result_now", "submit"};
  std::mutex mutex;
  std::map<std::string, std::map<int, int>> statuses;
  std::vector<std::string> submitted_ids;
  double status_ms_total = 0;
  int status_count = 0;
  std::atomic<int> next{0};
  const std::string state_before_mix = d.status(running).value("state", "");
  const auto mixed_start = Clock::now();
  std::vector<std::thread> threads;
  for (int t = 0; t < 32; ++t)
    threads.emplace_back([&] {
      for (int i; (i = next++) < 1000;) {
        const std::string& kind = kinds[std::size_t(i) % kinds.size()];
        const auto t0 = Clock::now();
        Reply r;
        if (kind == "status") r = d.call("GET", "/jobs/" + running);
        if (kind == "health") r = d.call("GET", "/health");
        if (kind == "list") r = d.call("GET", "/jobs");
        if (kind == "bad_json") r = d.call("POST", "/jobs", "{\"input\": \"\xff\"}");
        if (kind == "hostile_path") r = d.call("GET", "/jobs/%2e%2e/" + std::string(5000, '9'));
        if (kind == "missing") r = d.call("DELETE", "/jobs/00000000deadbeef");
        if (kind == "result_now") r = d.call("GET", "/jobs/" + running + "/result?wait=0");
        if (kind == "submit")
          r = d.call("POST", "/jobs", json{{"input", small_in}, {"options", {{"ratio", 2}}}}.dump());
        const double ms = ms_since(t0);
        std::lock_guard lock(mutex);
        ++statuses[kind][r.status];
        if (kind == "status" && r.status == 200) status_ms_total += ms, ++status_count;
        if (kind == "submit" && r.status == 202)
          submitted_ids.push_back(json::parse(r.body).at("id").get<std::string>());
      }
    });
  for (std::thread& t : threads) t.join();
  const double mixed_seconds = ms_since(mixed_start) / 1000.0;
  stop = true;
  slow.join();
  EXPECT_TRUE(d.alive()) << d.log();
  EXPECT_EQ(state_before_mix, "running") << "the job ended before the mixed load: " << state_before_mix;

  // Every answer is the one its kind must get; none is a 5xx or lost.
  const std::map<std::string, int> expected = {{"status", 200},   {"health", 200},       {"list", 200},
                                               {"bad_json", 400}, {"hostile_path", 400}, {"missing", 404},
                                               {"submit", 202}};
  for (const auto& [kind, by_status] : statuses) {
    for (const auto& [status, n] : by_status) {
      if (kind == "result_now")
        EXPECT_TRUE(status == 409 || status == 200) << kind << " " << status << " x" << n;
      else
        EXPECT_EQ(status, expected.at(kind)) << kind << " x" << n;
    }
  }
  EXPECT_EQ(held.failed, 0);
  EXPECT_EQ(quiet.failed, 0);
  EXPECT_GT(reopened.load(), 0) << "the daemon dropped no slow client";
  // note: the target is 100 ms; under a loaded CI machine a loose bound still
  // tells a starved daemon (seconds, as before) from one that answers.
  EXPECT_LT(held.pct(0.99), 1500.0);

  ASSERT_TRUE(d.finishes(running));
  EXPECT_EQ(d.status(running).value("state", ""), "done") << d.status(running).dump();
  for (const std::string& id : submitted_ids) {
    ASSERT_TRUE(d.finishes(id));
    EXPECT_EQ(d.status(id).value("state", ""), "done") << id;
  }
  EXPECT_EQ(json::parse(d.call("GET", "/jobs").body).at("jobs").size(), 1 + submitted_ids.size());
  const Reply result = d.call("GET", "/jobs/" + running + "/result");
  ASSERT_EQ(result.status, 200);

  const fs::path cli_out = dir_ / "cli.ply";
  const std::string cmd =
      std::string(PARE_BINARY) + " decimate '" + big_in + "' -o '" + cli_out.string() + "' --ratio 10 --threads 1 -q";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_TRUE(result.body == read_all(cli_out)) << "the job under load differs from pare decimate";

  double load[3] = {};
  if (std::FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = -1;
    std::fclose(f);
  }
  std::printf(
      "abuse: /health p50 %.2f ms p99 %.2f ms alone (%zu probes); p50 %.2f ms p99 %.2f ms with 200 slow clients "
      "held %.0f s (%zu probes, %ld reopened); GET /jobs/{id} %.0f req/s in the mix (%d, mean %.2f ms), mix of "
      "1000 in %.2f s; daemon VmHWM %ld KiB; load %.2f %.2f %.2f\n",
      quiet.pct(0.5), quiet.pct(0.99), quiet.ms.size(), held.pct(0.5), held.pct(0.99), hold_seconds, held.ms.size(),
      reopened.load(), status_count / mixed_seconds, status_count, status_ms_total / std::max(1, status_count),
      mixed_seconds, vm_hwm_kib(d.pid()), load[0], load[1], load[2]);
}

}  // namespace
}  // namespace pare
