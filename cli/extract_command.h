// `pare extract IN --iso V -o OUT [--largest] [--smooth SIGMA_MM]`: the
// isosurface of a CT/MRI volume (NIfTI-1, NRRD) as a mesh file in mm.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "pare/core/mesh.h"
#include "pare/core/progress.h"
#include "pare/core/status.h"
#include "pare/extract/extract.h"
#include "pare/io/volume_io.h"

namespace CLI {
class App;
}

namespace pare::cli {

// Reads a volume and extracts its isosurface; shared by `extract` and `demo`.
struct ExtractedSurface {
  Mesh mesh;
  extract::ExtractStats stats;
  io::VolumeReadInfo read_info;
  std::array<std::uint64_t, 3> dims{};
  std::array<double, 3> spacing{};  // mm
  double seconds_read = 0, seconds_extract = 0;
};
Result<ExtractedSurface> read_and_extract(const std::string& path, const extract::ExtractOptions& options,
                                          const ProgressFn& progress = {}, const io::DicomReadOptions& dicom = {});

// `--iso` as given: a number (the volume's scaled units) into `iso`, or a named
// CT value (pare/extract/iso_names.h) into `name`; false with `error` for neither.
bool parse_iso_arg(const std::string& text, double& iso, std::string& name, std::string& error);

// Logs what a DICOM read found beside the series (other series, skipped files).
void log_dicom_read(const std::string& path, const io::VolumeReadInfo& info);

// Registers the `extract` subcommand on `app` at construction; after
// app.parse(), run() executes it when parsed() says it was chosen.
// Exit codes of run(): 0 success, 1 the volume could not be read or the mesh written.
class ExtractCommand {
 public:
  explicit ExtractCommand(CLI::App& app);
  ~ExtractCommand();
  ExtractCommand(const ExtractCommand&) = delete;
  ExtractCommand& operator=(const ExtractCommand&) = delete;

  bool parsed() const;
  int run() const;

 private:
  struct Args;
  std::unique_ptr<Args> args_;
};

}  // namespace pare::cli
