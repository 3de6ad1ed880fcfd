#include "pare/partition/chunks.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <thread>

#include "pare/core/kd_split.h"
#include "pare/core/release.h"

namespace pare::partition {
namespace {

// Runs f(i) for i in [0, n), at most `threads` at once in `arena`; with one
// thread, in order on the caller's (the serial switch every parallel stage has).
template <typename F>
void for_each_index(tbb::task_arena& arena, int threads, std::size_t n, F&& f) {
  if (threads <= 1) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) f(i);
    });
  });
}

std::uint32_t set_cut(ChunkTree& tree, std::uint32_t id, int axis, float cut, std::uint32_t left, std::uint32_t right) {
  ChunkTree::Node& n = tree.nodes[id];
  n.axis = axis;
  n.cut = cut;
  n.left = left;
  n.right = right;
  return id;
}

// A tree over `positions` made by build(tree, order) (order: every vertex
// id, for the builder to reorder), or one chunk when max_vertices is 0 or
// every vertex fits one.
template <typename Build>
ChunkTree plan_with(std::span<const float> positions, std::uint64_t max_vertices, Build&& build) {
  ChunkTree tree;
  const std::size_t nv = positions.size() / 3;
  if (max_vertices == 0 || nv <= max_vertices) {
    tree.nodes.emplace_back();
    return tree;
  }
  tree.chunk_count = 0;
  std::vector<VertexIndex> order(nv);
  for (std::size_t v = 0; v < nv; ++v) order[v] = VertexIndex(v);
  build(tree, order);
  return tree;
}

// A mesh's triangles sorted into the chunks of a tree made for them.
template <typename Plan>
ChunkPlan plan_mesh(const Mesh& mesh, std::uint64_t max_triangles, Plan&& plan_tree_for) {
  const std::size_t nt = mesh.triangle_count();
  ChunkPlan plan;
  plan.triangle_chunk.assign(nt, 0);
  if (nt == 0) return plan;
  const std::uint64_t max_vertices =
      max_triangles == 0 || nt <= max_triangles ? 0 : std::max<std::uint64_t>(1, max_triangles / 2);
  const ChunkTree tree = plan_tree_for(max_vertices);
  plan.chunk_count = tree.chunk_count;
  for (std::size_t t = 0; t < nt; ++t) plan.triangle_chunk[t] = chunk_of(tree, mesh.positions, &mesh.triangles[3 * t]);
  return plan;
}

std::uint32_t build_tree(ChunkTree& tree, std::span<const float> pos, std::vector<VertexIndex>& order,
                         std::size_t begin, std::size_t end, std::uint64_t max_vertices, bool shifted) {
  const auto id = std::uint32_t(tree.nodes.size());
  tree.nodes.emplace_back();
  const std::size_t count = end - begin;
  if (count <= max_vertices || count < 2) {
    tree.nodes[id].chunk = tree.chunk_count++;
    return id;
  }
  // note: the shifted plan cuts every node at its tercile, not its median:
  // below the root, a median cut of a symmetric part tends to fall where
  // the first plan's did, a tercile cut does not.
  const std::size_t at = begin + (shifted ? count / 3 : count / 2);
  const int axis = kd_split_longest_axis(order, begin, end, at, pos);
  const float cut = pos[3 * std::size_t(order[at]) + std::size_t(axis)];
  const std::uint32_t left = build_tree(tree, pos, order, begin, at, max_vertices, shifted);
  const std::uint32_t right = build_tree(tree, pos, order, at, end, max_vertices, shifted);
  return set_cut(tree, id, axis, cut, left, right);
}

// A first plan's cut: the plane `axis` = `at`, within the box of the node it
// cut (so a seam of the first pass lies on it).
struct Box {
  float lo[3], hi[3];
};
struct Seam {
  int axis;
  float at;
  Box box;
};

void collect_seams(const ChunkTree& t, std::uint32_t n, const Box& box, std::vector<Seam>& out) {
  const ChunkTree::Node& node = t.nodes[n];
  if (node.axis < 0) return;
  const auto a = std::size_t(node.axis);
  out.push_back({node.axis, node.cut, box});
  Box left = box, right = box;
  left.hi[a] = node.cut;
  right.lo[a] = node.cut;
  collect_seams(t, node.left, left, out);
  collect_seams(t, node.right, right, out);
}

// A node with fewer vertices than this is not worth a thread of its own.
constexpr std::size_t kParallelVertices = std::size_t{1} << 16;

// Runs here() on this thread and there() on a new one, and returns when both
// have; an exception from either is rethrown after the join.
// note: a std::thread, not a oneTBB task, for the plans: a join is a
// happens-before edge the thread sanitizer sees, oneTBB's hand-overs are not
// (Debian's libtbb is not instrumented), and with tasks every later read of
// the tree was a race for it to check: a pipeline test went from 15 s to
// over 600 under it.
template <typename Here, typename There>
void run_both(Here&& here, There&& there) {
  std::exception_ptr failed;
  std::thread other([&] {
    try {
      there();
    } catch (...) {
      failed = std::current_exception();
    }
  });
  try {
    here();
  } catch (...) {
    other.join();
    throw;
  }
  other.join();
  if (failed) std::rethrow_exception(failed);
}

// note: a cut at most 1:3 keeps the tree (and so the chunk count) close to
// balanced while leaving room to dodge the first plan's planes.
constexpr double kSeamCutLow = 0.25, kSeamCutHigh = 0.75;

