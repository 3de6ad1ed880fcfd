// The read stage: the input streamed into its chunks, planned from the
// vertices before the first triangle arrives.
#include <algorithm>
#include <optional>
#include <thread>

#include "stages.h"

namespace pare::pipeline {

using partition::Partitioner;

Result<Partitioned> read_and_partition(const DecimateJob& job, bool spill, const ProgressFn& progress,
                                       const CancelToken* cancel) {
  // Read, plan and partition in one go: the vertices arrive first and decide
  // the chunks; the triangles then stream into them (spilled to disk under a
  // memory budget), so the whole input is never in memory at once.
  Partitioned p;
  if (progress) progress("read", 0);
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<Partitioner> partitioner;
  io::MeshStreamSink sink;
  sink.vertices = [&](Mesh& v) -> Status {
    p.vertices = std::move(v);
    // note: the plan is made before the triangles are read, so it counts
    // them as a closed surface has them: two per vertex.
    const std::uint64_t estimate = 2 * std::uint64_t(p.vertices.vertex_count());
    p.chunk_triangles = chunk_size(job, estimate);
    const int threads = job.threads > 0 ? job.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    p.tree = first_pass_tree(p.vertices, estimate <= p.chunk_triangles ? 0 : p.chunk_triangles, threads);
    if (p.tree.chunk_count <= 1) p.chunk_triangles = 0;
    if (spill && p.tree.chunk_count > 1) {
      PARE_ASSIGN_OR_RETURN(p.store, partition::disk_store(p.tree.chunk_count, temp_dir(job)));
    } else {
      p.store = partition::memory_store(p.tree.chunk_count);
    }
    partitioner.emplace(p.tree, p.vertices.positions, *p.store, threads);
    return Status::ok();
  };
  sink.triangles = [&](std::span<const VertexIndex> t) -> Status {
    if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");
    return partitioner->add(t);
  };
  if (progress) sink.progress = [&](double f) { progress("read", f); };
  if (io::is_volume_path(job.input)) {
    PARE_RETURN_IF_ERROR(stream_volume(job, sink, progress, cancel));
  } else {
    PARE_RETURN_IF_ERROR(io::stream_mesh(job.input, sink, &p.read_info));
  }
  PARE_RETURN_IF_ERROR(partitioner->finish());
  PARE_RETURN_IF_ERROR(p.store->seal());
  p.locked = partitioner->take_shared();
  p.triangles = partitioner->triangles();
  p.seconds = since(t0);
  return p;
}

partition::ChunkTree first_pass_tree(const Mesh& vertices, std::uint64_t chunk_triangles, int threads) {
  return partition::plan_tree(vertices.positions, chunk_triangles / 2, false, threads);
}

// Pass 1 aims above the target by the seams' share of the surplus (the
// locked fraction of the vertices), which only the second pass can remove.
std::uint64_t first_pass_target(std::uint64_t target, std::uint64_t triangles, const Partitioned& p) {
  if (target == 0 || p.tree.chunk_count <= 1 || triangles <= target) return target;
  std::uint64_t n_locked = 0;
  for (std::uint8_t l : p.locked) n_locked += l;
  const std::uint64_t excess = triangles - target;
  const double free_share = 1.0 - double(n_locked) / double(std::max<std::size_t>(1, p.vertices.vertex_count()));
  return triangles - std::uint64_t(double(excess) * free_share);
}

// note: without the points the seam pass can only carry each vertex's error
// bound, which overstates the error along the first pass's seams: on a scalp
// at 8.5:1 in 8 chunks, 3.2% more mean distance than one chunk.
bool first_pass_attaches(const DecimateJob& job, std::uint64_t input_vertices, std::uint32_t chunks,
                         const engine::Parameters& params) {
  if (params.target_triangles == 0 || chunks <= 1) return false;
  constexpr std::uint64_t kBytesPerPoint = 16;
  return job.memory_bytes == 0 || kBytesPerPoint * input_vertices <= job.memory_bytes / 8;
}

bool spills_vertices(const DecimateJob& job, const Partitioned& p) {
  return job.memory_bytes > 0 && p.tree.chunk_count > 1;
}

// note: the cluster steps keep their vertices in memory but plan their waves
// as the spilling pipeline does, so both give the same bytes.
std::uint64_t first_pass_waves(const DecimateJob& job, const Partitioned& p) {
  if (job.wave_triangles >= 0) return std::uint64_t(job.wave_triangles);
  return wave_size(job, p.vertices, p.triangles, p.chunk_triangles, spills_vertices(job, p));
}

}  // namespace pare::pipeline
