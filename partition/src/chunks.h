// Spatial chunks: plan them, decimate them in parallel with their shared
// vertices locked, and stitch the results back into one mesh by global vertex
// id. See docs/pipeline.md for the scheme and why a second, shifted pass
// removes the seams the first one leaves.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <span>

#include "pare/core/mesh.h"
#include "pare/core/progress.h"
#include "pare/engine/decimate.h"
#include "store.h"

namespace pare::partition {

// A balanced k-d split of space, made from the vertices alone so that it can
// be planned before the first triangle is read: each node is cut across the
// longest side of its vertices' box at their median (ties by vertex index),
// with `shifted` at the tercile so that a second plan's cuts fall away from
// the first's, until no leaf holds more than `max_vertices`. A triangle
// belongs to the leaf that holds its centroid; a closed surface has about two
// triangles per vertex, so a leaf of V vertices holds about 2V triangles.
// Leaves (chunks) are numbered depth first, left before right.
struct ChunkTree {
  struct Node {
    float cut = 0;
    std::int32_t axis = -1;  // -1: a leaf
    std::uint32_t left = 0, right = 0;
    ChunkId chunk = 0;
  };
  std::vector<Node> nodes;  // nodes[0] is the root
  std::uint32_t chunk_count = 1;

  ChunkId locate(const float centroid[3]) const {
    std::uint32_t n = 0;
    while (nodes[n].axis >= 0) n = centroid[nodes[n].axis] < nodes[n].cut ? nodes[n].left : nodes[n].right;
    return nodes[n].chunk;
  }
};

// max_vertices == 0 means one chunk.
ChunkTree plan_tree(std::span<const float> positions, std::uint64_t max_vertices, bool shifted);

// The chunk of the triangle with corners a, b, c.
ChunkId chunk_of(const ChunkTree& tree, std::span<const float> positions, const VertexIndex* corners);

struct ChunkPlan {
  std::vector<ChunkId> triangle_chunk;  // per triangle
  std::uint32_t chunk_count = 0;
};

// An in-memory mesh cut by plan_tree into chunks of about `max_triangles`
// (max_vertices = max_triangles / 2). max_triangles == 0 means one chunk; a
// mesh without triangles has no chunks.
ChunkPlan plan_chunks(const Mesh& mesh, std::uint64_t max_triangles, bool shifted);

// Sorts streamed triangles into the chunks of `tree`, appending them to
// `store`, and notes every vertex used by triangles of two or more chunks.
class Partitioner {
 public:
  Partitioner(const ChunkTree& tree, std::span<const float> positions, TriangleStore& store);
  Status add(std::span<const VertexIndex> triangles);
  std::uint64_t triangles() const { return triangles_; }
  // Per vertex, 1 where two or more chunks meet; call after the last add().
  std::vector<std::uint8_t> take_shared();

 private:
  const ChunkTree& tree_;
  std::span<const float> positions_;
  TriangleStore& store_;
  std::vector<ChunkId> owner_;
  std::vector<std::uint8_t> shared_;
  std::vector<std::vector<VertexIndex>> batch_;
  std::uint64_t triangles_ = 0;
};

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
  // Target mode: chunks climb the schedule together in waves of at most this
  // many input triangles (whole chunks, in chunk order), each wave aiming at
  // its proportional share of the target; 0 = all chunks in one wave. Bounds
  // the engines alive at once when memory is limited.
  std::uint64_t wave_triangles = 0;
  // Told the chunks finished and the triangles the pass holds now, after
  // every chunk (fixed mode) or threshold level (target mode).
  std::function<void(std::uint64_t chunks_done, std::uint64_t triangles_now)> on_counts;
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

// The same over chunks held in `store`: `vertices` holds the positions and
// attributes (its triangles are ignored) and becomes the stitched output;
// `locked` marks the vertices two or more chunks share. A chunk's triangles
// are loaded when its turn comes and dropped from the store after.
Result<ChunkPassStats> decimate_stored(Mesh& vertices, std::vector<float>& error, TriangleStore& store,
                                       const std::vector<std::uint8_t>& locked, const engine::Parameters& params,
                                       double diagonal, const ChunkPass& pass, const ProgressFn& progress,
                                       const CancelToken* cancel, std::vector<std::uint8_t>* locked_out = nullptr);

// Adds one run's engine statistics to another's (counts summed, thresholds
// and peaks the larger, target met only if both met it).
void add_stats(engine::Stats& into, const engine::Stats& s);

// Per vertex, 1 where triangles of two or more chunks meet.
std::vector<std::uint8_t> shared_vertices(const Mesh& mesh, const ChunkPlan& plan);

}  // namespace pare::partition
