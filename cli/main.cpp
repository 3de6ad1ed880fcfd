// `pare`: a thin command line over the pipeline. Exit codes: 0 success,
// 1 bad input or failure, 2 bad usage.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <string>
#include <nlohmann/json.hpp>

#include "commands.h"

namespace {

// note: glibc's malloc marks its heaps for transparent huge pages only when
// told so as the process starts (GLIBC_TUNABLES=glibc.malloc.hugetlb=1), and
// a chunk's engine keeps many arrays too small for LargeVector's own huge
// pages there (under 2 MiB each, hundreds of them alive in a pass): fewer
// TLB misses and page faults. On the 8.2M scalp at 8.5:1 on two threads that
// was 0.962 and 0.968 of the wall in two sets of alternating runs, the same
// bytes. So the command starts itself again once with it set, unless the
// caller's GLIBC_TUNABLES already says what to do with huge pages
// (glibc.malloc.hugetlb=0 turns this off). If the restart fails, the command
// runs as it is. The sanitizers' builds keep their own allocators.
void restart_with_huge_pages(char** argv) {
#if defined(__linux__) && defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  const std::string old = tunables ? tunables : "";
  if (old.find("glibc.malloc.hugetlb") != std::string::npos) return;
  const std::string now = old.empty() ? "glibc.malloc.hugetlb=1" : old + ":glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", now.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
  if (tunables) {
    setenv("GLIBC_TUNABLES", old.c_str(), 1);
  } else {
    unsetenv("GLIBC_TUNABLES");
  }
#else
  (void)argv;
#endif
}

}  // namespace

int main(int argc, char** argv) {
  restart_with_huge_pages(argv);
  // note: a write past the file-size limit then fails with EFBIG and is
  // reported like a full disk, instead of killing the process mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  auto logger = spdlog::stderr_color_mt("pare");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%^[%l]%$ %v");
  spdlog::set_level(spdlog::level::info);
  return pare::cli::run(argc, argv);
}
