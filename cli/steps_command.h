// The later steps of the pipeline run apart (docs/steps.md): `pare
// decimate-chunk DIR --task K` and `pare stitch DIR -o OUT`; `pare partition`
// shares decimate's options and lives with it. Also the MPI driver behind
// `pare decimate --mpi`.
#pragma once

#include <string>
#include "command.h"

#include "pare/pipeline/job.h"

namespace pare::cli {

struct StepsArgs;
extern template class Command<StepsArgs>;
using StepsCommands = Command<StepsArgs>;

// `pare decimate --mpi` under mpirun: rank 0 partitions into a directory under
// --temp-dir (which every rank must see), all ranks take tasks from a shared
// counter as they free up, rank 0 stitches. Exit code as the CLI's. In a pare
// built without MPI it says so and fails.
int run_mpi_decimate(const pipeline::DecimateJob& job, const std::string& report_path);

}  // namespace pare::cli
