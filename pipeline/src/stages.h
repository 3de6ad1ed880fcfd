// The job's stages, shared by the in-process job (run_decimate) and the
// separate steps (partition, decimate-chunk, stitch), so both run the same
// code and give the same bytes. Internal to pipeline.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pare/io/draco_io.h"
#include "pare/io/mesh_stream.h"
#include "pare/partition/chunks.h"
#include "pare/partition/store.h"
#include "pare/pipeline/job.h"

namespace pare::pipeline {

double since(std::chrono::steady_clock::time_point t0);
// CPU seconds this process has used so far (user + system, all threads).
double process_cpu_seconds();

// Times one stage: wall and CPU from construction to stop().
struct StageClock {
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double cpu0 = process_cpu_seconds();
  StageTime stop() const { return {since(t0), process_cpu_seconds() - cpu0}; }
};

// Triangles per chunk for a mesh of about `triangles` (0: one chunk).
std::uint64_t chunk_size(const DecimateJob& job, std::uint64_t triangles);
// --temp-dir, else $TMPDIR, else /tmp.
std::string temp_dir(const DecimateJob& job);
// Triangles per wave under --memory (0: no budget, all chunks in one wave).
std::uint64_t wave_size(const DecimateJob& job, const Mesh& vertices, std::uint64_t triangles,
                        std::uint64_t chunk_tris, bool vertices_spilled);

// A volume input's isosurface, whole (for --measure and --largest).
Result<Mesh> extract_volume_mesh(const DecimateJob& job, const ProgressFn& progress, const CancelToken* cancel);
// A volume input's isosurface handed to `sink` as a mesh file's would be.
Status stream_volume(const DecimateJob& job, const io::MeshStreamSink& sink, const ProgressFn& progress,
                     const CancelToken* cancel);

// One job on its way through the stages: what it was asked, how it reports,
// and the report it fills in.
struct JobRun {
  JobRun(const DecimateJob& j, const ProgressFn& p, const CancelToken* c, const ProgressCountsFn& n);
  bool cancelled() const { return cancel && cancel->cancelled(); }

  const DecimateJob& job;
  const ProgressFn& progress;
  const CancelToken* cancel;
  const ProgressCountsFn& counts;
  JobReport report;
  Bounds input_bounds;  // a Draco output's grid spans them (write_options)
  std::chrono::steady_clock::time_point t_start, t_decimate;
  double cpu_start = process_cpu_seconds();
};

// The read stage's result: the vertices in memory, each chunk's triangles in
// `store` (spilled to disk when `spill`), and the vertices two or more chunks
// share.
struct Partitioned {
  Mesh vertices;  // positions and attributes, no triangles
  partition::ChunkTree tree;
  std::uint64_t chunk_triangles = 0;  // 0: one chunk
  std::unique_ptr<partition::TriangleStore> store;
  std::vector<std::uint8_t> locked;
  std::uint64_t triangles = 0;
  io::ReadInfo read_info;
  double seconds = 0;
};

Result<Partitioned> read_and_partition(const DecimateJob& job, bool spill, const ProgressFn& progress,
                                       const CancelToken* cancel);
// What the first pass aims at: the target plus the seams' share of the surplus.
std::uint64_t first_pass_target(std::uint64_t target, std::uint64_t triangles, const Partitioned& p);
// The first pass's wave size: --wave-triangles, else from --memory.
std::uint64_t first_pass_waves(const DecimateJob& job, const Partitioned& p);
// Whether the first pass spills the input's vertices with its triangles
// (partition::spill_vertices): under --memory, when there are chunks.
bool spills_vertices(const DecimateJob& job, const Partitioned& p);
// Whether the first pass hands its removed vertices to the seam pass (target
// mode, several chunks, and under --memory only while they take at most an
// eighth of it: 16 bytes per removed vertex).
bool first_pass_attaches(const DecimateJob& job, std::uint64_t input_vertices, std::uint32_t chunks,
                         const engine::Parameters& params);

// The first pass's result, stitched: the seam pass's input.
struct FirstPass {
  Mesh mesh;
  std::vector<float> error;  // per vertex, mm
  partition::ChunkPassStats stats;
  std::uint32_t chunks = 1;           // of the first pass
  std::uint64_t chunk_triangles = 0;  // the chunk size used (0: one chunk)
  partition::ChunkTree tree;          // the first pass's plan, which the seam pass's cuts avoid
  // The vertices the first pass removed, under its output's triangles (see
  // first_pass_attaches), for the seam pass to measure against.
  partition::Attachments attached;
};

// The first pass's plan over the input's vertices for a chunk size (as the
// read stage makes it), the same for any thread count.
partition::ChunkTree first_pass_tree(const Mesh& vertices, std::uint64_t chunk_triangles, int threads = 1);
// Triangles per seam-pass chunk (0: one chunk).
std::uint64_t seam_chunk_size(const FirstPass& first);

// A chunked Draco output written while the seam pass runs (empty: the mesh is
// written whole by write_output).
using StreamOutput = std::optional<io::DracoStreamWriter>;

// The stages after the first pass, each one function.
Status seam_pass(JobRun& run, FirstPass& first, StreamOutput& stream);
Status write_output(JobRun& run, const Mesh& mesh, StreamOutput& stream);
Status measure_output(JobRun& run, const Mesh& mesh);
// The report's last fields (times, peak memory).
JobReport finish_report(JobRun& run);

}  // namespace pare::pipeline
