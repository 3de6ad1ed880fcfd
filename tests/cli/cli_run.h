// What the CLI tests share: a scratch directory per test, and running `pare`
// (or bash) as a child with its output in a log file.
#pragma once

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "common/shapes.h"
#include "pare/io/mesh_io.h"

namespace pare::test {

namespace fs = std::filesystem;

// A fresh directory per test, named after it, removed at the end.
class Scratch {
 public:
  Scratch() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() / ("pare_cli_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
                                         std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& leaf) const { return path_ / leaf; }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void spit(const fs::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

// A child running `pare ARGS...` (or `bash -c SCRIPT`), stdout and stderr into `log`.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const fs::path& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  ~Child() {
    if (pid_ > 0 && !done_) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  int wait() {
    if (!done_) {
      ::waitpid(pid_, &status_, 0);
      done_ = true;
    }
    return status_;
  }
  // Whether it has exited (without blocking).
  bool finished() {
    if (done_) return true;
    if (::waitpid(pid_, &status_, WNOHANG) == pid_) done_ = true;
    return done_;
  }
  void signal(int sig) { ::kill(pid_, sig); }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  bool done_ = false;
};

inline std::vector<std::string> pare_args(std::initializer_list<std::string> rest) {
  std::vector<std::string> a = {PARE_BINARY};
  a.insert(a.end(), rest);
  return a;
}

// Runs pare to the end; the exit code (-signal when killed) and the log.
inline int run_pare(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> all = {PARE_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  Child c(all, log);
  const int st = c.wait();
  return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
}
inline int run_pare(std::initializer_list<std::string> args, const fs::path& log) {
  return run_pare(std::vector<std::string>(args), log);
}

inline int run_bash(const std::string& script, const fs::path& log) {
  Child c({"/bin/bash", "-c", script}, log);
  const int st = c.wait();
  return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
}

inline std::string write_sphere(const fs::path& p, int subdivisions) {
  Mesh m = icosphere(subdivisions);
  jitter_radial(m, 0.004f, 5);
  EXPECT_TRUE(io::write_mesh(m, p.string()));
  return p.string();
}

}  // namespace pare::test