// The seam plan's cut of order[begin, end): its axis and coordinate, with
// the node's vertices partitioned about it and `rank` where the right half
// starts; false when no cut splits them (all on one coordinate).
struct SeamCut {
  int axis = 0;
  float at = 0;
  std::size_t rank = 0;
};
bool seam_cut(std::span<const float> pos, std::vector<VertexIndex>& order, std::size_t begin, std::size_t end,
              const std::vector<Seam>& seams, SeamCut& out) {
  const std::size_t count = end - begin;
  Box b;
  for (int k = 0; k < 3; ++k) b.lo[k] = b.hi[k] = pos[3 * std::size_t(order[begin]) + std::size_t(k)];
  for (std::size_t i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      const float x = pos[3 * std::size_t(order[i]) + std::size_t(k)];
      b.lo[k] = std::min(b.lo[k], x);
      b.hi[k] = std::max(b.hi[k], x);
    }
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (b.hi[k] - b.lo[k] > b.hi[axis] - b.lo[axis]) axis = k;
  const auto a = std::size_t(axis);
  // The first plan's planes parallel to this cut that cross this node's box.
  std::vector<float> walls;
  for (const Seam& s : seams) {
    if (s.axis != axis || !(s.at > b.lo[a] && s.at < b.hi[a])) continue;
    bool overlaps = true;
    for (std::size_t k = 0; k < 3; ++k)
      if (k != a) overlaps = overlaps && s.box.lo[k] < b.hi[k] && s.box.hi[k] > b.lo[k];
    if (overlaps) walls.push_back(s.at);
  }
  std::sort(walls.begin(), walls.end());
  std::vector<float> xs(count);
  for (std::size_t i = 0; i < count; ++i) xs[i] = pos[3 * std::size_t(order[begin + i]) + a];
  std::sort(xs.begin(), xs.end());
  // Candidates: halfway between neighbouring planes (the half-cell offset),
  // and the vertex quantiles from 25% to 75% in steps of 2.5%. The one
  // farthest from every parallel plane wins, ties to the one nearest the
  // median; among cuts that split the vertices at most 1:3.
  std::vector<float> cand;
  for (std::size_t i = 0; i + 1 < walls.size(); ++i) cand.push_back(0.5f * (walls[i] + walls[i + 1]));
  if (!walls.empty()) {
    cand.push_back(0.5f * (b.lo[a] + walls.front()));
    cand.push_back(0.5f * (walls.back() + b.hi[a]));
  }
  for (int q = 10; q <= 30; ++q) cand.push_back(xs[std::min(count - 1, count * std::size_t(q) / 40)]);
  double best_dist = -1, best_off = 0;
  float best = 0;
  std::size_t best_rank = 0;
  for (float x : cand) {
    const auto rank = std::size_t(std::lower_bound(xs.begin(), xs.end(), x) - xs.begin());
    if (rank == 0 || rank >= count || double(rank) < kSeamCutLow * double(count) ||
        double(rank) > kSeamCutHigh * double(count))
      continue;
    double dist = std::numeric_limits<double>::infinity();
    for (float w : walls) dist = std::min(dist, double(std::abs(x - w)));
    const double off = std::abs(double(rank) - 0.5 * double(count));
    if (dist > best_dist || (dist == best_dist && (off < best_off || (off == best_off && x < best)))) {
      best_dist = dist;
      best_off = off;
      best = x;
      best_rank = rank;
    }
  }
  if (best_dist < 0) return false;
  release(xs);
  std::partition(order.begin() + std::ptrdiff_t(begin), order.begin() + std::ptrdiff_t(end),
                 [&](VertexIndex v) { return pos[3 * std::size_t(v) + a] < best; });
  out = SeamCut{axis, best, begin + best_rank};
  return true;
}

std::uint32_t build_seam_tree(ChunkTree& tree, std::span<const float> pos, std::vector<VertexIndex>& order,
                              std::size_t begin, std::size_t end, std::uint64_t max_vertices,
                              const std::vector<Seam>& seams) {
  const auto id = std::uint32_t(tree.nodes.size());
  tree.nodes.emplace_back();
  SeamCut c;
  if (end - begin <= max_vertices || end - begin < 2 || !seam_cut(pos, order, begin, end, seams, c)) {
    tree.nodes[id].chunk = tree.chunk_count++;
    return id;
  }
  const std::uint32_t left = build_seam_tree(tree, pos, order, begin, c.rank, max_vertices, seams);
  const std::uint32_t right = build_seam_tree(tree, pos, order, c.rank, end, max_vertices, seams);
  return set_cut(tree, id, c.axis, c.at, left, right);
}

// Appends `sub` (a subtree with its root at 0 and its chunks from 0) to
// `into`, after what is there: its nodes and chunks numbered on from those.
void append_subtree(ChunkTree& into, const ChunkTree& sub) {
  const auto offset = std::uint32_t(into.nodes.size());
  for (ChunkTree::Node n : sub.nodes) {
    if (n.axis >= 0) {
      n.left += offset;
      n.right += offset;
    } else {
      n.chunk += into.chunk_count;
    }
    into.nodes.push_back(n);
  }
  into.chunk_count += sub.chunk_count;
}

// build_seam_tree's tree over order[begin, end) with a node's halves planned
// at once for `splits` levels, each half a tree of its own appended in the
// order one recursion numbers them. Its cuts depend on the positions, so a
// half's size is known only once it is planned.
// note: the seam plan of an 8.2M-triangle scalp took 0.16 s on one core,
// between the two passes.
ChunkTree seam_tree_parallel(std::span<const float> pos, std::vector<VertexIndex>& order, std::size_t begin,
                             std::size_t end, std::uint64_t max_vertices, const std::vector<Seam>& seams, int splits) {
  ChunkTree tree;
  tree.chunk_count = 0;
  const std::size_t count = end - begin;
  SeamCut c;
  if (splits <= 0 || count < kParallelVertices || count <= max_vertices ||
      !seam_cut(pos, order, begin, end, seams, c)) {
    build_seam_tree(tree, pos, order, begin, end, max_vertices, seams);
    return tree;
  }
  ChunkTree left, right;
  run_both([&] { left = seam_tree_parallel(pos, order, begin, c.rank, max_vertices, seams, splits - 1); },
           [&] { right = seam_tree_parallel(pos, order, c.rank, end, max_vertices, seams, splits - 1); });
  tree.nodes.emplace_back();
  append_subtree(tree, left);
  set_cut(tree, 0, c.axis, c.at, 1, std::uint32_t(tree.nodes.size()));
  append_subtree(tree, right);
  return tree;
}

// The nodes and leaves of build_tree's subtree over `count` vertices: where
// it cuts depends on the counts alone, not on the positions.
std::pair<std::uint32_t, std::uint32_t> tree_size(std::size_t count, std::uint64_t max_vertices, bool shifted) {
  if (count <= max_vertices || count < 2) return {1, 1};
  const std::size_t left = shifted ? count / 3 : count / 2;
  const auto [nl, cl] = tree_size(left, max_vertices, shifted);
  const auto [nr, cr] = tree_size(count - left, max_vertices, shifted);
  return {1 + nl + nr, cl + cr};
}

// build_tree's tree with a node's two halves built at once for `splits`
// levels: node `id` and its subtree's chunks from `chunk` on get the numbers
// build_tree gives them (depth first, left before right), so the plan is the
// same bytes.
// note: planning an 8.2M-triangle scalp's 64 chunks was 0.24 s of its 0.58 s
// read, on one core while the other waited.
void build_tree_parallel(ChunkTree& tree, std::span<const float> pos, std::vector<VertexIndex>& order, std::uint32_t id,
                         ChunkId chunk, std::size_t begin, std::size_t end, std::uint64_t max_vertices, bool shifted,
                         int splits) {
  const std::size_t count = end - begin;
  if (count <= max_vertices || count < 2) {
    tree.nodes[id].chunk = chunk;
    return;
  }
  const std::size_t at = begin + (shifted ? count / 3 : count / 2);
  const int axis = kd_split_longest_axis(order, begin, end, at, pos);
  const float cut = pos[3 * std::size_t(order[at]) + std::size_t(axis)];
  const std::pair<std::uint32_t, std::uint32_t> left_size = tree_size(at - begin, max_vertices, shifted);
  const std::uint32_t left_nodes = left_size.first, left_chunks = left_size.second;
  set_cut(tree, id, axis, cut, id + 1, id + 1 + left_nodes);
  auto left = [&] {
    build_tree_parallel(tree, pos, order, id + 1, chunk, begin, at, max_vertices, shifted, splits - 1);
  };
  auto right = [&] {
    build_tree_parallel(tree, pos, order, id + 1 + left_nodes, chunk + left_chunks, at, end, max_vertices, shifted,
                        splits - 1);
  };
  if (splits > 0 && count >= kParallelVertices) {
    run_both(left, right);
  } else {
    left();
    right();
  }
}

}  // namespace

