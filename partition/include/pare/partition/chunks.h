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
#include "pare/partition/store.h"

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

// max_vertices == 0 means one chunk. The same tree for any thread count.
ChunkTree plan_tree(std::span<const float> positions, std::uint64_t max_vertices, bool shifted, int threads = 1);

// The chunk of the triangle with corners a, b, c.
ChunkId chunk_of(const ChunkTree& tree, std::span<const float> positions, const VertexIndex* corners);

// The seam pass's tree over the first pass's output: every node is cut across
// the longest side of its vertices' box, at the position farthest from the
// `first` plan's cut planes parallel to it that cross the box (halfway
// between two of them where the split stays within 1:3 of the vertices,
// ties to the median), so the first pass's seams run through the middle of
// the new chunks and the two sets of cuts meet only crosswise
// (docs/pipeline.md). max_vertices == 0 means one chunk.
ChunkTree plan_seam_tree(std::span<const float> positions, std::uint64_t max_vertices, const ChunkTree& first,
                         int threads = 1);

struct ChunkPlan {
  std::vector<ChunkId> triangle_chunk;  // per triangle
  std::uint32_t chunk_count = 0;
};

// An in-memory mesh cut by plan_tree into chunks of about `max_triangles`
// (max_vertices = max_triangles / 2). max_triangles == 0 means one chunk; a
// mesh without triangles has no chunks.
ChunkPlan plan_chunks(const Mesh& mesh, std::uint64_t max_triangles, bool shifted);

// The same cut by plan_seam_tree (max_vertices = max_triangles / 2).
ChunkPlan plan_seam_chunks(const Mesh& mesh, std::uint64_t max_triangles, const ChunkTree& first, int threads = 1);

// Sorts streamed triangles into the chunks of `tree`, appending them to
// `store`, and notes every vertex used by triangles of two or more chunks.
// With threads > 1 a block is sorted on another thread while the caller
// parses the next (one block in flight, its triangles copied), and the
// triangles' chunks are found in parallel; the store sees the same appends
// in the same order for any thread count.
class Partitioner {
 public:
  Partitioner(const ChunkTree& tree, std::span<const float> positions, TriangleStore& store, int threads = 1);
  ~Partitioner();
  // An error is the first block's that failed (perhaps an earlier one's).
  Status add(std::span<const VertexIndex> triangles);
  // Waits for the block in flight; call after the last add().
  Status finish();
  std::uint64_t triangles() const { return triangles_; }
  // Per vertex, 1 where two or more chunks meet; call after finish().
  std::vector<std::uint8_t> take_shared();

 private:
  Status sort_block(std::span<const VertexIndex> triangles);

  const ChunkTree& tree_;
  std::span<const float> positions_;
  TriangleStore& store_;
  int threads_;
  std::vector<ChunkId> owner_;
  std::vector<std::uint8_t> shared_;
  std::vector<std::uint64_t> start_;
  std::vector<ChunkId> block_chunk_;
  std::uint64_t triangles_ = 0;
  struct Async;
  std::unique_ptr<Async> async_;
};

struct ChunkPassStats {
  std::uint32_t chunks = 0;
  std::uint64_t locked_vertices = 0;
  std::uint64_t triangles_in = 0, triangles_out = 0;
  double max_final_threshold = 0;
  bool target_met = true;
  // Summed over chunks. Its sweeps are the pass's: in target mode one a
  // threshold level, over all chunks; in fixed mode the chunks' n-th sweeps
  // added up. initial_classes leave out the chunk-cut vertices (locked), which
  // a chunk sees as its boundary.
  engine::Stats engine;
};

struct ChunkResult;

// The original vertices a target-mode pass removed, each under the output
// triangle nearest to it: what a later pass needs to measure its error
// against the original surface rather than carry a bound (Klein et al.).
// About 16 bytes per removed vertex.
struct Attachments {
  std::vector<float> positions;         // 3 per point
  std::vector<std::uint32_t> triangle;  // per point: its triangle in the pass's output
  std::size_t bytes() const { return positions.capacity() * 4 + triangle.capacity() * 4; }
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
  // Told each run of consecutive chunks whose triangles are final, in chunk
  // order and never two calls at once, while later chunks are still being
  // decimated: the output can be written as it is made. The results are in
  // the pass's input ids and stay valid until the pass returns. An error
  // stops the pass and is its result.
  std::function<Status(std::span<const ChunkResult>)> on_final;
  // Target mode. attached_out (decimate_stored) receives the vertices this
  // pass removed, under the stitched output's triangles. attached_in
  // (decimate_chunks) gives the points an earlier pass attached to `mesh`'s
  // triangles: each chunk measures its removals against them, and the
  // carried errors are not used. Points given in are not passed out again.
  Attachments* attached_out = nullptr;
  const Attachments* attached_in = nullptr;
};

// Decimates every chunk of `plan` (in parallel, at most `threads` at once) and
// stitches the results in place: `mesh` and `error` (per vertex, mm) become
// the output's. Vertices used by two or more chunks are locked; `locked_out`
// (optional) receives, per output vertex, whether it was. The result is the
// same for any thread count: chunks are independent and assembled in chunk
// order. Fails only when pass.on_final does.
Result<ChunkPassStats> decimate_chunks(Mesh& mesh, std::vector<float>& error, const ChunkPlan& plan,
                                       const engine::Parameters& params, double diagonal, const ChunkPass& pass,
                                       const ProgressFn& progress, const CancelToken* cancel,
                                       std::vector<std::uint8_t>* locked_out = nullptr);

