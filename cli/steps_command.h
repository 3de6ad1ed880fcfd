// The later steps of the pipeline run apart (docs/steps.md): `pare
// decimate-chunk DIR --task K` and `pare stitch DIR -o OUT`; `pare partition`
// shares decimate's options and lives with it. Also the MPI driver behind
// `pare decimate --mpi`.
#pragma once

#include <memory>
#include <string>

#include "pare/pipeline/job.h"

namespace CLI {
class App;
}

namespace pare::cli {

class StepsCommands {
 public:
  explicit StepsCommands(CLI::App& app);
  ~StepsCommands();
  StepsCommands(const StepsCommands&) = delete;
  StepsCommands& operator=(const StepsCommands&) = delete;

  bool parsed() const;
  int run() const;

 private:
  struct Args;
  std::unique_ptr<Args> args_;
};

// `pare decimate --mpi` under mpirun: rank 0 partitions into a directory under
// --temp-dir (which every rank must see), all ranks take tasks from a shared
// counter as they free up, rank 0 stitches. Exit code as the CLI's. In a pare
// built without MPI it says so and fails.
int run_mpi_decimate(const pipeline::DecimateJob& job, const std::string& report_path);

}  // namespace pare::cli