ChunkTree plan_tree(std::span<const float> positions, std::uint64_t max_vertices, bool shifted, int threads) {
  return plan_with(positions, max_vertices, [&](ChunkTree& tree, std::vector<VertexIndex>& order) {
    if (threads <= 1) {
      build_tree(tree, positions, order, 0, order.size(), max_vertices, shifted);
      return;
    }
    const std::pair<std::uint32_t, std::uint32_t> size = tree_size(order.size(), max_vertices, shifted);
    tree.nodes.resize(size.first);
    tree.chunk_count = size.second;
    // Levels of splitting that keep `threads` threads busy.
    const int splits = std::bit_width(unsigned(threads - 1));
    build_tree_parallel(tree, positions, order, 0, 0, 0, order.size(), max_vertices, shifted, splits);
  });
}

ChunkId chunk_of(const ChunkTree& tree, std::span<const float> positions, const VertexIndex* corners) {
  if (tree.chunk_count <= 1) return 0;
  float c[3];
  for (int k = 0; k < 3; ++k) {
    float s = 0;
    for (int j = 0; j < 3; ++j) s += positions[3 * std::size_t(corners[j]) + std::size_t(k)];
    c[k] = s / 3.0f;
  }
  return tree.locate(c);
}

ChunkPlan plan_chunks(const Mesh& mesh, std::uint64_t max_triangles, bool shifted) {
  return plan_mesh(mesh, max_triangles, [&](std::uint64_t max_vertices) {
    return plan_tree(mesh.positions, max_vertices, shifted);
  });
}

ChunkTree plan_seam_tree(std::span<const float> positions, std::uint64_t max_vertices, const ChunkTree& first,
                         int threads) {
  return plan_with(positions, max_vertices, [&](ChunkTree& tree, std::vector<VertexIndex>& order) {
    std::vector<Seam> seams;
    constexpr float kInf = std::numeric_limits<float>::infinity();
    if (!first.nodes.empty()) collect_seams(first, 0, Box{{-kInf, -kInf, -kInf}, {kInf, kInf, kInf}}, seams);
    if (threads <= 1) {
      build_seam_tree(tree, positions, order, 0, order.size(), max_vertices, seams);
      return;
    }
    tree = seam_tree_parallel(positions, order, 0, order.size(), max_vertices, seams,
                              std::bit_width(unsigned(threads - 1)));
  });
}

ChunkPlan plan_seam_chunks(const Mesh& mesh, std::uint64_t max_triangles, const ChunkTree& first, int threads) {
  return plan_mesh(mesh, max_triangles, [&](std::uint64_t max_vertices) {
    return plan_seam_tree(mesh.positions, max_vertices, first, threads);
  });
}

// The block in flight: its own copy of the triangles, sorted by a task in
// an arena of the job's threads while the caller parses the next block.
struct Partitioner::Async {
  explicit Async(int threads) : arena(threads) {}
  tbb::task_arena arena;
  tbb::task_group group;
  std::vector<VertexIndex> block;
  Status status = Status::ok();
  bool running = false;
  void wait() {
    if (!running) return;
    arena.execute([&] { group.wait(); });
    running = false;
  }
};

Partitioner::Partitioner(const ChunkTree& tree, std::span<const float> positions, TriangleStore& store,
                         int threads)
    : tree_(tree), positions_(positions), store_(store), threads_(std::max(1, threads)) {
  constexpr ChunkId kNone = 0xFFFFFFFFu;
  owner_.assign(positions.size() / 3, kNone);
  shared_.assign(positions.size() / 3, 0);
  if (threads_ > 1) async_ = std::make_unique<Async>(threads_);
}

Partitioner::~Partitioner() {
  if (async_) async_->wait();
}

Status Partitioner::add(std::span<const VertexIndex> tris) {
  if (!async_) return sort_block(tris);
  async_->wait();
  PARE_RETURN_IF_ERROR(async_->status);
  async_->block.assign(tris.begin(), tris.end());
  async_->running = true;
  async_->arena.execute([&] {
    async_->group.run([this] { async_->status = sort_block(async_->block); });
  });
  return Status::ok();
}

Status Partitioner::finish() {
  if (!async_) return Status::ok();
  async_->wait();
  return async_->status;
}

Status Partitioner::sort_block(std::span<const VertexIndex> tris) {
  constexpr ChunkId kNone = 0xFFFFFFFFu;
  const std::size_t nt = tris.size() / 3;
  block_chunk_.resize(nt);
  auto locate = [&](std::size_t t0, std::size_t t1) {
    for (std::size_t t = t0; t < t1; ++t) block_chunk_[t] = chunk_of(tree_, positions_, &tris[3 * t]);
  };
  if (threads_ > 1 && tree_.chunk_count > 1)
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 16384),
                      [&](const tbb::blocked_range<std::size_t>& r) { locate(r.begin(), r.end()); });
  else
    locate(0, nt);
  // note: the block counting-sorted by chunk into one block-sized buffer,
  // which the store takes as it is (SortedBlock), not a vector per chunk:
  // those kept the capacity of the largest share a block ever gave them,
  // some 500 MB over 256 chunks of a 33M-triangle input.
  const std::size_t nc = tree_.chunk_count;
  start_.assign(nc + 1, 0);
  for (std::size_t t = 0; t < nt; ++t) ++start_[block_chunk_[t] + 1];
  for (std::size_t c = 0; c < nc; ++c) start_[c + 1] += start_[c];
  auto block = std::make_shared<SortedBlock>();
  block->ids.resize(3 * nt);
  VertexIndex* sorted = block->ids.data();
  for (std::size_t i = 0; i + 2 < tris.size(); i += 3) {
    const ChunkId c = block_chunk_[i / 3];
    for (int j = 0; j < 3; ++j) {
      const VertexIndex v = tris[i + std::size_t(j)];
      if (owner_[v] == kNone)
        owner_[v] = c;
      else if (owner_[v] != c)
        shared_[v] = 1;
    }
    std::copy_n(&tris[i], 3, &sorted[3 * std::size_t(start_[c]++)]);
  }
  triangles_ += tris.size() / 3;
  block->end.assign(start_.begin(), start_.begin() + std::ptrdiff_t(nc));  // start_[c] is now chunk c's end
  return store_.append(std::move(block));
}

std::vector<std::uint8_t> Partitioner::take_shared() {
  release(owner_);
  release(start_);
  release(block_chunk_);
  return std::move(shared_);
}

std::vector<std::uint8_t> shared_vertices(const Mesh& mesh, const ChunkPlan& plan) {
  const std::size_t nv = mesh.vertex_count();
  constexpr ChunkId kNone = 0xFFFFFFFFu;
  std::vector<ChunkId> owner(nv, kNone);
  std::vector<std::uint8_t> shared(nv, 0);
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const ChunkId c = plan.triangle_chunk[t];
    for (int j = 0; j < 3; ++j) {
      const VertexIndex v = mesh.triangles[3 * t + j];
      if (owner[v] == kNone)
        owner[v] = c;
      else if (owner[v] != c)
        shared[v] = 1;
    }
  }
  return shared;
}

