// The pipeline as separate steps over a shared directory, so that a cluster's
// own scheduler (a Slurm job array, MPI ranks, a shell loop) runs them:
//
//   pare partition IN --out DIR [decimate options]   read, plan, cut: writes DIR
//   pare decimate-chunk DIR --task K                  decimates task K
//   pare stitch DIR -o OUT                            joins, seam pass, writes OUT
//
// The in-process `pare decimate` runs the same stages in one process; given
// the same options (including --wave-triangles) the output bytes are the same.
// Layout and format: docs/steps.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pare/core/progress.h"
#include "pare/core/status.h"
#include "pare/pipeline/job.h"

namespace pare::pipeline {

// 2: the manifest's parameters are keyed as the report's (with their units).
// 3: a result lists the vertices its chunks removed (docs/steps.md).
// 4: the manifest's parameters and a result's stats carry the edge swaps.
inline constexpr int kStepsFormatVersion = 4;

struct StepsSummary {
  std::uint32_t chunks = 0, tasks = 0;
  std::uint64_t triangles = 0, vertices = 0;
};

// Reads job.input and writes DIR/manifest.json, DIR/vertices.ply and one file
// per chunk (DIR/chunks/K.chunk); every file is written atomically, the
// manifest last, so a directory with a manifest is complete. job.output is
// ignored. Without --wave-triangles or --memory each task is one chunk.
Result<StepsSummary> partition_step(const DecimateJob& job, const std::string& dir, const ProgressFn& progress = {},
                                    const CancelToken* cancel = nullptr);

// Decimates task K (a wave: one or more chunks that climb the threshold
// schedule together) and writes DIR/results/K.result atomically. Running it
// again, after a crash or not, writes the same bytes.
Status decimate_task_step(const std::string& dir, std::uint32_t task, int threads = 1,
                          const CancelToken* cancel = nullptr);

// The number of tasks in DIR's manifest.
Result<std::uint32_t> task_count(const std::string& dir);

// The tasks whose results are missing or unreadable (empty: all done).
Result<std::vector<std::uint32_t>> missing_tasks(const std::string& dir);

// Joins every task's result, runs the seam pass and writes `output`. Fails,
// naming the missing tasks, unless every result is there.
Result<JobReport> stitch_step(const std::string& dir, const std::string& output, const io::WriteOptions& write,
                              int threads = 0, bool measure = false, const ProgressFn& progress = {},
                              const CancelToken* cancel = nullptr);

}  // namespace pare::pipeline
