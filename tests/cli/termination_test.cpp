// The registry of temporaries that a terminating signal removes. Each case
// runs in a forked child so the handler and its re-raised signal end the
// child, not the test.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "pare/core/temp_files.h"
#include "termination.h"

namespace fs = std::filesystem;
using pare::TempKind;
using pare::TempRegistration;

namespace {

bool make_file(const std::string& p) {
  const int fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

// Runs `body` in a child and returns its wait status.
template <class F>
int in_child(F body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    body();
    ::_exit(0);
  }
  int st = 0;
  ::waitpid(pid, &st, 0);
  return st;
}

class TempFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("pare-tempfiles-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(TempFiles, SigtermRemovesRegisteredFilesThenTheirDirectoryAndDiesOfSigterm) {
  const std::string spill = (dir_ / "spill").string(), inner = spill + "/triangles.bin";
  const std::string temp = (dir_ / ".out.ply.tmp-1").string(), kept = (dir_ / "out.ply").string();
  const int st = in_child([&] {
    pare::cli::remove_temporaries_on_termination();
    if (::mkdir(spill.c_str(), 0700) != 0 || !make_file(inner) || !make_file(temp) || !make_file(kept)) ::_exit(3);
    // Registered directory first, its file second: the handler must still
    // remove the file before the directory.
    TempRegistration d(spill, TempKind::Directory), f(inner, TempKind::File), t(temp, TempKind::File);
    TempRegistration k(kept, TempKind::File);
    k.release();  // committed: no longer a temporary
    ::kill(::getpid(), SIGTERM);
    ::pause();
    ::_exit(4);
  });
  ASSERT_TRUE(WIFSIGNALED(st)) << "wait status " << st;
  EXPECT_EQ(WTERMSIG(st), SIGTERM);
  EXPECT_FALSE(fs::exists(inner));
  EXPECT_FALSE(fs::exists(spill));
  EXPECT_FALSE(fs::exists(temp));
  EXPECT_TRUE(fs::exists(kept)) << "a released path is not the handler's to remove";
}

TEST_F(TempFiles, SigintAndSighupAreHandledTheSameWay) {
  for (int sig : {SIGINT, SIGHUP}) {
    const std::string temp = (dir_ / (std::to_string(sig) + ".tmp")).string();
    const int st = in_child([&] {
      pare::cli::remove_temporaries_on_termination();
      if (!make_file(temp)) ::_exit(3);
      TempRegistration t(temp, TempKind::File);
      ::kill(::getpid(), sig);
      ::pause();
      ::_exit(4);
    });
    ASSERT_TRUE(WIFSIGNALED(st)) << "signal " << sig << ", wait status " << st;
    EXPECT_EQ(WTERMSIG(st), sig);
    EXPECT_FALSE(fs::exists(temp)) << "signal " << sig;
  }
}

TEST_F(TempFiles, MovedAndReassignedRegistrationsKeepExactlyOneOwner) {
  const std::string a = (dir_ / "a").string(), b = (dir_ / "b").string();
  const int st = in_child([&] {
    if (!make_file(a) || !make_file(b)) ::_exit(3);
    TempRegistration ra(a, TempKind::File);
    TempRegistration moved(std::move(ra));
    if (ra.registered() || !moved.registered()) ::_exit(5);
    TempRegistration rb(b, TempKind::File);
    rb = std::move(moved);  // releases b, now owns a
    const int removed = pare::remove_registered_temporaries();
    ::_exit(removed == 1 ? 0 : 6);
  });
  ASSERT_TRUE(WIFEXITED(st)) << st;
  EXPECT_EQ(WEXITSTATUS(st), 0);
  EXPECT_FALSE(fs::exists(a));
  EXPECT_TRUE(fs::exists(b)) << "b's registration was released by the assignment";
}

TEST_F(TempFiles, AFullTableAndOverlongPathsAreNotRegisteredAndNothingBreaks) {
  std::vector<std::string> paths;
  for (int i = 0; i < 100; ++i) paths.push_back((dir_ / (std::to_string(i) + ".tmp")).string());
  const std::string overlong(5000, 'x');
  const int st = in_child([&] {
    std::vector<TempRegistration> regs;
    regs.reserve(paths.size());
    int registered = 0;
    for (const std::string& p : paths) {
      if (!make_file(p)) ::_exit(3);
      regs.emplace_back(p, TempKind::File);
      registered += regs.back().registered();
    }
    TempRegistration too_long(overlong, TempKind::File);
    if (too_long.registered() || registered == 0 || registered >= int(paths.size())) ::_exit(5);
    const int removed = pare::remove_registered_temporaries();
    ::_exit(removed == registered ? 0 : 6);
  });
  ASSERT_TRUE(WIFEXITED(st)) << st;
  EXPECT_EQ(WEXITSTATUS(st), 0);
  int left = 0;
  for (const std::string& p : paths) left += fs::exists(p);
  EXPECT_GT(left, 0) << "the paths past the table's end were never registered";
  EXPECT_LT(left, int(paths.size()));
}

}  // namespace