void add_stats(engine::Stats& into, const engine::Stats& s) {
  for (std::size_t k = 0; k < into.initial_classes.size(); ++k) into.initial_classes[k] += s.initial_classes[k];
  into.rejected_normal += s.rejected_normal;
  into.rejected_distance += s.rejected_distance;
  into.rejected_triangulation += s.rejected_triangulation;
  into.rejected_topology += s.rejected_topology;
  into.kept.locked += s.kept.locked;
  into.kept.classification += s.kept.classification;
  into.kept.normal += s.kept.normal;
  into.kept.distance += s.kept.distance;
  into.kept.triangulation += s.kept.triangulation;
  into.kept.topology += s.kept.topology;
  into.seconds_build += s.seconds_build;
  into.seconds_classify += s.seconds_classify;
  into.seconds_decimate += s.seconds_decimate;
  into.seconds_compact += s.seconds_compact;
  into.seconds_flip += s.seconds_flip;
  into.flips += s.flips;
  into.target_met = into.target_met && s.target_met;
  into.final_threshold = std::max(into.final_threshold, s.final_threshold);
  into.max_accumulated_error = std::max(into.max_accumulated_error, s.max_accumulated_error);
  into.peak_engine_bytes = std::max(into.peak_engine_bytes, s.peak_engine_bytes);
}

namespace {

// A set of vertex ids as bits over the range they span, with the count of
// ids below each word: an id's rank among them (its index in the ascending
// list) in two reads.
// note: a chunk's triangles were sorted to find their distinct vertices and
// each corner's local index was a binary search: 5.6% of the CPU of an 8.2M
// scalp's run at 8.5:1 on 2 threads, more than the read.
class IdSet {
 public:
  // The ids of `ids` (any order, repeats allowed).
  void build(std::span<const VertexIndex> ids) {
    if (ids.empty()) return reset(0, 0);
    const auto [lo, hi] = std::minmax_element(ids.begin(), ids.end());
    reset(*lo, *hi);
    for (VertexIndex g : ids) bits_[(g - lo_) >> 6] |= std::uint64_t{1} << ((g - lo_) & 63);
    count();
  }
  // The ids, ascending.
  std::vector<VertexIndex> list() const {
    std::vector<VertexIndex> out;
    out.reserve(before_.back());
    for (std::size_t w = 0; w < bits_.size(); ++w)
      for (std::uint64_t b = bits_[w]; b != 0; b &= b - 1)
        out.push_back(lo_ + VertexIndex(64 * w) + VertexIndex(std::countr_zero(b)));
    return out;
  }
  // How many ids lie below g: for a member, its index in list() (for any id,
  // what std::lower_bound on list() returns).
  VertexIndex rank(VertexIndex g) const {
    if (g < lo_) return 0;
    const std::size_t d = g - lo_, w = d >> 6;
    if (w >= bits_.size()) return before_.back();
    return before_[w] + VertexIndex(std::popcount(bits_[w] & ((std::uint64_t{1} << (d & 63)) - 1)));
  }

 private:
  void reset(VertexIndex lo, VertexIndex hi) {
    lo_ = lo;
    bits_.assign(hi >= lo ? (std::size_t(hi - lo) >> 6) + 1 : 0, 0);
  }
  void count() {
    before_.assign(bits_.size() + 1, 0);
    for (std::size_t w = 0; w < bits_.size(); ++w) before_[w + 1] = before_[w] + VertexIndex(std::popcount(bits_[w]));
  }
  VertexIndex lo_ = 0;
  std::vector<std::uint64_t> bits_;
  std::vector<VertexIndex> before_ = {0};
};

// The sorted, distinct vertex ids of a chunk's triangles.
std::vector<VertexIndex> used_vertices(std::span<const VertexIndex> tris) {
  IdSet ids;
  ids.build(tris);
  return ids.list();
}

}  // namespace

engine::Input ChunkInput::input() const {
  engine::Input in;
  in.positions = pos;
  in.triangles = tris;
  in.locked = lock;
  in.carried_error = carried;
  in.locks_are_seams = true;
  in.attached_to = attached;
  in.report_attached = report_attached;
  return in;
}

Status make_chunk_input(const TriangleStore& store, ChunkId c, const Mesh& vertices,
                        const std::vector<std::uint8_t>& locked, const std::vector<float>& error, ChunkInput& ci,
                        const Attachments* attached, std::span<const std::uint32_t> points) {
  std::vector<VertexIndex> tris;
  PARE_RETURN_IF_ERROR(store.load(c, tris));
  ci.carries_vertices = store.spilled_vertices() > 0;
  IdSet ids;
  if (ci.carries_vertices) {
    ChunkVertices v;
    PARE_RETURN_IF_ERROR(store.load_vertices(c, v));
    ci.global = std::move(v.ids);
    ci.pos = std::move(v.positions);
    ci.attributes = std::move(v.attributes);
    ids.build(ci.global);
  } else {
    ids.build(tris);
    ci.global = ids.list();
    ci.pos.resize(3 * ci.global.size());
    for (std::size_t l = 0; l < ci.global.size(); ++l)
      for (int k = 0; k < 3; ++k) ci.pos[3 * l + k] = vertices.positions[3 * std::size_t(ci.global[l]) + k];
  }
  const std::size_t n = ci.global.size();
  ci.lock.resize(n);
  ci.carried.resize(n);
  for (std::size_t l = 0; l < n; ++l) {
    ci.lock[l] = locked[ci.global[l]];
    ci.carried[l] = error.empty() ? 0.0f : error[ci.global[l]];
  }
  for (VertexIndex& g : tris) g = ids.rank(g);
  ci.tris = std::move(tris);
  if (attached) {
    // note: the points measure the error exactly; a carried bound on top
    // would count the same removals twice. It goes for every chunk of the
    // pass, points under its triangles or not, so one rule holds across seams.
    std::fill(ci.carried.begin(), ci.carried.end(), 0.0f);
  }
  if (attached && !points.empty()) {
    const std::size_t np = points.size() / 2;
    ci.pos.resize(3 * (n + np));
    ci.lock.resize(n + np, 0);
    ci.attached.assign(n + np, kInvalidVertex);
    for (std::size_t i = 0; i < np; ++i) {
      const std::uint32_t p = points[2 * i + 1];
      for (int k = 0; k < 3; ++k) ci.pos[3 * (n + i) + k] = attached->positions[3 * std::size_t(p) + k];
      ci.attached[n + i] = points[2 * i];
    }
  }
  return Status::ok();
}

std::vector<Wave> plan_waves(const TriangleStore& store, std::uint64_t target, std::uint64_t wave_triangles) {
  const std::size_t nc = store.chunk_count();
  std::uint64_t nt = 0;
  for (std::size_t c = 0; c < nc; ++c) nt += store.triangles(ChunkId(c));
  std::vector<Wave> waves;
  if (target == 0 || nt <= target) {
    // Chunks are independent: one wave each.
    for (std::size_t c = 0; c < nc; ++c) waves.push_back({{ChunkId(c)}, store.triangles(ChunkId(c)), 0});
    return waves;
  }
  std::uint64_t before = 0;
  for (std::size_t w0 = 0; w0 < nc;) {
    Wave w;
    std::size_t w1 = w0;
    while (w1 < nc &&
           (w1 == w0 || wave_triangles == 0 || w.triangles + store.triangles(ChunkId(w1)) <= wave_triangles)) {
      w.triangles += store.triangles(ChunkId(w1));
      w.chunks.push_back(ChunkId(w1++));
    }
    // The target up to the end of this wave, in proportion to the input so far.
    const auto upto = std::uint64_t(double(target) * double(before + w.triangles) / double(nt));
    const auto below = std::uint64_t(double(target) * double(before) / double(nt));
    w.target = upto - below;
    before += w.triangles;
    waves.push_back(std::move(w));
    w0 = w1;
  }
  return waves;
}

