// The pipeline as separate steps: partition, decimate each task, stitch —
// in this process, as separate processes with one killed midway, and under
// mpirun — always the bytes of the in-process job with the same options.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include "common/shapes.h"
#include "pare/io/mesh_io.h"
#include "pare/pipeline/job.h"
#include "pare/pipeline/steps.h"

using namespace pare;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

struct Scratch {
  fs::path path;
  Scratch() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() / ("pare_steps_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Scratch() { fs::remove_all(path); }
};

std::string sphere(const Scratch& s) {
  Mesh m = test::icosphere(6);  // 81,920 triangles
  test::jitter_radial(m, 0.004f, 5);
  const auto p = s.path / "in.ply";
  EXPECT_TRUE(io::write_mesh(m, p.string()));
  return p.string();
}

pipeline::DecimateJob job_for(const std::string& in, const std::string& out) {
  pipeline::DecimateJob job;
  job.input = in;
  job.output = out;
  job.spec.ratio = 6;
  job.chunk_triangles = 8000;
  job.wave_triangles = 20000;
  return job;
}

int run(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

}  // namespace

TEST(Steps, PartitionDecimateStitchGiveTheInProcessBytes) {
  Scratch s;
  const std::string in = sphere(s);
  auto whole = pipeline::run_decimate(job_for(in, (s.path / "whole.ply").string()));
  ASSERT_TRUE(whole) << whole.status().message();

  const std::string dir = (s.path / "dir").string();
  auto sum = pipeline::partition_step(job_for(in, ""), dir);
  ASSERT_TRUE(sum) << sum.status().message();
  EXPECT_GT(sum.value().chunks, 4u);
  EXPECT_GT(sum.value().tasks, 2u);
  EXPECT_LT(sum.value().tasks, sum.value().chunks);
  // Tasks in reverse, as a scheduler might: the order must not matter.
  for (std::uint32_t t = sum.value().tasks; t-- > 0;) ASSERT_TRUE(pipeline::decimate_task_step(dir, t, 2));
  auto st = pipeline::stitch_step(dir, (s.path / "steps.ply").string(), {}, 1);
  ASSERT_TRUE(st) << st.status().message();
  EXPECT_EQ(st.value().output_triangles, whole.value().output_triangles);
  EXPECT_TRUE(slurp(s.path / "whole.ply") == slurp(s.path / "steps.ply")) << "steps and in-process differ";
}

TEST(Steps, StitchNamesTheMissingTasksAndWritesNothing) {
  Scratch s;
  const std::string in = sphere(s);
  const std::string dir = (s.path / "dir").string();
  auto sum = pipeline::partition_step(job_for(in, ""), dir);
  ASSERT_TRUE(sum) << sum.status().message();
  ASSERT_GE(sum.value().tasks, 3u);
  for (std::uint32_t t = 0; t < sum.value().tasks; ++t) {
    if (t != 1) {
      ASSERT_TRUE(pipeline::decimate_task_step(dir, t));
    }
  }
  // A damaged result counts as missing too.
  std::ofstream(dir + "/results/2.result", std::ios::trunc) << "PARERES1 cut short";
  auto missing = pipeline::missing_tasks(dir);
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing.value(), (std::vector<std::uint32_t>{1, 2}));
  const auto out = s.path / "out.ply";
  auto st = pipeline::stitch_step(dir, out.string(), {});
  ASSERT_FALSE(st);
  EXPECT_NE(st.status().message().find("2 of " + std::to_string(sum.value().tasks) + " tasks have no result (1, 2)"),
            std::string::npos)
      << st.status().message();
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(pipeline::decimate_task_step(dir, sum.value().tasks)) << "a task past the end";
}

// The three steps as processes; one task is killed with SIGKILL while it
// runs, leaves no result behind (results are renamed into place), and its
// rerun gives the same output as the in-process job.
TEST(Steps, AKilledTaskRerunsToTheSameOutput) {
  Scratch s;
  Mesh m = test::icosphere(7);  // 327,680 triangles, so a task runs long enough to be killed
  test::jitter_radial(m, 0.004f, 9);
  const std::string in = (s.path / "in.ply").string();
  ASSERT_TRUE(io::write_mesh(m, in));
  const std::string pare = PARE_BINARY, dir = (s.path / "dir").string();
  const std::string opts = " --ratio 6 --chunk-triangles 40000 --wave-triangles 120000 -q";
  ASSERT_EQ(run(pare + " decimate " + in + " -o " + (s.path / "whole.ply").string() + opts), 0);
  ASSERT_EQ(run(pare + " partition " + in + " --out " + dir + opts), 0);

  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::execl(PARE_BINARY, PARE_BINARY, "decimate-chunk", dir.c_str(), "--task", "0", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  const bool killed = WIFSIGNALED(status);
  if (killed) {
    EXPECT_FALSE(fs::exists(dir + "/results/0.result")) << "a killed task left a result";
    for (const auto& e : fs::directory_iterator(dir + "/results"))
      ADD_FAILURE() << "left behind: " << e.path() << " (a temporary the kill could not remove is fine only if "
                    << "stitch ignores it)";
  }
  ASSERT_EQ(run(pare + " stitch " + dir + " -o " + (s.path / "early.ply").string() + " -q 2>/dev/null"), 1)
      << "stitch ran with tasks missing";
  ASSERT_EQ(run(pare + " decimate-chunk " + dir + " --all"), 0);
  ASSERT_EQ(run(pare + " decimate-chunk " + dir + " --chunk 0"), 0) << "--chunk, the old name of --task";
  ASSERT_EQ(run(pare + " stitch " + dir + " -o " + (s.path / "steps.ply").string() + " -q"), 0);
  EXPECT_TRUE(slurp(s.path / "whole.ply") == slurp(s.path / "steps.ply"));
  if (!killed) GTEST_SKIP() << "the task finished before the kill; the rerun was checked, the kill was not";
}

TEST(Steps, MpirunGivesTheSingleProcessBytes) {
  if (run("command -v mpirun > /dev/null") != 0) GTEST_SKIP() << "mpirun not installed";
  const std::string pare = PARE_BINARY;
  Scratch s;
  const std::string in = sphere(s);
  const std::string opts = " --ratio 6 --chunk-triangles 8000 --wave-triangles 20000 -q";
  ASSERT_EQ(run(pare + " decimate " + in + " -o " + (s.path / "one.ply").string() + opts), 0);
  const std::string log = (s.path / "mpi.log").string();
  // note: Open MPI's own start-up allocations look like leaks to
  // LeakSanitizer in the sanitizer build; pare's leaks are checked elsewhere.
  const int rc = run("ASAN_OPTIONS=detect_leaks=0 mpirun --allow-run-as-root --oversubscribe -np 3 " + pare +
                     " decimate " + in + " -o " + (s.path / "mpi.ply").string() + opts + " --mpi --temp-dir " +
                     s.path.string() + " > " + log + " 2>&1");
  const std::string text = slurp(log);
  if (rc == 2 && text.find("built without MPI") != std::string::npos) GTEST_SKIP() << "pare was built without MPI";
  ASSERT_EQ(rc, 0) << text;
  EXPECT_TRUE(slurp(s.path / "one.ply") == slurp(s.path / "mpi.ply")) << "mpirun and one process differ";
  for (const auto& e : fs::directory_iterator(s.path))
    EXPECT_EQ(e.path().filename().string().rfind("pare-mpi-", 0), std::string::npos) << "left behind: " << e.path();
}