// One chunk ready for the engine, in chunk-local vertex ids: `global` holds
// the sorted global ids of its vertices.
struct ChunkInput {
  std::vector<VertexIndex> global;
  std::vector<float> pos, carried;
  std::vector<std::uint8_t> lock;
  std::vector<VertexIndex> tris;
  // With an earlier pass's points: they follow the global.size() vertices
  // in pos and lock (no triangle uses them), and attached holds, per local
  // vertex, the chunk triangle a point is attached to (kInvalidVertex for a
  // vertex).
  std::vector<std::uint32_t> attached;
  bool report_attached = false;  // fill ChunkResult::removed
  // Loaded from a store that holds the pass's vertices (spill_vertices): the
  // global.size() vertices' attribute bytes, and the results then carry
  // their vertices' positions and attributes for the stitch.
  bool carries_vertices = false;
  std::vector<std::byte> attributes;
  engine::Input input() const;   // views into this
};

// What a chunk kept, in global ids.
struct ChunkResult {
  ChunkId chunk = 0;
  std::vector<VertexIndex> kept;       // sorted global ids of the vertices kept
  std::vector<float> error;            // per kept vertex, its error bound (mm)
  std::vector<VertexIndex> triangles;  // 3 global ids each
  // With ChunkInput::report_attached: the global ids of the vertices the
  // chunk removed, and for each the index of its triangle in `triangles`.
  std::vector<VertexIndex> removed;
  std::vector<std::uint32_t> removed_triangle;
  // With ChunkInput::carries_vertices: per kept vertex its position (3) and
  // attribute bytes, and per removed vertex its position.
  std::vector<float> positions;
  std::vector<std::byte> attributes;
  std::vector<float> removed_positions;
  engine::Stats stats;
};

// Puts every chunk's vertices into `store` (put_vertices), a few chunks at
// once, then frees `vertices`' positions and attribute data (the attributes'
// descriptions stay): a pass over the store holds no per-vertex positions
// in memory, only the locks. Afterwards vertices.vertex_count() is 0 and
// store.spilled_vertices() the count it had. Call after store.seal().
Status spill_vertices(TriangleStore& store, Mesh& vertices, int threads);

// Chunk c's triangles from `store` with the positions, locks and carried
// errors (`error` may be empty: none) of their vertices; the positions come
// from the store when it holds them (spill_vertices), else from `vertices`.
// With `points`, also the points of `attached` that lie under the chunk's
// triangles, as pairs (the triangle's index in the chunk, the point's index
// in `attached`); the carried errors are then zero.
Status make_chunk_input(const TriangleStore& store, ChunkId c, const Mesh& vertices,
                        const std::vector<std::uint8_t>& locked, const std::vector<float>& error, ChunkInput& ci,
                        const Attachments* attached = nullptr, std::span<const std::uint32_t> points = {});

// Chunks that climb the threshold schedule together, and the triangles they
// must come down to (0: fixed-threshold mode, each chunk on its own).
struct Wave {
  std::vector<ChunkId> chunks;
  std::uint64_t triangles = 0;  // input triangles of its chunks
  std::uint64_t target = 0;
};

// Consecutive chunks whose triangles fit `wave_triangles` (0: all in one
// wave), each wave's target its share of `target` in proportion to its
// triangles. Fixed mode (target 0), or nothing to remove: one wave per chunk.
std::vector<Wave> plan_waves(const TriangleStore& store, std::uint64_t target, std::uint64_t wave_triangles);

// After a threshold level (mm): the wave's live triangles, and its chunks
// done, those down to their share of the wave's target (in proportion to
// their input; live triangles only fall, so the count only grows).
using LevelFn = std::function<void(double level, std::uint64_t live, std::uint32_t chunks_done)>;

// While a level runs: the wave's live triangles, at most every 0.2 s, from
// whichever thread is decimating.
using LiveFn = std::function<void(std::uint64_t live)>;

// Decimates one wave's chunks (inputs[i] is chunk wave.chunks[i]), at most
// `threads` at once; `on_level` hears each threshold level, `on_live` the
// progress within one. The result depends on the wave alone, never on threads.
std::vector<ChunkResult> decimate_wave(std::vector<ChunkInput>& inputs, const Wave& wave,
                                       const engine::Parameters& params, double diagonal, int threads,
                                       const LevelFn& on_level, const CancelToken* cancel, const LiveFn& on_live = {});

// Joins chunk results by global id into `mesh` (whose positions and
// attributes are the pass's input vertices) and `error`, adding their
// statistics to `st`. Results may come in any order of chunks but must be
// given in chunk order for the same output bytes.
// With `attached_out`, the results' removed vertices go there, under the
// stitched triangles. With `spilled_vertices` (the pass's input vertex
// count, its vertices spilled: spill_vertices), `mesh` holds no positions and
// is built from the results' own.
void stitch(Mesh& mesh, std::vector<float>& error, std::vector<ChunkResult>& results,
            const std::vector<std::uint8_t>& locked, ChunkPassStats& st, std::vector<std::uint8_t>* locked_out,
            Attachments* attached_out = nullptr, std::uint64_t spilled_vertices = 0);

// The same over chunks held in `store`: `vertices` holds the positions and
// attributes (its triangles are ignored; with the vertices in the store, only
// the attributes' descriptions) and becomes the stitched output;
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