std::vector<ChunkResult> decimate_wave(std::vector<ChunkInput>& inputs, const Wave& wave,
                                       const engine::Parameters& params, double diagonal, int threads,
                                       const LevelFn& on_level, const CancelToken* cancel, const LiveFn& on_live) {
  const std::size_t wn = inputs.size();
  std::vector<ChunkResult> results(wn);
  auto collect = [&](std::size_t i, engine::Output&& out) {
    const ChunkInput& ci = inputs[i];
    ChunkResult& r = results[i];
    r.chunk = wave.chunks[i];
    r.stats = std::move(out.stats);
    if (wave.target > 0) r.stats.sweeps.clear();  // the wave's levels stand for them
    // note: a chunk-cut vertex has only this chunk's part of its fan, so the
    // engine classes it a boundary (or, rarely, complex) vertex; it is a
    // seam, not a class.
    std::uint64_t cut = 0;
    for (std::uint8_t l : ci.lock) cut += l;
    for (auto cls : {engine::VertexClass::Boundary, engine::VertexClass::Complex}) {
      auto& n = r.stats.initial_classes[std::size_t(cls)];
      const std::uint64_t take = std::min(n, cut);
      n -= take;
      cut -= take;
    }
    const std::size_t stride = ci.global.empty() ? 0 : ci.attributes.size() / ci.global.size();
    for (std::size_t l = 0; l < ci.global.size(); ++l)
      if (out.vertex_map[l] != kInvalidVertex) {
        r.kept.push_back(ci.global[l]);
        r.error.push_back(out.error[l]);
        if (ci.carries_vertices) {
          r.positions.insert(r.positions.end(), &ci.pos[3 * l], &ci.pos[3 * l] + 3);
          r.attributes.insert(r.attributes.end(), ci.attributes.begin() + std::ptrdiff_t(l * stride),
                              ci.attributes.begin() + std::ptrdiff_t((l + 1) * stride));
        }
      } else if (!out.attached_to.empty() && out.attached_to[l] != kInvalidVertex) {
        r.removed.push_back(ci.global[l]);
        r.removed_triangle.push_back(out.attached_to[l]);
        if (ci.carries_vertices) r.removed_positions.insert(r.removed_positions.end(), &ci.pos[3 * l], &ci.pos[3 * l] + 3);
      }
    r.triangles.reserve(out.triangles.size());
    for (VertexIndex o : out.triangles) r.triangles.push_back(r.kept[o]);
  };
  threads = std::max(1, threads);
  tbb::task_arena arena(threads);
  auto for_each = [&](const std::vector<std::uint32_t>& which, auto&& f) {
    for_each_index(arena, threads, which.size(), [&](std::size_t k) { f(std::size_t(which[k])); });
  };
  std::vector<std::uint32_t> all(wn);
  for (std::size_t i = 0; i < wn; ++i) all[i] = std::uint32_t(i);

  if (wave.target == 0) {
    for_each(all, [&](std::size_t i) {
      if (cancel && cancel->cancelled()) return;
      engine::Input in = inputs[i].input();
      in.reference_diagonal = diagonal;
      collect(i, engine::decimate(in, params));
    });
    return results;
  }
  // The wave's chunks climb one threshold schedule together, so no chunk
  // reaches errors the others never see. At each level the surplus still to
  // remove is shared out by live triangles; a chunk that fills its share
  // while it still has candidates gets another share at the same level, and
  // the level rises only when every chunk has run dry at it.
  engine::Parameters p = params;
  p.target_triangles = wave.target;
  const engine::Schedule sch = engine::target_schedule(p, diagonal);
  std::vector<std::unique_ptr<engine::Stepper>> steppers(wn);
  for_each(all, [&](std::size_t i) {
    engine::Input in = inputs[i].input();
    in.reference_diagonal = diagonal;
    steppers[i] = std::make_unique<engine::Stepper>(in, p, sch.initial);
  });
  auto live = [&] {
    std::uint64_t n = 0;
    for (const auto& st : steppers) n += st->live_triangles();
    return n;
  };
  const std::uint64_t target = wave.target;
  std::vector<std::uint64_t> share(wn);
  for (std::size_t i = 0; i < wn; ++i) {
    const std::uint64_t chunk_tris = inputs[i].tris.size() / 3;
    share[i] = std::uint64_t(double(target) * double(chunk_tris) / double(std::max<std::uint64_t>(1, wave.triangles)));
  }
  auto chunks_done = [&] {
    std::uint32_t n = 0;
    for (std::size_t i = 0; i < wn; ++i) n += steppers[i]->live_triangles() <= share[i];
    return n;
  };
  std::vector<std::uint64_t> stop(wn, 0);
  std::vector<std::uint8_t> dry(wn, 0);
  // note: one level can hold most of a pass's work (on an 8.2M scalp at
  // 8.5:1 the first level took 12 of the first pass's 14 s), so its chunks
  // report as they go: each its own count, summed by whichever thread finds
  // 0.2 s gone since the last report.
  std::vector<std::atomic<std::uint64_t>> live_now(wn);
  for (std::size_t i = 0; i < wn; ++i) live_now[i].store(steppers[i]->live_triangles(), std::memory_order_relaxed);
  using Clock = std::chrono::steady_clock;
  std::atomic<std::int64_t> last_live_report{Clock::now().time_since_epoch().count()};
  auto chunk_live = [&](std::size_t i) -> engine::Stepper::LiveFn {
    if (!on_live) return {};
    return [&, i](std::uint64_t n) {
      live_now[i].store(n, std::memory_order_relaxed);
      const std::int64_t t = Clock::now().time_since_epoch().count();
      std::int64_t last = last_live_report.load(std::memory_order_relaxed);
      const auto gap = std::chrono::duration_cast<Clock::duration>(std::chrono::milliseconds(200)).count();
      if (t - last < gap || !last_live_report.compare_exchange_strong(last, t)) return;
      std::uint64_t sum = 0;
      for (const auto& x : live_now) sum += x.load(std::memory_order_relaxed);
      on_live(sum);
    };
  };
  double level = sch.initial;
  std::uint64_t now = live();
  while (now > target && !(cancel && cancel->cancelled())) {
    std::fill(dry.begin(), dry.end(), 0);
    for (;;) {
      std::vector<std::uint32_t> wet;
      std::uint64_t wet_live = 0;
      for (std::size_t i = 0; i < wn; ++i)
        if (!dry[i]) {
          wet.push_back(std::uint32_t(i));
          wet_live += steppers[i]->live_triangles();
        }
      if (wet.empty() || now <= target || wet_live == 0) break;
      const std::uint64_t surplus = now - target;
      std::uint64_t cum = 0, given = 0;
      for (std::uint32_t i : wet) {
        const std::uint64_t lc = steppers[i]->live_triangles();
        cum += lc;
        // note: in double, exact enough and the same on every run.
        const auto upto = std::uint64_t(double(cum) / double(wet_live) * double(surplus));
        const std::uint64_t share = upto - given;
        given = upto;
        stop[i] = lc > share ? lc - share : 0;
      }
      for_each(wet, [&](std::size_t i) {
        steppers[i]->run_level(level, stop[i], cancel, chunk_live(i));
        live_now[i].store(steppers[i]->live_triangles(), std::memory_order_relaxed);
        if (steppers[i]->live_triangles() > stop[i]) dry[i] = 1;  // ran out of candidates at this level
      });
      const std::uint64_t after = live();
      const bool progress_made = after < now;
      now = after;
      if (!progress_made) break;
    }
    if (on_level) on_level(level, now, chunks_done());
    if (now <= target || level >= sch.max) break;
    double next = std::numeric_limits<double>::infinity();
    for (const auto& st : steppers) next = std::min(next, st->next_level());
    if (!(next < std::numeric_limits<double>::infinity())) break;
    level = std::min(std::max(level + sch.step, next), sch.max);
  }
  for_each(all, [&](std::size_t i) {
    engine::Output out = steppers[i]->finish();
    out.stats.target_met = now <= target;
    steppers[i].reset();
    collect(i, std::move(out));
  });
  return results;
}

