// `pare`: a thin command line over the pipeline. Exit codes: 0 success,
// 1 bad input or failure, 2 bad usage.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include "commands.h"

int main(int argc, char** argv) {
  auto logger = spdlog::stderr_color_mt("pare");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%^[%l]%$ %v");
  spdlog::set_level(spdlog::level::info);
  return pare::cli::run(argc, argv);
}
