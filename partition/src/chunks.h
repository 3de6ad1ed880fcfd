// Spatial chunks: plan them, decimate them in parallel with their shared
// vertices locked, and stitch the results back into one mesh by global vertex
// id. See docs/pipeline.md for the scheme and why a second, shifted pass
// removes the seams the first one leaves.
#pragma once

#include <cstdint>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/core/progress.h"
#include "pare/engine/decimate.h"

namespace pare::partition {

// Distinct index types where they could be mixed up.
using ChunkId = std::uint32_t;

struct ChunkPlan {
  std::vector<ChunkId> triangle_chunk;  // per triangle
  std::uint32_t chunk_count = 0;
};

// Balanced k-d split of the triangles by centroid until no chunk holds more
// than `max_triangles`. Cuts go across the longest axis of the node's
// centroid box at the median (ties by triangle index); with `shifted` at the
// tercile, so the second pass's cuts fall away from the first pass's.
// max_triangles == 0 means one chunk.
ChunkPlan plan_chunks(const Mesh& mesh, std::uint64_t max_triangles, bool shifted);

struct ChunkPassStats {
  std::uint32_t chunks = 0;
  std::uint64_t locked_vertices = 0;
  std::uint64_t triangles_in = 0, triangles_out = 0;
  double max_final_threshold = 0;
  bool target_met = true;
  engine::Stats engine;  // summed over chunks (sweeps left empty)
};

struct ChunkPass {
  // Whole-mesh target; 0 = fixed-threshold mode, where each chunk runs the
  // paper's sweeps on its own. With a target, all chunks climb one threshold
  // schedule in step (engine::Stepper) until the whole mesh meets it.
  std::uint64_t target_triangles = 0;
  int threads = 1;
};

// Decimates every chunk of `plan` (in parallel, at most `threads` at once) and
// stitches the results in place: `mesh` and `error` (per vertex, mm) become
// the output's. Vertices used by two or more chunks are locked; `locked_out`
// (optional) receives, per output vertex, whether it was. The result is the
// same for any thread count: chunks are independent and assembled in chunk
// order.
ChunkPassStats decimate_chunks(Mesh& mesh, std::vector<float>& error, const ChunkPlan& plan,
                               const engine::Parameters& params, double diagonal, const ChunkPass& pass,
                               const ProgressFn& progress, const CancelToken* cancel,
                               std::vector<std::uint8_t>* locked_out = nullptr);

// Adds one run's engine statistics to another's (counts summed, thresholds
// and peaks the larger, target met only if both met it).
void add_stats(engine::Stats& into, const engine::Stats& s);

// Per vertex, 1 where triangles of two or more chunks meet.
std::vector<std::uint8_t> shared_vertices(const Mesh& mesh, const ChunkPlan& plan);

}  // namespace pare::partition