namespace {

// Fixed mode: the chunks' n-th sweeps added up into the pass's n-th (a chunk
// that stopped sooner stays at its last count). Target mode leaves the
// chunks' sweeps empty: the pass's levels stand for them.
void merge_sweeps(std::vector<engine::SweepStats>& into, const std::vector<ChunkResult>& results) {
  std::size_t n = 0;
  for (const ChunkResult& r : results) n = std::max(n, r.stats.sweeps.size());
  if (n == 0) return;
  std::vector<engine::SweepStats> merged(n);
  for (const ChunkResult& r : results)
    for (std::size_t i = 0; i < n; ++i) {
      if (i < r.stats.sweeps.size()) {
        merged[i].threshold = std::max(merged[i].threshold, r.stats.sweeps[i].threshold);
        merged[i].removed += r.stats.sweeps[i].removed;
        merged[i].triangles_after += r.stats.sweeps[i].triangles_after;
      } else {
        merged[i].triangles_after += r.triangles.size() / 3;
      }
    }
  into.insert(into.end(), merged.begin(), merged.end());
}

}  // namespace

void stitch(Mesh& mesh, std::vector<float>& error, std::vector<ChunkResult>& results,
            const std::vector<std::uint8_t>& locked, ChunkPassStats& st, std::vector<std::uint8_t>* locked_out,
            Attachments* attached_out, std::uint64_t spilled_vertices) {
  // A vertex survives if the chunk(s) holding it kept it (a locked vertex is
  // kept by all of its chunks); new ids follow the old order.
  merge_sweeps(st.engine.sweeps, results);
  const bool spilled = spilled_vertices > 0;
  const std::size_t nv = spilled ? spilled_vertices : mesh.vertex_count();
  // note: the survivors as bits with a count per 64 (rank), not an id per
  // input vertex: at 136M triangles a per-vertex map alone is 270 MB.
  std::vector<std::uint64_t> bits((nv + 63) / 64, 0);
  for (const ChunkResult& r : results)
    for (VertexIndex g : r.kept) bits[g >> 6] |= std::uint64_t{1} << (g & 63);
  std::vector<VertexIndex> before(bits.size() + 1, 0);
  for (std::size_t w = 0; w < bits.size(); ++w) before[w + 1] = before[w] + VertexIndex(std::popcount(bits[w]));
  const std::size_t next = before.back();
  auto rank = [&](VertexIndex g) {
    return before[g >> 6] + VertexIndex(std::popcount(bits[g >> 6] & ((std::uint64_t{1} << (g & 63)) - 1)));
  };
  std::vector<std::size_t> attribute_offset;
  std::size_t stride = 0;
  for (const VertexAttribute& a : mesh.attributes) {
    attribute_offset.push_back(stride);
    stride += a.stride();
  }
  std::vector<float> err(next, 0.0f);
  std::vector<float> positions;
  if (spilled) {
    positions.resize(3 * next);
    for (VertexAttribute& a : mesh.attributes) a.data.assign(next * a.stride(), std::byte{0});
  }
  for (ChunkResult& r : results) {
    for (std::size_t i = 0; i < r.kept.size(); ++i) {
      const VertexIndex to = rank(r.kept[i]);
      err[to] = std::max(err[to], r.error[i]);
      if (!spilled) continue;
      std::copy_n(&r.positions[3 * i], 3, &positions[3 * std::size_t(to)]);
      for (std::size_t k = 0; k < mesh.attributes.size(); ++k) {
        VertexAttribute& a = mesh.attributes[k];
        std::copy_n(&r.attributes[i * stride + attribute_offset[k]], a.stride(), &a.data[to * a.stride()]);
      }
    }
    add_stats(st.engine, r.stats);
    st.target_met = st.target_met && r.stats.target_met;
    st.max_final_threshold = std::max(st.max_final_threshold, r.stats.final_threshold);
    release(r.kept);
    release(r.error);
    release(r.positions);
    release(r.attributes);
  }
  std::vector<VertexIndex> tris;
  std::size_t total = 0;
  for (const ChunkResult& r : results) total += r.triangles.size();
  tris.reserve(total);
  if (attached_out) {
    std::size_t points = 0;
    for (const ChunkResult& r : results) points += r.removed.size();
    attached_out->positions.clear();
    attached_out->triangle.clear();
    attached_out->positions.reserve(3 * points);
    attached_out->triangle.reserve(points);
  }
  for (ChunkResult& r : results) {
    if (attached_out) {
      const auto first = std::uint32_t(tris.size() / 3);
      for (std::size_t i = 0; i < r.removed.size(); ++i) {
        const float* q = spilled ? &r.removed_positions[3 * i] : &mesh.positions[3 * std::size_t(r.removed[i])];
        attached_out->positions.insert(attached_out->positions.end(), q, q + 3);
        attached_out->triangle.push_back(first + r.removed_triangle[i]);
      }
    }
    release(r.removed);
    release(r.removed_triangle);
    release(r.removed_positions);
    for (VertexIndex g : r.triangles) tris.push_back(rank(g));
    release(r.triangles);
  }
  auto is_kept = [&](std::size_t v) { return (bits[v >> 6] >> (v & 63)) & 1; };
  if (locked_out) {
    locked_out->assign(next, 0);
    for (std::size_t v = 0; v < nv; ++v)
      if (is_kept(v)) (*locked_out)[rank(VertexIndex(v))] = locked[v];
  }
  if (!spilled) {
    // In place: a survivor's new id is never above its old one.
    for (std::size_t v = 0; v < nv; ++v) {
      if (!is_kept(v)) continue;
      const std::size_t to = rank(VertexIndex(v));
      for (int k = 0; k < 3; ++k) mesh.positions[3 * to + k] = mesh.positions[3 * v + k];
      for (VertexAttribute& a : mesh.attributes)
        std::memmove(a.data.data() + to * a.stride(), a.data.data() + v * a.stride(), a.stride());
    }
    // note: shrink, not just resize: a first pass keeps a sixth of the
    // input's vertices, and the rest would stay allocated through the seam pass.
    mesh.positions.resize(3 * next);
    mesh.positions.shrink_to_fit();
    for (VertexAttribute& a : mesh.attributes) {
      a.data.resize(next * a.stride());
      a.data.shrink_to_fit();
    }
  } else {
    mesh.positions = std::move(positions);
  }
  mesh.triangles = std::move(tris);
  error = std::move(err);
  st.triangles_out = mesh.triangle_count();
}

