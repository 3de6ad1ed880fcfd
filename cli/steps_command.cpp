#include "steps_command.h"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdio>

#include "command_impl.h"
#include "option_checks.h"
#include "pare/io/mesh_io.h"
#include "pare/pipeline/options.h"
#include "pare/pipeline/steps.h"
#include "progress.h"

namespace pare::cli {

struct StepsArgs {
  explicit StepsArgs(CLI::App& app);
  bool parsed() const;
  int run();

  CLI::App* chunk = nullptr;
  CLI::App* stitch = nullptr;
  std::string dir;
  std::int64_t task = -1;
  bool all = false;
  int threads = 1;
  std::string output, report;
  bool measure = false, ascii = false, quiet = false;
};

StepsArgs::StepsArgs(CLI::App& app) {
  StepsArgs& a = *this;
  a.chunk = app.add_subcommand("decimate-chunk",
                               "Step 2 of 3: decimate one task of a chunk directory (safe to rerun; docs/steps.md)");
  a.chunk->add_option("dir", a.dir, "Chunk directory written by `pare partition`")->required();
  // note: a task is a wave of one or more chunks; --chunk is the name it had
  // when each task was one chunk, kept so that existing job scripts still run.
  a.chunk->add_option("--task,--chunk", a.task, "Task K (0 .. tasks-1; the manifest's `tasks`; --chunk is an alias)");
  a.chunk->add_flag("--all", a.all, "Every task, one after another");
  a.chunk->add_option("--threads", a.threads, "Worker threads for the task's chunks")
      ->check(table_check(job_option("threads")))
      ->capture_default_str();
  a.stitch = app.add_subcommand("stitch", "Step 3 of 3: join the tasks' results, decimate the seams, write the mesh");
  a.stitch->add_option("dir", a.dir, "Chunk directory")->required();
  a.stitch->add_option("-o,--output", a.output, "Output mesh; format by extension")->required();
  a.stitch->add_option("--threads", a.threads, "Worker threads (0 = all cores)")
      ->check(table_check(job_option("threads")))
      ->capture_default_str();
  a.stitch->add_option("--report", a.report, "Write a JSON report to this file");
  a.stitch->add_flag("--measure", a.measure, "Measure the result against the input");
  a.stitch->add_flag("--ascii", a.ascii, "Write ASCII PLY/STL");
  a.stitch->add_flag("-q,--quiet", a.quiet, "No progress, only errors");
}

bool StepsArgs::parsed() const { return chunk->parsed() || stitch->parsed(); }

int StepsArgs::run() {
  StepsArgs& a = *this;
  if (a.chunk->parsed()) {
    std::vector<std::uint32_t> tasks;
    if (a.all) {
      auto n = pipeline::task_count(a.dir);
      if (!n) {
        spdlog::error("{}", n.status().message());
        return 1;
      }
      for (std::uint32_t t = 0; t < n.value(); ++t) tasks.push_back(t);
    } else if (a.task >= 0) {
      tasks.push_back(std::uint32_t(a.task));
    } else {
      spdlog::error("decimate-chunk: give --task K or --all");
      return 2;
    }
    for (std::uint32_t t : tasks) {
      if (Status s = pipeline::decimate_task_step(a.dir, t, a.threads); !s) {
        spdlog::error("{}", s.message());
        return 1;
      }
    }
    return 0;
  }
  if (a.quiet) spdlog::set_level(spdlog::level::warn);
  if (Status s = pipeline::check_output_path(a.output); !s) {
    spdlog::error("{}", s.message());
    return 2;
  }
  io::WriteOptions w;
  if (a.ascii) w.encoding = io::Encoding::Ascii;
  ProgressLine line(a.quiet);
  auto r = pipeline::stitch_step(a.dir, a.output, w, a.threads, a.measure,
                                 [&](std::string_view st, double f) { line(st, f); });
  line.finish();
  if (!r) {
    spdlog::error("{}", r.status().message());
    return 1;
  }
  if (!a.report.empty())
    if (Status s = io::write_file_atomically(a.report, pipeline::report_to_json(r.value()) + "\n"); !s) {
      spdlog::error("{}", s.message());
      return 1;
    }
  spdlog::info("{}: {} -> {} triangles (ratio {:.2f})", a.output, r.value().input_triangles, r.value().output_triangles,
               r.value().ratio);
  return 0;
}

template class Command<StepsArgs>;

}  // namespace pare::cli
