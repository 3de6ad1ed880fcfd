// `pare decimate --mpi`: the separate steps (docs/steps.md) spread over MPI
// ranks. Rank 0 partitions; every rank, rank 0 included, takes the next task
// from a counter in an MPI window as it frees up; rank 0 stitches. The bytes
// are those of the steps run by hand, and of `pare decimate` with the same
// --chunk-triangles and --wave-triangles.
#include <mpi.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "pare/io/mesh_io.h"
#include "pare/pipeline/steps.h"
#include "steps_command.h"

namespace pare::cli {
namespace {

// Rank 0's verdict, broadcast so every rank stops or goes on together.
bool agree(bool ok_here, MPI_Comm comm) {
  int mine = ok_here ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, comm);
  return all == 1;
}

}  // namespace

int run_mpi_decimate(const pipeline::DecimateJob& job_in, const std::string& report_path) {
  MPI_Init(nullptr, nullptr);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  pipeline::DecimateJob job = job_in;
  if (job.threads <= 0) job.threads = 1;

  // Rank 0 makes the directory and tells the others where it is.
  std::string dir;
  bool ok = true;
  if (rank == 0) {
    const char* t = std::getenv("TMPDIR");
    std::string parent = !job.temp_dir.empty() ? job.temp_dir : (t && *t ? std::string(t) : std::string("/tmp"));
    std::string templ = parent + "/pare-mpi-XXXXXX";
    if (::mkdtemp(templ.data())) {
      dir = templ;
    } else {
      spdlog::error("{}: cannot make the shared chunk directory", templ);
      ok = false;
    }
  }
  int len = int(dir.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, MPI_COMM_WORLD);
  dir.resize(std::size_t(len));
  MPI_Bcast(dir.data(), len, MPI_CHAR, 0, MPI_COMM_WORLD);

  std::uint32_t tasks = 0;
  if (rank == 0 && ok) {
    auto s = pipeline::partition_step(job, dir);
    if (!s) {
      spdlog::error("{}", s.status().message());
      ok = false;
    } else {
      tasks = s.value().tasks;
    }
  }
  ok = agree(ok, MPI_COMM_WORLD);
  MPI_Bcast(&tasks, 1, MPI_UINT32_T, 0, MPI_COMM_WORLD);

  // The next task to hand out, in rank 0's window.
  std::uint32_t counter = 0;
  MPI_Win win;
  MPI_Win_create(rank == 0 ? &counter : nullptr, rank == 0 ? sizeof counter : 0, sizeof counter, MPI_INFO_NULL,
                 MPI_COMM_WORLD, &win);
  std::uint32_t done = 0;
  while (ok) {
    const std::uint32_t one = 1;
    std::uint32_t task = 0;
    MPI_Win_lock(MPI_LOCK_EXCLUSIVE, 0, 0, win);
    MPI_Fetch_and_op(&one, &task, MPI_UINT32_T, 0, 0, MPI_SUM, win);
    MPI_Win_unlock(0, win);
    if (task >= tasks) break;
    if (Status s = pipeline::decimate_task_step(dir, task, job.threads); !s) {
      spdlog::error("rank {}: {}", rank, s.message());
      ok = false;
    }
    ++done;
  }
  MPI_Win_free(&win);
  ok = agree(ok, MPI_COMM_WORLD);
  spdlog::debug("rank {}: {} tasks", rank, done);

  int code = ok ? 0 : 1;
  if (rank == 0) {
    if (ok) {
      auto r = pipeline::stitch_step(dir, job.output, job.write, job.threads, job.measure);
      if (!r) {
        spdlog::error("{}", r.status().message());
        code = 1;
      } else {
        if (!report_path.empty())
          if (Status s = io::write_file_atomically(report_path, pipeline::report_to_json(r.value()) + "\n"); !s) {
            spdlog::error("{}", s.message());
            code = 1;
          }
        spdlog::info("{}: {} -> {} triangles (ratio {:.2f}), {} tasks over {} ranks", job.output,
                     r.value().input_triangles, r.value().output_triangles, r.value().ratio, tasks, size);
      }
    }
    std::error_code ec;
    if (!dir.empty()) std::filesystem::remove_all(dir, ec);
  }
  MPI_Bcast(&code, 1, MPI_INT, 0, MPI_COMM_WORLD);
  MPI_Finalize();
  return code;
}

}  // namespace pare::cli
