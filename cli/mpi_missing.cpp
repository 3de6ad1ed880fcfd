// `pare decimate --mpi` in a pare built without MPI (no libopenmpi-dev).
#include <spdlog/spdlog.h>

#include "steps_command.h"

namespace pare::cli {

int run_mpi_decimate(const pipeline::DecimateJob&, const std::string&) {
  spdlog::error("--mpi: this pare was built without MPI (install libopenmpi-dev and rebuild)");
  return 2;
}

}  // namespace pare::cli
