// `pare`: a thin command line over the pipeline. Exit codes: 0 success,
// 1 bad input or failure, 2 bad usage.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>

#include "commands.h"

int main(int argc, char** argv) {
  // note: a write past the file-size limit then fails with EFBIG and is
  // reported like a full disk, instead of killing the process mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  auto logger = spdlog::stderr_color_mt("pare");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%^[%l]%$ %v");
  spdlog::set_level(spdlog::level::info);
  return pare::cli::run(argc, argv);
}
