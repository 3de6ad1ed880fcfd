// The decimation job from file to file, in named stages: read (and cut into
// chunks), first pass, seam pass, write, measure. The CLI, the cluster steps
// (steps.h) and the daemon all run it. The same path serves a 10k-triangle
// test mesh and a scan too large for memory (chunked; see docs/pipeline.md).
// The options that build a DecimateJob are one table: options.h.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pare/core/progress.h"
#include "pare/core/status.h"
#include "pare/engine/decimate.h"
#include "pare/extract/extract.h"
#include "pare/io/mesh_io.h"
#include "pare/io/volume_io.h"

namespace pare::pipeline {

struct DecimateJob {
  std::string input;
  std::string output;
  engine::ParameterSpec spec;
  io::WriteOptions write;
  int threads = 0;                    // 0 = all cores
  std::uint64_t memory_bytes = 0;     // 0 = no limit given
  std::int64_t chunk_triangles = -1;  // -1 = from the input's size and memory; 0 = one chunk
  // Target mode: chunks that climb the threshold schedule together, at most
  // this many input triangles' worth (whole chunks). -1 = what --memory
  // allows (all chunks without a budget); the separate steps default to one
  // chunk per wave, the unit of work they hand out.
  std::int64_t wave_triangles = -1;
  bool measure = false;  // compare output against input (Hausdorff, normals)
  // Under a memory budget, chunks are spilled to a directory made here
  // (removed at the end, whatever happens); empty: $TMPDIR, else /tmp.
  std::string temp_dir;
  // A volume input (.nii, .nii.gz, .nrrd, .nhdr) is turned into its
  // isosurface at `iso` first (required for volumes), optionally smoothed
  // (Gaussian, mm) and reduced to its largest connected component.
  std::optional<double> iso;
  std::string iso_name;      // instead of iso: a named CT value (pare/extract/iso_names.h), HU volumes only
  std::string dicom_series;  // a DICOM folder's SeriesInstanceUID (empty: the series with most slices)
  double smooth_sigma_mm = 0;
  bool largest_component = false;
};

struct Measurement {
  double hausdorff = 0, mean_distance = 0, rms_distance = 0;  // symmetric, mm
  double hausdorff_percent_of_diagonal = 0;
  double normal_deviation_mean_deg = 0, normal_deviation_p95_deg = 0;
  // A Draco output (.drc, .pdrc, .glb) is measured as written: decoded from
  // the file, so its quantization is in the numbers.
  bool decoded = false;
  int quantization_bits = 0;              // decoded: the position bits written
  double quantization_error_mm = 0;       // decoded: the largest a position moved, sqrt(3)/2 of a step
  std::uint64_t measured_triangles = 0;   // the measured output's (a decoded Draco file's) triangles
  std::uint64_t zero_area_triangles = 0;  // of those (quantization can collapse triangles)
  std::uint64_t zero_area_before_encoding = 0;  // decoded: the same count in the mesh that was encoded
  std::string json;  // the full comparison, as `pare compare --json` prints it
};

// One pass over the chunks: the first with its chunks' shared vertices
// locked, the second (when there was more than one chunk) over chunks cut
// elsewhere to take the first pass's seams down.
struct PassReport {
  std::uint32_t chunks = 0;
  std::uint64_t locked_vertices = 0;
  std::uint64_t triangles_in = 0, triangles_out = 0;
  double final_threshold = 0;  // mm, the highest any chunk reached
  // The seam pass: original vertices the first pass handed on, which its
  // removals measure against (0: it carried error bounds instead).
  std::uint64_t points_in = 0;
};

// One stage's wall seconds and the CPU seconds the process spent in it (all
// threads; cpu_seconds / seconds is the cores it kept busy).
struct StageTime {
  double seconds = 0, cpu_seconds = 0;
};

struct JobReport {
  std::string input, output;
  std::uint64_t input_triangles = 0, output_triangles = 0;
  std::uint64_t input_vertices = 0, output_vertices = 0;
  double ratio = 0;
  double seconds = 0, seconds_read = 0, seconds_decimate = 0, seconds_write = 0;
  StageTime time_read, time_first_pass, time_seam_pass, time_write, time_measure;
  double cpu_seconds = 0;  // the process's CPU over the whole job
  std::uint64_t peak_rss_bytes = 0;
  std::uint64_t temp_disk_bytes = 0;  // the spill file at its largest (0: nothing spilled)
  int threads = 1;
  std::uint64_t chunks = 1;           // chunks of the first pass
  std::uint64_t chunk_triangles = 0;  // the chunk size used (0: one chunk)
  std::vector<PassReport> passes;
  engine::Parameters parameters;
  double diagonal = 0;
  engine::Stats stats;
  io::ReadInfo read_info;
  bool measured = false;
  Measurement measurement;
};

// Runs the job. Progress reports stages "read", "decimate", "write", "measure";
// `counts` (optional) the chunks and triangles of each decimation pass as
// they go. Cancellation is checked between blocks of input, chunks and
// threshold levels; a cancelled job returns ErrorCode::Cancelled, writes
// nothing and removes its spill files.
Result<JobReport> run_decimate(const DecimateJob& job, const ProgressFn& progress = {},
                               const CancelToken* cancel = nullptr, const ProgressCountsFn& counts = {});

std::string report_to_json(const JobReport& r);

// A volume read and its isosurface extracted, whole: `pare extract`, `pare
// demo`, and a volume job's --largest and --measure all take this one path.
struct ExtractedSurface {
  Mesh mesh;
  extract::ExtractStats stats;
  io::VolumeReadInfo read_info;
  std::array<std::uint64_t, 3> dims{};
  std::array<double, 3> spacing{};  // mm
  double seconds_read = 0, seconds_extract = 0;
};
// `dicom` chooses among a DICOM folder's series; read_info says what was read.
Result<ExtractedSurface> extract_volume(const std::string& path, const extract::ExtractOptions& options,
                                        const ProgressFn& progress = {}, const CancelToken* cancel = nullptr,
                                        const io::DicomReadOptions& dicom = {});

// Peak resident set size of this process so far (VmHWM), in bytes.
std::uint64_t peak_rss_bytes();

}  // namespace pare::pipeline
