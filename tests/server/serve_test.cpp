// `pare serve` end to end: a real daemon on a free port, real client
// processes, and the spool on disk. Every wait is a poll with a deadline on
// an observable state (a job's state, a file, a pid), never a fixed sleep.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <httplib.h>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/dicom_series.h"
#include "common/shapes.h"
#include "pare/io/mesh_io.h"

extern char** environ;

namespace pare {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr auto kDeadline = std::chrono::seconds(120);

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Polls `done` until it holds or the deadline passes.
bool eventually(const std::function<bool()>& done, std::chrono::seconds deadline = kDeadline) {
  const auto end = Clock::now() + deadline;
  while (Clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

pid_t spawn(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

// Exit code, or -signal when killed.
int wait_exit(pid_t pid) {
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1000;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

struct CliRun {
  int code = -1;
  std::string out, err;
};

class ServeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared_ = fs::temp_directory_path() / ("pare_serve_shared_" + std::to_string(getpid()));
    fs::create_directories(shared_);
    // Big enough to be caught running (over a second at one thread), made once.
    Mesh big = test::torus(1000, 500, 40.0f, 12.0f);
    test::jitter_radial(big, 0.05f, 7);
    ASSERT_TRUE(io::write_mesh(big, (shared_ / "big.ply").string()).is_ok());
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(shared_, ec);
  }

  void SetUp() override {
    ASSERT_TRUE(fs::exists(PARE_BINARY)) << "build the `pare` target first: " << PARE_BINARY;
    dir_ = fs::temp_directory_path() / ("pare_serve_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    spool_ = dir_ / "spool";
  }
  void TearDown() override {
    stop_daemon(SIGKILL);
    if (!HasFailure()) {
      std::error_code ec;
      fs::remove_all(dir_, ec);
    } else {
      std::fprintf(stderr, "daemon log:\n%s\n", slurp(dir_ / "daemon.err").c_str());
    }
  }

  std::string big() const { return (shared_ / "big.ply").string(); }

  std::string write(const std::string& name, const Mesh& m) {
    std::string path = (dir_ / name).string();
    EXPECT_TRUE(io::write_mesh(m, path).is_ok());
    return path;
  }

  void start_daemon(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {PARE_BINARY, "serve", "--spool", spool_.string(), "--port", "0"};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_ = spawn(args, dir_ / "daemon.out", dir_ / "daemon.err");
    ASSERT_GT(pid_, 0);
    // Ready when daemon.json names this process (a killed one's file may still be there).
    const bool up = eventually([&] {
      try {
        const json j = json::parse(slurp(spool_ / "daemon.json"));
        if (j.at("pid").get<long>() != long(pid_)) return false;
        port_ = j.at("port").get<int>();
        token_ = j.at("token").get<std::string>();
        return true;
      } catch (const std::exception&) {
        return false;
      }
    });
    ASSERT_TRUE(up) << slurp(dir_ / "daemon.err");
  }

  int stop_daemon(int sig) {
    if (pid_ <= 0) return 0;
    ::kill(pid_, sig);
    const int code = wait_exit(pid_);
    pid_ = -1;
    return code;
  }

  httplib::Client client(bool with_token = true) const {
    httplib::Client c("127.0.0.1", port_);
    if (with_token) c.set_bearer_token_auth(token_.c_str());
    c.set_read_timeout(120);
    return c;
  }

  json get_json(const std::string& path) {
    auto c = client();
    auto r = c.Get(path.c_str());
    if (!r || r->status != 200) {
      ADD_FAILURE() << "GET " << path << ": " << (r ? std::to_string(r->status) + " " + r->body : "no reply");
      return json();
    }
    return json::parse(r->body);
  }

  std::string submit(const json& body, int expect = 202) {
    auto c = client();
    auto r = c.Post("/jobs", body.dump(), "application/json");
    EXPECT_TRUE(r);
    if (!r) return "";
    EXPECT_EQ(r->status, expect) << r->body;
    if (r->status != 202) return "";
    return json::parse(r->body).at("id").get<std::string>();
  }

  std::string state(const std::string& id) { return get_json("/jobs/" + id).value("state", ""); }

  bool finishes(const std::string& id) {
    return eventually([&] {
      const std::string s = state(id);
      return s == "done" || s == "failed" || s == "cancelled";
    });
  }

  // Uploads `body` to POST /jobs?query, waits for the job to end done and
  // returns its result's bytes (a failed assertion leaves them empty).
  std::string upload_result(const std::string& query, const std::string& body) {
    auto c = client();
    auto r = c.Post(("/jobs?" + query).c_str(), body, "application/octet-stream");
    EXPECT_TRUE(r && r->status == 202) << (r ? r->body : "no answer");
    if (!r || r->status != 202) return "";
    const std::string id = json::parse(r->body).at("id").get<std::string>();
    EXPECT_TRUE(finishes(id));
    EXPECT_EQ(state(id), "done") << get_json("/jobs/" + id).dump();
    auto res = c.Get(("/jobs/" + id + "/result").c_str());
    EXPECT_TRUE(res && res->status == 200);
    return res ? res->body : "";
  }

  CliRun cli(const std::vector<std::string>& args) {
    std::vector<std::string> all = {PARE_BINARY};
    all.insert(all.end(), args.begin(), args.end());
    static int n = 0;
    const fs::path out = dir_ / ("cli" + std::to_string(++n) + ".out"),
                   err = dir_ / ("cli" + std::to_string(n) + ".err");
    CliRun r;
    r.code = wait_exit(spawn(all, out, err));
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  static fs::path shared_;
  fs::path dir_, spool_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::string token_;
};

fs::path ServeTest::shared_;

TEST_F(ServeTest, TwentyJobsFromSeveralClientsMatchTheCli) {
  Mesh sphere = test::uv_sphere(40, 60, 20.0f);
  test::jitter_radial(sphere, 0.2f, 1);
  Mesh ico = test::icosphere(4, 15.0f);
  test::jitter_radial(ico, 0.1f, 2);
  const std::vector<std::string> inputs = {write("sphere.ply", sphere), write("torus.ply", test::torus(80, 40, 20, 6)),
                                           write("ico.stl", ico), write("cube.obj", test::cube(20, 30.0f))};
  const std::vector<std::vector<std::string>> params = {{"--ratio", "8.5"},
                                                        {"--ratio", "4", "--quality", "2"},
                                                        {"--quality", "1"},
                                                        {"--target-triangles", "500", "--relative"},
                                                        {"--ratio", "3", "--no-normal-criterion", "--ascii"}};
  start_daemon({"--jobs", "2"});

  // Twenty client processes at once, each submitting, waiting and fetching.
  std::vector<pid_t> clients;
  std::vector<std::vector<std::string>> job_args;
  for (int i = 0; i < 20; ++i) {
    std::vector<std::string> a = {inputs[std::size_t(i) % inputs.size()]};
    const auto& p = params[std::size_t(i) % params.size()];
    a.insert(a.end(), p.begin(), p.end());
    job_args.push_back(a);
    const std::string ext = fs::path(a[0]).extension().string();
    std::vector<std::string> cmd = {PARE_BINARY, "submit"};
    cmd.insert(cmd.end(), a.begin(), a.end());
    for (const char* x : {"--wait", "--spool"}) cmd.push_back(x);
    cmd.push_back(spool_.string());
    cmd.push_back("-o");
    cmd.push_back((dir_ / ("daemon_" + std::to_string(i) + ext)).string());
    clients.push_back(
        spawn(cmd, dir_ / ("submit" + std::to_string(i) + ".out"), dir_ / ("submit" + std::to_string(i) + ".err")));
  }
  for (std::size_t i = 0; i < clients.size(); ++i)
    EXPECT_EQ(wait_exit(clients[i]), 0) << slurp(dir_ / ("submit" + std::to_string(i) + ".err"));

  for (int i = 0; i < 20; ++i) {
    const std::string ext = fs::path(job_args[std::size_t(i)][0]).extension().string();
    std::vector<std::string> a = {"decimate"};
    a.insert(a.end(), job_args[std::size_t(i)].begin(), job_args[std::size_t(i)].end());
    const fs::path cli_out = dir_ / ("cli_" + std::to_string(i) + ext);
    for (const std::string& x : {std::string("-o"), cli_out.string(), std::string("-q")}) a.push_back(x);
    const CliRun r = cli(a);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string daemon_bytes = slurp(dir_ / ("daemon_" + std::to_string(i) + ext));
    EXPECT_FALSE(daemon_bytes.empty());
    EXPECT_TRUE(daemon_bytes == slurp(cli_out)) << "job " << i << " differs from pare decimate";
  }

  const CliRun list = cli({"jobs", "--json", "--spool", spool_.string()});
  ASSERT_EQ(list.code, 0) << list.err;
  const json jobs = json::parse(list.out).at("jobs");
  EXPECT_EQ(jobs.size(), 20u);
  for (const json& j : jobs) EXPECT_EQ(j.at("state"), "done") << j.dump();
  const json one = get_json("/jobs/" + jobs[0].at("id").get<std::string>());
  EXPECT_EQ(one.at("progress").get<double>(), 100.0);
  EXPECT_GT(one.at("report").at("input_triangles").get<int>(), 0);
  EXPECT_TRUE(one.at("timings").contains("run_seconds"));
}

TEST_F(ServeTest, UploadedMeshMatchesTheCli) {
  const std::string in = write("torus.ply", test::torus(60, 30, 20, 6));
  start_daemon();
  const std::string result = upload_result("ratio=5&relative", slurp(in));
  const CliRun cl = cli({"decimate", in, "-o", (dir_ / "cli.ply").string(), "--ratio", "5", "--relative", "-q"});
  ASSERT_EQ(cl.code, 0) << cl.err;
  EXPECT_TRUE(!result.empty() && result == slurp(dir_ / "cli.ply"));
}

// A volume in one file is uploaded like a mesh; the job extracts and decimates it as the CLI does.
TEST_F(ServeTest, UploadedVolumeMatchesTheCli) {
  Volume v;
  v.dims = {40, 36, 32};
  v.type = ScalarType::UInt8;
  v.data.resize(v.voxel_count());
  for (std::uint64_t k = 0; k < v.dims[2]; ++k)
    for (std::uint64_t j = 0; j < v.dims[1]; ++j)
      for (std::uint64_t i = 0; i < v.dims[0]; ++i) {
        const double x = double(i) - 19.5, y = (double(j) - 17.5) * 1.2, z = double(k) - 15.5;
        v.data[(k * v.dims[1] + j) * v.dims[0] + i] = std::byte(std::sqrt(x * x + y * y + z * z) < 13.0 ? 200 : 0);
      }
  const std::string in = (dir_ / "ball.nii").string();
  test::write_nifti(v, in);
  start_daemon();
  const std::string result = upload_result("input_format=nii&iso=100&ratio=4", slurp(in));
  const CliRun cl = cli({"decimate", in, "-o", (dir_ / "cli.ply").string(), "--iso", "100", "--ratio", "4", "-q"});
  ASSERT_EQ(cl.code, 0) << cl.err;
  EXPECT_TRUE(!result.empty() && result == slurp(dir_ / "cli.ply"));
  // A volume format the upload route does not take is named in the refusal.
  auto c = client();
  auto bad = c.Post("/jobs?input_format=nhdr&iso=100", slurp(in), "application/octet-stream");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_NE(bad->body.find("nii.gz"), std::string::npos) << bad->body;
}

TEST_F(ServeTest, CancelRunningJobAndFollowAResult) {
  start_daemon({"--jobs", "2"});
  const std::string slow = submit({{"input", big()}, {"options", {{"threads", 1}, {"ratio", 20}}}});
  ASSERT_FALSE(slow.empty());
  ASSERT_TRUE(eventually([&] {
    const json j = get_json("/jobs/" + slow);
    return j.value("state", "") == "running" && j.value("stage", json()).is_string() && j["stage"] == "decimate";
  }));

  // A result asked for while its job runs is streamed once the job ends.
  const std::string small_in = write("sphere.ply", test::uv_sphere(60, 80, 10.0f));
  const std::string followed = submit({{"input", small_in}, {"options", {{"ratio", 6}}}});
  std::string streamed;
  int streamed_status = 0;
  std::thread reader([&] {
    auto c = client();
    auto r = c.Get(("/jobs/" + followed + "/result").c_str());
    if (r) streamed_status = r->status, streamed = r->body;
  });
  // note: joined on every way out, so a failed assertion reports instead of
  // ending the process through std::terminate (as it once did in CI).
  struct Joiner {
    std::thread& t;
    ~Joiner() {
      if (t.joinable()) t.join();
    }
  } joiner{reader};

  auto c = client();
  const json before = get_json("/jobs/" + slow);
  auto del = c.Delete(("/jobs/" + slow).c_str());
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 202) << del->body << "; the job just before: " << before.dump();
  ASSERT_TRUE(finishes(slow));
  const json j = get_json("/jobs/" + slow);
  EXPECT_EQ(j.at("state"), "cancelled") << j.dump();
  EXPECT_NE(j.at("error").get<std::string>().find("cancel"), std::string::npos);
  auto res = c.Get(("/jobs/" + slow + "/result").c_str());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 409);

  reader.join();
  ASSERT_TRUE(finishes(followed));
  EXPECT_EQ(streamed_status, 200);
  const CliRun cl = cli({"decimate", small_in, "-o", (dir_ / "cli.ply").string(), "--ratio", "6", "-q"});
  ASSERT_EQ(cl.code, 0);
  EXPECT_TRUE(streamed == slurp(dir_ / "cli.ply"));

  // Deleting a finished job removes it and its files.
  auto gone = c.Delete(("/jobs/" + followed).c_str());
  ASSERT_TRUE(gone);
  EXPECT_EQ(gone->status, 200);
  EXPECT_FALSE(fs::exists(spool_ / "jobs" / followed));
  EXPECT_EQ(c.Get(("/jobs/" + followed).c_str())->status, 404);
}

TEST_F(ServeTest, MalformedInputFailsAloneAndRequestsAreChecked) {
  const std::string bad = (dir_ / "broken.ply").string();
  std::ofstream(bad)
      << "ply\nformat binary_little_endian 1.0\nelement vertex 99999999\nproperty float x\nend_header\n\1\2";
  const std::string good = write("good.ply", test::icosphere(3, 5.0f));
  start_daemon();
  const std::string bad_id = submit({{"input", bad}, {"options", {{"ratio", 4}}}});
  const std::string good_id = submit({{"input", good}, {"options", {{"ratio", 4}}}});
  auto c = client();
  auto upload = c.Post("/jobs?ratio=2", std::string("solid nonsense\nfacet oops\n"), "application/octet-stream");
  ASSERT_TRUE(upload);
  ASSERT_EQ(upload->status, 202);
  const std::string bad_upload = json::parse(upload->body).at("id").get<std::string>();
  for (const std::string& id : {bad_id, good_id, bad_upload}) ASSERT_TRUE(finishes(id));
  EXPECT_EQ(state(bad_id), "failed");
  EXPECT_NE(get_json("/jobs/" + bad_id).at("error").get<std::string>().find("broken.ply"), std::string::npos);
  EXPECT_EQ(state(bad_upload), "failed");
  EXPECT_EQ(state(good_id), "done");
  EXPECT_EQ(get_json("/health").at("status"), "ok");

  // Requests the daemon refuses, each with a JSON message.
  const fs::path fifo = dir_ / "fifo.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::vector<std::pair<std::string, std::string>> refused = {
      {"{not json", "malformed JSON"},
      {json{{"input", good}, {"options", {{"ratio", -1}}}}.dump(), "ratio"},
      {json{{"input", good}, {"options", {{"speed", 3}}}}.dump(), "unknown option 'speed'"},
      {json{{"input", good}, {"options", {{"output", "/tmp/x.ply"}}}}.dump(), "daemon names results"},
      {json{{"input", good}, {"format", "exe"}}.dump(), "format 'exe'"},
      {json{{"input", "good.ply"}}.dump(), "absolute path"},
      {json{{"input", "/dev/zero"}}.dump(), "under /dev"},
      {json{{"input", fifo.string()}}.dump(), "not a regular file"},
      {json{{"input", dir_.string()}}.dump(), "is DICOM"},  // a folder is read as DICOM; this one holds none
      {json{{"input", (dir_ / "missing.ply").string()}}.dump(), "No such file"},
      {json{{"input", good}, {"extra", 1}}.dump(), "unknown field"},
      {std::string(70000, ' '), "larger than"},
      // nlohmann throws out_of_range, not parse_error, for this number.
      {"{\"input\": \"" + good + "\", \"options\": {\"ratio\": 1e999}}", "1e999"},
  };
  for (const auto& [body, message] : refused) {
    auto r = c.Post("/jobs", body, "application/json");
    ASSERT_TRUE(r) << body.substr(0, 80);
    EXPECT_TRUE(r->status == 400 || r->status == 413 || r->status == 415) << r->status << " " << body.substr(0, 80);
    EXPECT_NE(json::parse(r->body).at("error").get<std::string>().find(message), std::string::npos)
        << r->body << " for " << body.substr(0, 80);
  }
  auto nope = c.Get("/jobs/0123456789abcdef");
  ASSERT_TRUE(nope);
  EXPECT_EQ(nope->status, 404);
  EXPECT_EQ(c.Get("/nothing-here")->status, 404);
  EXPECT_EQ(get_json("/jobs").at("jobs").size(), 3u);
  EXPECT_EQ(get_json("/health").at("status"), "ok");
}

TEST_F(ServeTest, RequestsWithoutTheTokenAre401) {
  start_daemon();
  auto anonymous = client(false);
  for (const char* path : {"/health", "/jobs", "/jobs/0123456789abcdef"}) {
    auto r = anonymous.Get(path);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401) << path;
  }
  auto post = anonymous.Post("/jobs", json{{"input", "/etc/hostname"}}.dump(), "application/json");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 401);
  httplib::Client wrong("127.0.0.1", port_);
  wrong.set_bearer_token_auth(std::string(token_.size(), 'a').c_str());
  EXPECT_EQ(wrong.Get("/health")->status, 401);
  EXPECT_EQ(client().Get("/health")->status, 200);
  // The token file is its user's alone.
  struct stat st {};
  ASSERT_EQ(::stat((spool_ / "daemon.json").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

TEST_F(ServeTest, FullQueueIs503) {
  start_daemon({"--jobs", "1", "--queue", "1"});
  const std::string small = write("small.ply", test::icosphere(2, 3.0f));
  const std::string running = submit({{"input", big()}, {"options", {{"threads", 1}, {"ratio", 20}}}});
  ASSERT_TRUE(eventually([&] { return state(running) == "running"; }));
  const std::string queued = submit({{"input", small}});
  EXPECT_EQ(state(queued), "queued");
  auto c = client();
  auto r = c.Post("/jobs", json{{"input", small}}.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  EXPECT_NE(json::parse(r->body).at("error").get<std::string>().find("queue full"), std::string::npos) << r->body;
  const CliRun cl = cli({"submit", small, "--spool", spool_.string()});
  EXPECT_EQ(cl.code, 1);
  EXPECT_NE(cl.err.find("queue full"), std::string::npos) << cl.err;
  // Cancelling the queued one frees its place.
  EXPECT_EQ(cli({"cancel", queued, "--spool", spool_.string()}).code, 0);
  EXPECT_EQ(state(queued), "cancelled");
  EXPECT_FALSE(submit({{"input", small}}).empty());
  c.Delete(("/jobs/" + running).c_str());
  EXPECT_TRUE(finishes(running));
}

TEST_F(ServeTest, SigkillWithJobsQueuedAndRunningLosesNone) {
  Mesh mid = test::torus(400, 300, 40.0f, 12.0f);
  const std::string mid_in = write("mid.ply", mid);
  const std::string small = write("small.ply", test::icosphere(3, 3.0f));
  start_daemon({"--jobs", "1"});
  std::vector<std::string> ids = {submit({{"input", mid_in}, {"options", {{"ratio", 8.5}, {"threads", 1}}}})};
  for (int i = 0; i < 5; ++i) ids.push_back(submit({{"input", small}, {"options", {{"ratio", 2 + i}}}}));
  ASSERT_TRUE(eventually([&] { return state(ids[0]) == "running"; }));
  EXPECT_EQ(state(ids[1]), "queued");
  EXPECT_EQ(stop_daemon(SIGKILL), -SIGKILL);

  start_daemon({"--jobs", "2"});
  const json list = get_json("/jobs").at("jobs");
  ASSERT_EQ(list.size(), ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(list[i].at("id"), ids[i]);  // submission order kept
  for (const std::string& id : ids) {
    ASSERT_TRUE(finishes(id));
    EXPECT_EQ(state(id), "done") << get_json("/jobs/" + id).dump();
  }
  EXPECT_EQ(get_json("/jobs/" + ids[0]).at("attempts"), 2);
  const CliRun cl = cli({"decimate", mid_in, "-o", (dir_ / "cli.ply").string(), "--ratio", "8.5", "-q"});
  ASSERT_EQ(cl.code, 0);
  const CliRun fetched = cli({"fetch", ids[0], "-o", (dir_ / "fetched.ply").string(), "--spool", spool_.string()});
  ASSERT_EQ(fetched.code, 0) << fetched.err;
  EXPECT_TRUE(slurp(dir_ / "fetched.ply") == slurp(dir_ / "cli.ply"));
}

TEST_F(ServeTest, JobInterruptedTooOftenIsMarkedFailed) {
  // A job that was running when daemons died kMaxAttempts times may be what kills them.
  const fs::path job = spool_ / "jobs" / "00000000000000aa";
  fs::create_directories(job);
  std::ofstream(job / "job.json") << json{
      {"id", "00000000000000aa"}, {"seq", 1},        {"state", "running"},        {"input", "/nonexistent.ply"},
      {"uploaded", false},        {"format", "ply"}, {"options", json::object()}, {"attempts", 3},
      {"submitted_ms", 1},        {"started_ms", 2}, {"finished_ms", 0},          {"error", ""},
      {"report", nullptr}}.dump();
  fs::create_directories(spool_ / "jobs" / "00000000000000bb");  // an upload never accepted
  start_daemon();
  const json j = get_json("/jobs/00000000000000aa");
  EXPECT_EQ(j.at("state"), "failed");
  EXPECT_NE(j.at("error").get<std::string>().find("interrupted 3 times"), std::string::npos);
  EXPECT_FALSE(fs::exists(spool_ / "jobs" / "00000000000000bb"));
}

TEST_F(ServeTest, SigtermCheckpointsRunningJobsAndExitsZero) {
  const std::string small = write("small.ply", test::icosphere(2, 3.0f));
  start_daemon({"--jobs", "1"});
  const std::string running = submit({{"input", big()}, {"options", {{"threads", 1}, {"ratio", 20}}}});
  const std::string queued = submit({{"input", small}});
  ASSERT_TRUE(eventually([&] { return state(running) == "running"; }));
  EXPECT_EQ(stop_daemon(SIGTERM), 0) << slurp(dir_ / "daemon.err");
  EXPECT_FALSE(fs::exists(spool_ / "daemon.json"));
  for (const std::string& id : {running, queued}) {
    const json j = json::parse(slurp(spool_ / "jobs" / id / "job.json"));
    EXPECT_EQ(j.at("state"), "queued") << j.dump();
    EXPECT_EQ(j.at("attempts"), 0);
  }
  EXPECT_NE(slurp(spool_ / "daemon.log").find("stopped"), std::string::npos);
  // With no daemon the clients say so.
  const CliRun r = cli({"jobs", "--spool", spool_.string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("pare serve"), std::string::npos) << r.err;
}

TEST_F(ServeTest, FinishedJobsExpire) {
  const std::string small = write("small.ply", test::icosphere(2, 3.0f));
  start_daemon({"--keep-results", "1s"});
  const std::string id = submit({{"input", small}});
  auto c = client();
  // note: not finishes(id) first: under load a poll can come more than the 1 s
  // after the job ended, when it is already gone. The log says it ran.
  // The janitor forgets a job before it removes its folder; wait for both.
  EXPECT_TRUE(eventually(
      [&] {
        const auto r = c.Get(("/jobs/" + id).c_str());  // no reply under load: asked again
        return r && r->status == 404 && !fs::exists(spool_ / "jobs" / id);
      },
      std::chrono::seconds(60)));
  const std::string log = slurp(spool_ / "daemon.log");
  EXPECT_NE(log.find("job " + id + ": done"), std::string::npos) << log;
  EXPECT_NE(log.find("job " + id + ": expired, removed"), std::string::npos) << log;
}

TEST_F(ServeTest, SubmitTakesDecimatesOptionNames) {
  const CliRun help = cli({"decimate", "--help"});
  const CliRun submit_help = cli({"submit", "--help"});
  for (const char* name : {"--ratio",
                           "--target-triangles",
                           "--quality",
                           "--distance-to-plane",
                           "--distance-to-edge",
                           "--feature-angle",
                           "--aspect-ratio",
                           "--normal-variation",
                           "--iterations",
                           "--no-normal-criterion",
                           "--relative",
                           "--initial-error",
                           "--error-increment",
                           "--max-error",
                           "--threads",
                           "--memory",
                           "--chunk-triangles",
                           "--measure",
                           "--ascii",
                           "--big-endian"}) {
    EXPECT_NE(help.out.find(name), std::string::npos) << name;
    EXPECT_NE(submit_help.out.find(name), std::string::npos) << name;
  }
}

}  // namespace
}  // namespace pare

namespace pare {
namespace {

// The page's access rules on a real daemon: the printed token URL, the cookie
// it sets, and each refusal (foreign Host, no token, a cross-site form's POST).
TEST_F(ServeTest, PageTokenUrlCookieAndRefusals) {
  start_daemon();
  const json info = json::parse(slurp(spool_ / "daemon.json"));
  const std::string page_url = info.at("page_url").get<std::string>();
  EXPECT_EQ(page_url, "http://127.0.0.1:" + std::to_string(port_) + "/?token=" + token_);
  EXPECT_TRUE(eventually([&] { return slurp(dir_ / "daemon.out").find(page_url) != std::string::npos; }))
      << "pare serve prints the page's URL";
  ::unsetenv("DISPLAY");
  ::unsetenv("WAYLAND_DISPLAY");
  const CliRun open = cli({"open", "--spool", spool_.string()});
  EXPECT_EQ(open.code, 0) << open.err;
  EXPECT_EQ(open.out, page_url + "\n");

  httplib::Client c("127.0.0.1", port_);
  auto r = c.Get(("/?token=" + token_).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 302);
  const std::string set_cookie = r->get_header_value("Set-Cookie");
  EXPECT_NE(set_cookie.find("HttpOnly"), std::string::npos) << set_cookie;
  EXPECT_NE(set_cookie.find("SameSite=Strict"), std::string::npos) << set_cookie;
  const httplib::Headers with_cookie = {{"Cookie", set_cookie.substr(0, set_cookie.find(';'))}};
  r = c.Get("/", with_cookie);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_NE(r->body.find("<title>pare</title>"), std::string::npos);
  r = c.Get("/options", with_cookie);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);

  r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401) << "the page without the token";
  r = c.Get("/web/app.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401) << "an asset without the token";

  httplib::Headers rebound = with_cookie;
  rebound.emplace("Host", "attacker.example:" + std::to_string(port_));
  rebound.emplace("Authorization", "Bearer " + token_);
  r = c.Get("/jobs", rebound);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << "a DNS-rebound Host";

  const std::string body = R"({"input": ")" + big() + R"("})";
  r = c.Post("/jobs", with_cookie, body, "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << "a cross-site form's POST: " << r->body;
  r = c.Delete("/jobs/0123456789abcdef", with_cookie);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << "a DELETE without the custom header";
  httplib::Headers page = with_cookie;
  page.emplace("X-Pare-Client", "page");
  r = c.Delete("/jobs/0123456789abcdef", page);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404) << "the page's own DELETE reaches the route";
  EXPECT_EQ(get_json("/jobs").at("jobs").size(), 0u) << "no refused request made a job";
}

}  // namespace
}  // namespace pare