Status spill_vertices(TriangleStore& store, Mesh& vertices, int threads) {
  const std::uint32_t nc = store.chunk_count();
  std::size_t stride = 0;
  for (const VertexAttribute& a : vertices.attributes) stride += a.stride();
  std::vector<Status> status(nc, Status::ok());
  tbb::task_arena arena(std::max(1, threads));
  for_each_index(arena, std::max(1, threads), nc, [&](std::size_t c) {
    std::vector<VertexIndex> tris;
    status[c] = store.load(ChunkId(c), tris);
    if (!status[c]) return;
    ChunkVertices v;
    v.ids = used_vertices(tris);
    v.positions.resize(3 * v.ids.size());
    v.attributes.resize(stride * v.ids.size());
    std::byte* to = v.attributes.data();
    for (std::size_t l = 0; l < v.ids.size(); ++l) {
      const std::size_t g = v.ids[l];
      std::copy_n(&vertices.positions[3 * g], 3, &v.positions[3 * l]);
      for (const VertexAttribute& a : vertices.attributes) {
        std::copy_n(a.data.data() + g * a.stride(), a.stride(), to);
        to += a.stride();
      }
    }
    status[c] = store.put_vertices(ChunkId(c), v);
  });
  for (const Status& s : status) PARE_RETURN_IF_ERROR(s);
  store.set_spilled_vertices(vertices.vertex_count());
  release(vertices.positions);
  for (VertexAttribute& a : vertices.attributes) release(a.data);
  return Status::ok();
}

namespace {

Result<ChunkPassStats> decimate_stored_with(Mesh& mesh, std::vector<float>& error, TriangleStore& store,
                                            const std::vector<std::uint8_t>& locked,
                                            const engine::Parameters& params, double diagonal,
                                            const ChunkPass& pass, const ProgressFn& progress,
                                            const CancelToken* cancel, std::vector<std::uint8_t>* locked_out,
                                            const std::vector<std::vector<std::uint32_t>>* points) {
  ChunkPassStats st;
  const std::size_t nc = store.chunk_count();
  st.chunks = std::uint32_t(nc);
  std::uint64_t nt = 0;
  for (std::size_t c = 0; c < nc; ++c) nt += store.triangles(ChunkId(c));
  st.triangles_in = nt;
  const std::uint64_t spilled = store.spilled_vertices();
  // note: no error yet (the first pass) stays empty, which make_chunk_input
  // reads as zero: 4 bytes per input vertex not held.
  if (error.size() != (spilled > 0 ? spilled : mesh.vertex_count())) error.clear();
  for (std::uint8_t l : locked) st.locked_vertices += l;

  std::mutex mutex;  // guards the callbacks
  std::uint64_t chunks_done = 0, removed = 0;
  auto report = [&](std::uint64_t triangles_now) {
    std::lock_guard<std::mutex> lock(mutex);
    const std::uint64_t surplus =
        pass.target_triangles > 0 && nt > pass.target_triangles ? nt - pass.target_triangles : 0;
    // note: the counts first, so that a progress line drawn now shows them.
    if (pass.on_counts) pass.on_counts(chunks_done, triangles_now);
    if (progress)
      progress("decimate", surplus > 0 ? std::min(1.0, double(nt - triangles_now) / double(surplus))
                                       : double(chunks_done) / double(std::max<std::size_t>(1, nc)));
  };

  std::vector<ChunkResult> results;
  results.reserve(nc);
  // Streaming out (pass.on_final): one emitter at a time hands over the run
  // of finished chunks that follows the last one emitted, so the calls come
  // in chunk order whichever worker finishes first.
  std::mutex emit_mutex;
  std::vector<std::uint8_t> finished;
  std::size_t emitted = 0;
  bool emitting = false;
  Status emit_status = Status::ok();  // the first on_final error
  auto emit_ready = [&] {
    std::unique_lock<std::mutex> lock(emit_mutex);
    if (emitting) return;  // the active emitter will see this chunk too
    emitting = true;
    while (emit_status.is_ok()) {
      std::size_t end = emitted;
      while (end < finished.size() && finished[end]) ++end;
      if (end == emitted) break;
      lock.unlock();
      Status s = pass.on_final(std::span<const ChunkResult>(results.data() + emitted, end - emitted));
      lock.lock();
      if (!s.is_ok()) emit_status = s;
      emitted = end;
    }
    emitting = false;
  };
  auto load = [&](ChunkId c, ChunkInput& ci) {
    ci.report_attached = pass.attached_out != nullptr && pass.target_triangles > 0;
    return points ? make_chunk_input(store, c, mesh, locked, error, ci, pass.attached_in, (*points)[c])
                  : make_chunk_input(store, c, mesh, locked, error, ci);
  };
  const int threads = std::max(1, pass.threads);
  tbb::task_arena arena(threads);
  if (pass.target_triangles == 0 || nt <= pass.target_triangles) {
    // Independent chunks: each loaded, decimated and dropped on its own, at
    // most `threads` at once.
    results.resize(nc);
    if (pass.on_final) finished.assign(nc, 0);
    Status load_status = Status::ok();  // the first chunk that could not be loaded
    auto one = [&](std::size_t c) {
      if (cancel && cancel->cancelled()) return;
      if (pass.on_final) {
        std::lock_guard<std::mutex> lock(emit_mutex);
        if (!emit_status.is_ok()) return;
      }
      std::vector<ChunkInput> in(1);
      Status s = load(ChunkId(c), in[0]);
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (!s.is_ok() && load_status.is_ok()) load_status = s;
        if (!load_status.is_ok()) return;
      }
      store.drop(ChunkId(c));
      const Wave w{{ChunkId(c)}, 0, 0};
      if (pass.target_triangles > 0) {
        // Nothing to remove: the chunk as it is.
        ChunkResult& r = results[c];
        r.chunk = ChunkId(c);
        r.kept = in[0].global;
        r.error = in[0].carried;
        if (in[0].carries_vertices) {
          r.positions.assign(in[0].pos.begin(), in[0].pos.begin() + std::ptrdiff_t(3 * r.kept.size()));
          r.attributes = in[0].attributes;
        }
        for (VertexIndex t : in[0].tris) r.triangles.push_back(r.kept[t]);
      } else {
        results[c] = std::move(decimate_wave(in, w, params, diagonal, 1, {}, cancel)[0]);
      }
      std::uint64_t now;
      {
        std::lock_guard<std::mutex> lock(mutex);
        ++chunks_done;
        removed += in[0].tris.size() / 3 - results[c].triangles.size() / 3;
        now = nt - removed;
      }
      report(now);
      if (pass.on_final) {
        {
          std::lock_guard<std::mutex> lock(emit_mutex);
          finished[c] = 1;
        }
        emit_ready();
      }
    };
    for_each_index(arena, threads, nc, one);
    PARE_RETURN_IF_ERROR(load_status);
    if (pass.on_final && !(cancel && cancel->cancelled())) {
      // A chunk that finished while another emitted is still waiting.
      emit_ready();
      PARE_RETURN_IF_ERROR(emit_status);
    }
  } else {
    for (const Wave& w : plan_waves(store, pass.target_triangles, pass.wave_triangles)) {
      if (cancel && cancel->cancelled()) break;
      std::vector<ChunkInput> inputs(w.chunks.size());
      std::vector<Status> loaded(w.chunks.size());
      arena.execute([&] {
        tbb::parallel_for(std::size_t(0), w.chunks.size(), [&](std::size_t i) {
          loaded[i] = load(w.chunks[i], inputs[i]);
        });
      });
      for (const Status& s : loaded)
        if (!s) return s;
      for (ChunkId c : w.chunks) store.drop(c);
      const std::uint64_t base = removed, done_before = chunks_done;
      std::uint64_t before_level = nt - base;
      auto on_level = [&](double level, std::uint64_t wave_now, std::uint32_t done) {
        const std::uint64_t now = nt - base - (w.triangles - wave_now);
        st.engine.sweeps.push_back({level, before_level - now, now});
        before_level = now;
        {
          std::lock_guard<std::mutex> lock(mutex);
          chunks_done = done_before + done;
        }
        report(now);
      };
      auto on_live = [&](std::uint64_t wave_now) { report(nt - base - (w.triangles - wave_now)); };
      std::vector<ChunkResult> r = decimate_wave(inputs, w, params, diagonal, threads, on_level, cancel, on_live);
      release(inputs);
      std::uint64_t out = 0;
      for (const ChunkResult& x : r) out += x.triangles.size() / 3;
      removed += w.triangles - out;
      chunks_done = done_before + w.chunks.size();
      report(nt - removed);
      for (ChunkResult& x : r) results.push_back(std::move(x));
      if (pass.on_final && !(cancel && cancel->cancelled())) {
        finished.resize(results.size(), 1);
        emit_ready();
        PARE_RETURN_IF_ERROR(emit_status);
      }
    }
  }
  if (cancel && cancel->cancelled()) return st;
  stitch(mesh, error, results, locked, st, locked_out, pass.attached_out, spilled);
  return st;
}

}  // namespace

