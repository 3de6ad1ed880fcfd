// The pipeline's stages, shared by the in-process job (run_decimate) and the
// separate steps (partition, decimate-chunk, stitch), so both run the same
// code and give the same bytes.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "chunks.h"
#include "pare/io/mesh_stream.h"
#include "pare/partition/pipeline.h"
#include "store.h"

namespace pare::partition {

double since(std::chrono::steady_clock::time_point t0);

// Triangles per chunk for a mesh of about `triangles` (0: one chunk).
std::uint64_t chunk_size(const DecimateJob& job, std::uint64_t triangles);
// --temp-dir, else $TMPDIR, else /tmp.
std::string temp_dir(const DecimateJob& job);
// Triangles per wave under --memory (0: no budget, all chunks in one wave).
std::uint64_t wave_size(const DecimateJob& job, const Mesh& vertices, std::uint64_t triangles,
                        std::uint64_t chunk_tris);
PassReport pass_report(const ChunkPassStats& s);

// The input read and cut into chunks: the vertices in memory, each chunk's
// triangles in `store` (spilled to disk when `spill`), and the vertices two or
// more chunks share.
struct Partitioned {
  Mesh vertices;  // positions and attributes, no triangles
  ChunkTree tree;
  std::uint64_t chunk_triangles = 0;  // 0: one chunk
  std::unique_ptr<TriangleStore> store;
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

// A volume input's isosurface, whole (for --measure and --largest).
Result<Mesh> extract_volume_mesh(const DecimateJob& job, const ProgressFn& progress, const CancelToken* cancel);
// A volume input's isosurface handed to `sink` as a mesh file's would be.
Status stream_volume(const DecimateJob& job, const io::MeshStreamSink& sink, const ProgressFn& progress,
                     const CancelToken* cancel);

void start_report(JobReport& r, const DecimateJob& job);

// After the first pass: the seam pass, the output file, the measurement, and
// the report's remaining fields.
Status finish_job(JobReport& r, const DecimateJob& job, Mesh& mesh, std::vector<float>& error,
                  const ChunkPassStats& first, std::uint32_t chunks1, std::uint64_t chunk_tris,
                  std::chrono::steady_clock::time_point t_decimate, std::chrono::steady_clock::time_point t_start,
                  const ProgressFn& progress, const CancelToken* cancel, const ProgressCountsFn& counts);

}  // namespace pare::partition
