// `pare info VOLUME`: what a volume reader made of a file or a DICOM folder.
#pragma once

#include <string>

namespace pare::cli {

// Prints grid, spacing, world placement, value range and units; for DICOM the
// series read, the others and what was skipped. 0, or 1 when it cannot be read.
int run_volume_info(const std::string& path, bool json, const std::string& series_uid);

}  // namespace pare::cli