Result<ChunkPassStats> decimate_stored(Mesh& mesh, std::vector<float>& error, TriangleStore& store,
                                       const std::vector<std::uint8_t>& locked, const engine::Parameters& params,
                                       double diagonal, const ChunkPass& pass, const ProgressFn& progress,
                                       const CancelToken* cancel, std::vector<std::uint8_t>* locked_out) {
  return decimate_stored_with(mesh, error, store, locked, params, diagonal, pass, progress, cancel, locked_out,
                              nullptr);
}

Result<ChunkPassStats> decimate_chunks(Mesh& mesh, std::vector<float>& error, const ChunkPlan& plan,
                                       const engine::Parameters& params, double diagonal, const ChunkPass& pass,
                                       const ProgressFn& progress, const CancelToken* cancel,
                                       std::vector<std::uint8_t>* locked_out) {
  const std::vector<std::uint8_t> locked = shared_vertices(mesh, plan);
  std::unique_ptr<TriangleStore> store = memory_store(plan.chunk_count);
  const std::size_t nt = mesh.triangle_count();
  const Attachments* a = pass.attached_in;
  const bool with_points = a && params.target_triangles > 0 && !a->triangle.empty();
  std::vector<std::uint32_t> tri_at;   // the chunk-sorted triangles' input indices
  std::vector<std::uint64_t> chunk_end;
  {
    // The triangles counting-sorted by chunk, in their order within each.
    auto block = std::make_shared<SortedBlock>();
    block->end.assign(plan.chunk_count, 0);
    for (std::size_t t = 0; t < nt; ++t) ++block->end[plan.triangle_chunk[t]];
    std::vector<std::uint64_t> at(plan.chunk_count, 0);
    for (std::size_t c = 1; c < plan.chunk_count; ++c) {
      at[c] = block->end[c - 1];
      block->end[c] += block->end[c - 1];
    }
    block->ids.resize(3 * nt);
    if (with_points) tri_at.resize(nt);
    for (std::size_t t = 0; t < nt; ++t) {
      const std::uint64_t k = at[plan.triangle_chunk[t]]++;
      std::copy_n(&mesh.triangles[3 * t], 3, &block->ids[3 * k]);
      if (with_points) tri_at[k] = std::uint32_t(t);
    }
    if (with_points) chunk_end = block->end;
    release(mesh.triangles);
    PARE_RETURN_IF_ERROR(store->append(std::move(block)));
  }
  // An earlier pass's points, sorted out by chunk: (the triangle's index in
  // its chunk, the point), points of one triangle in their given order.
  std::vector<std::vector<std::uint32_t>> points;
  if (with_points) {
    std::vector<std::uint32_t> start(nt + 1, 0), order(a->triangle.size());
    for (std::uint32_t t : a->triangle)
      if (t < nt) ++start[t + 1];
    for (std::size_t t = 0; t < nt; ++t) start[t + 1] += start[t];
    std::vector<std::uint32_t> at(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < a->triangle.size(); ++i)
      if (a->triangle[i] < nt) order[at[a->triangle[i]]++] = std::uint32_t(i);
    points.resize(plan.chunk_count);
    // note: each chunk's list on its own, the chunks in two halves at once
    // (run_both): one loop over the 3.6M points of the 8.2M scalp's first
    // pass was 0.064 s on one core between the passes.
    auto fill = [&](std::size_t c0, std::size_t c1) {
      for (std::size_t c = c0; c < c1; ++c) {
        const std::uint64_t b = c == 0 ? 0 : chunk_end[c - 1], e = chunk_end[c];
        std::size_t n = 0;
        for (std::uint64_t k = b; k < e; ++k) n += start[tri_at[k] + 1] - start[tri_at[k]];
        std::vector<std::uint32_t>& out = points[c];
        out.reserve(2 * n);
        for (std::uint64_t k = b; k < e; ++k)
          for (std::uint32_t j = start[tri_at[k]]; j < start[tri_at[k] + 1]; ++j)
            out.insert(out.end(), {std::uint32_t(k - b), order[j]});
      }
    };
    const std::size_t nc = plan.chunk_count;
    if (pass.threads > 1 && nc > 1)
      run_both([&] { fill(0, nc / 2); }, [&] { fill(nc / 2, nc); });
    else
      fill(0, nc);
  }
  return decimate_stored_with(mesh, error, *store, locked, params, diagonal, pass, progress, cancel, locked_out,
                              points.empty() ? nullptr : &points);
}

}  // namespace pare::partition
