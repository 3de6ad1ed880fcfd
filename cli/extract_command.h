// `pare extract IN --iso V -o OUT [--largest] [--smooth SIGMA_MM]`: the
// isosurface of a CT/MRI volume (NIfTI-1, NRRD) as a mesh file in mm.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include "command.h"

#include "pare/core/mesh.h"
#include "pare/core/progress.h"
#include "pare/core/status.h"
#include "pare/extract/extract.h"
#include "pare/io/volume_io.h"

namespace pare::cli {

// Registers the `extract` subcommand on `app` at construction; after
// app.parse(), run() executes it when parsed() says it was chosen.
// Exit codes of run(): 0 success, 1 the volume could not be read or the mesh written.
struct ExtractArgs;
extern template class Command<ExtractArgs>;
using ExtractCommand = Command<ExtractArgs>;

}  // namespace pare::cli
