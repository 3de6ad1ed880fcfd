// Chunks: a mesh cut into many pieces decimates and stitches back with the
// input's topology, locked seams meet exactly, and the thread count never
// changes the result.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <set>

#include "common/shapes.h"
#include "pare/metrics/error_map.h"
#include "pare/metrics/topology.h"
#include "pare/partition/chunks.h"

using namespace pare;
using namespace pare::partition;

namespace {

engine::Parameters target_params(const Mesh& m, double ratio) {
  engine::ParameterSpec spec;
  spec.ratio = ratio;
  return engine::resolve(spec, compute_bounds(m.positions).diagonal(), m.triangle_count());
}

void expect_same_topology(const Mesh& in, const Mesh& out) {
  const auto a = metrics::analyze_topology(in);
  const auto b = metrics::analyze_topology(out);
  EXPECT_EQ(a.euler, b.euler);
  EXPECT_EQ(a.boundary_loops, b.boundary_loops);
  EXPECT_EQ(a.components, b.components);
  EXPECT_EQ(b.non_manifold_edges, 0u);
  EXPECT_EQ(b.non_manifold_vertices, 0u);
  EXPECT_EQ(b.duplicate_triangles, 0u);
  EXPECT_EQ(b.degenerate_triangles, 0u);
  EXPECT_EQ(b.unreferenced_vertices, 0u);
}

Mesh bumpy_sphere() {
  Mesh m = test::icosphere(5);  // 20480 triangles
  test::jitter_radial(m, 0.01f, 7);
  return m;
}

// The seam vertices of plan a, and how many of them plan b has as seams too.
std::pair<std::size_t, std::size_t> seams_in_common(const Mesh& m, const ChunkPlan& a, const ChunkPlan& b) {
  const auto sa = shared_vertices(m, a);
  const auto sb = shared_vertices(m, b);
  std::size_t in_a = 0, in_both = 0;
  for (std::size_t v = 0; v < sa.size(); ++v) {
    in_a += sa[v];
    in_both += sa[v] && sb[v];
  }
  return {in_a, in_both};
}

}  // namespace

TEST(PlanChunks, BalancedAndBounded) {
  const Mesh m = bumpy_sphere();
  const ChunkPlan plan = plan_chunks(m, 3000, false);
  ASSERT_GE(plan.chunk_count, 7u);
  std::vector<std::size_t> size(plan.chunk_count, 0);
  for (ChunkId c : plan.triangle_chunk) ++size[c];
  for (std::size_t s : size) {
    EXPECT_LE(s, 3000u);
    EXPECT_GE(s, 3000u / 4);  // medians keep the halves even
  }
}

TEST(PlanChunks, ZeroMeansOneChunk) {
  const Mesh m = bumpy_sphere();
  const ChunkPlan plan = plan_chunks(m, 0, false);
  EXPECT_EQ(plan.chunk_count, 1u);
  for (ChunkId c : plan.triangle_chunk) EXPECT_EQ(c, 0u);
}

TEST(PlanChunks, ShiftedPlanCutsElsewhere) {
  const Mesh m = bumpy_sphere();
  const auto [in_a, in_both] = seams_in_common(m, plan_chunks(m, 3000, false), plan_chunks(m, 3000, true));
  ASSERT_GT(in_a, 0u);
  // The seams cross along lines, not along whole seams.
  EXPECT_LT(in_both, in_a / 3);
}

void expect_same_tree(const ChunkTree& one, const ChunkTree& two) {
  ASSERT_EQ(one.chunk_count, two.chunk_count);
  ASSERT_EQ(one.nodes.size(), two.nodes.size());
  for (std::size_t n = 0; n < one.nodes.size(); ++n) {
    EXPECT_EQ(one.nodes[n].axis, two.nodes[n].axis) << n;
    EXPECT_EQ(std::bit_cast<std::uint32_t>(one.nodes[n].cut), std::bit_cast<std::uint32_t>(two.nodes[n].cut)) << n;
    EXPECT_EQ(one.nodes[n].left, two.nodes[n].left) << n;
    EXPECT_EQ(one.nodes[n].right, two.nodes[n].right) << n;
    EXPECT_EQ(one.nodes[n].chunk, two.nodes[n].chunk) << n;
  }
}

TEST(PlanChunks, TreesAreTheSameForAnyThreadCount) {
  // Enough points that the halves of the two upper levels are planned at
  // once, with many ties on one axis (a grid's coordinates) for the cuts to
  // break.
  std::vector<float> pos;
  std::uint32_t state = 12345;
  for (int i = 0; i < 140000; ++i) {
    state = state * 1664525u + 1013904223u;
    pos.push_back(float(state >> 8) / float(1 << 24));
    pos.push_back(float(i % 97));
    pos.push_back(float((state >> 4) % 1000) * 0.25f);
  }
  for (bool shifted : {false, true}) {
    const ChunkTree one = plan_tree(pos, 3000, shifted, 1);
    ASSERT_GE(one.chunk_count, 32u);
    for (int threads : {2, 3, 4}) expect_same_tree(one, plan_tree(pos, 3000, shifted, threads));
    // The seam plan, whose cuts depend on the positions, not only the counts.
    const ChunkTree seam = plan_seam_tree(pos, 4000, one, 1);
    ASSERT_GE(seam.chunk_count, 24u);
    for (int threads : {2, 3, 4}) expect_same_tree(seam, plan_seam_tree(pos, 4000, one, threads));
  }
}

TEST(PlanChunks, SeamPlanCutsBetweenTheFirstPlansSeams) {
  const Mesh m = bumpy_sphere();
  const ChunkTree first = plan_tree(m.positions, 1500, false);
  ASSERT_GE(first.chunk_count, 8u);
  ChunkPlan a;
  a.chunk_count = first.chunk_count;
  for (std::size_t t = 0; t < m.triangle_count(); ++t)
    a.triangle_chunk.push_back(chunk_of(first, m.positions, &m.triangles[3 * t]));
  const ChunkPlan b = plan_seam_chunks(m, 3000, first);
  EXPECT_GE(b.chunk_count, first.chunk_count / 2);
  const auto [in_a, in_both] = seams_in_common(m, a, b);
  ASSERT_GT(in_a, 0u);
  // Only where the two sets of cuts cross.
  EXPECT_LT(in_both, in_a / 10);
  // Every cut of the seam plan stays clear of the first plan's parallel cuts
  // that cross its node (boxes by the cuts above, the root's unbounded).
  struct Cut {
    int axis;
    float at;
    std::array<float, 6> box;
  };
  auto cuts = [](const ChunkTree& t) {
    std::vector<Cut> out;
    const float inf = std::numeric_limits<float>::infinity();
    std::function<void(std::uint32_t, std::array<float, 6>)> walk = [&](std::uint32_t n, std::array<float, 6> box) {
      const ChunkTree::Node& node = t.nodes[n];
      if (node.axis < 0) return;
      out.push_back({node.axis, node.cut, box});
      auto l = box, r = box;
      l[3 + node.axis] = node.cut;
      r[node.axis] = node.cut;
      walk(node.left, l);
      walk(node.right, r);
    };
    walk(0, {-inf, -inf, -inf, inf, inf, inf});
    return out;
  };
  const auto first_cuts = cuts(first);
  float nearest = std::numeric_limits<float>::infinity();
  for (const Cut& c : cuts(plan_seam_tree(m.positions, 1500, first)))
    for (const Cut& f : first_cuts) {
      bool overlaps = f.axis == c.axis;
      for (int k = 0; k < 3; ++k)
        if (k != c.axis) overlaps = overlaps && f.box[k] < c.box[3 + k] && f.box[3 + k] > c.box[k];
      if (overlaps) nearest = std::min(nearest, std::abs(f.at - c.at));
    }
  EXPECT_GT(nearest, 0.1f) << "a seam-pass cut runs along a first-pass seam (sphere radius 1)";
  // A function of the input alone.
  EXPECT_EQ(plan_seam_chunks(m, 3000, first).triangle_chunk, b.triangle_chunk);
}

TEST(DecimateChunks, ManyChunksStitchBackWatertightWithTheSameTopology) {
  for (const Mesh& m : {bumpy_sphere(), test::torus(120, 48), test::grid_with_hole(80, 20)}) {
    Mesh out = m;
    std::vector<float> error;
    const ChunkPlan plan = plan_chunks(out, 1500, false);
    ASSERT_GT(plan.chunk_count, 4u);
    ChunkPass pass;
    pass.target_triangles = m.triangle_count() / 4;
    const auto st = *decimate_chunks(out, error, plan, target_params(m, 4), compute_bounds(m.positions).diagonal(),
                                     pass, {}, nullptr);
    EXPECT_GT(st.locked_vertices, 0u);
    EXPECT_LT(out.triangle_count(), m.triangle_count() / 2);
    expect_same_topology(m, out);
    EXPECT_EQ(error.size(), out.vertex_count());
  }
}

TEST(DecimateChunks, LockedSeamVerticesSurviveUnmoved) {
  const Mesh m = bumpy_sphere();
  const ChunkPlan plan = plan_chunks(m, 2000, false);
  const auto shared = shared_vertices(m, plan);
  std::set<std::array<float, 3>> seam;
  for (std::size_t v = 0; v < shared.size(); ++v)
    if (shared[v]) seam.insert({m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]});
  Mesh out = m;
  std::vector<float> error;
  ChunkPass pass;
  pass.target_triangles = m.triangle_count() / 8;
  std::vector<std::uint8_t> locked_out;
  decimate_chunks(out, error, plan, target_params(m, 8), 0, pass, {}, nullptr, &locked_out);
  std::size_t found = 0;
  for (std::size_t v = 0; v < out.vertex_count(); ++v) {
    const std::array<float, 3> p{out.positions[3 * v], out.positions[3 * v + 1], out.positions[3 * v + 2]};
    if (locked_out[v]) {
      EXPECT_TRUE(seam.count(p)) << "vertex " << v << " was locked but is not a seam vertex of the input";
      ++found;
    }
  }
  EXPECT_EQ(found, seam.size());
}

TEST(DecimateChunks, SameResultForAnyThreadCount) {
  const Mesh m = bumpy_sphere();
  const ChunkPlan plan = plan_chunks(m, 2000, false);
  Mesh one = m, two = m;
  std::vector<float> e1, e2;
  ChunkPass pass;
  pass.target_triangles = m.triangle_count() / 6;
  pass.threads = 1;
  decimate_chunks(one, e1, plan, target_params(m, 6), 0, pass, {}, nullptr);
  pass.threads = 2;
  decimate_chunks(two, e2, plan, target_params(m, 6), 0, pass, {}, nullptr);
  EXPECT_EQ(one.positions, two.positions);
  EXPECT_EQ(one.triangles, two.triangles);
  EXPECT_EQ(e1, e2);
}

// note: the pipeline hands the first pass's removed vertices on to the seam
// pass unless a tight --memory forbids it; without them the seam pass has only
// the carried error per vertex, which under the summed-distance cost is
// largest along the seams (the removals there pile up against locked
// vertices). Measured here: 317 of 928 old seam vertices left with the points,
// 494 without (the largest-distance cost left 335 and 420).
TEST(DecimateChunks, SecondShiftedPassTakesTheSeamsDown) {
  const Mesh m = bumpy_sphere();
  const double diag = compute_bounds(m.positions).diagonal();
  const auto params = target_params(m, 8);
  for (bool with_points : {true, false}) {
    SCOPED_TRACE(with_points ? "the first pass's points handed on" : "no points handed on");
    Mesh out = m;
    std::vector<float> error;
    std::vector<std::uint8_t> seams;
    Attachments points;
    ChunkPass first;
    first.target_triangles = m.triangle_count() / 8 + m.triangle_count() / 16;  // leave the seams' share
    if (with_points) first.attached_out = &points;
    decimate_chunks(out, error, plan_chunks(out, 2000, false), params, diag, first, {}, nullptr, &seams);
    std::size_t seam_before = 0;
    for (std::uint8_t s : seams) seam_before += s;
    ASSERT_GT(seam_before, 0u);

    ChunkPass second;
    second.target_triangles = m.triangle_count() / 8;
    if (with_points) second.attached_in = &points;
    // Which old seam vertices survive the second pass: carry the flag as an attribute.
    VertexAttribute flag;
    flag.name = "seam";
    flag.type = ScalarType::UInt8;
    flag.components = 1;
    flag.data.resize(seams.size());
    for (std::size_t v = 0; v < seams.size(); ++v) flag.data[v] = std::byte(seams[v]);
    out.attributes.push_back(flag);
    decimate_chunks(out, error, plan_chunks(out, 2000, true), params, diag, second, {}, nullptr);
    std::size_t seam_after = 0;
    for (std::byte b : out.attributes[0].data) seam_after += b != std::byte(0);
    if (with_points)
      EXPECT_LT(seam_after, seam_before * 2 / 5) << "the old seams stayed dense";
    else
      EXPECT_LT(seam_after, seam_before * 3 / 5) << "the old seams stayed dense";
    expect_same_topology(m, out);
  }
}

namespace {

// The pipeline's two passes (first_pass_target's surplus left for the seam
// pass), with or without the first pass's removed vertices handed on.
struct TwoPasses {
  Mesh out;
  Attachments points;  // the first pass's
  std::size_t first_vertices = 0, first_triangles = 0;
  double first_max = 0, second_max = 0;
};
TwoPasses two_passes(const Mesh& m, double ratio, bool hand_on) {
  const double diag = compute_bounds(m.positions).diagonal();
  const auto params = target_params(m, ratio);
  TwoPasses r;
  r.out = m;
  std::vector<float> error;
  ChunkPass first;
  first.target_triangles = params.target_triangles + params.target_triangles / 2;
  if (hand_on) first.attached_out = &r.points;
  const ChunkPlan plan = plan_chunks(r.out, 2000, false);
  const ChunkTree tree = plan_tree(m.positions, 1000, false);
  r.first_max = decimate_chunks(r.out, error, plan, params, diag, first, {}, nullptr)->engine.max_accumulated_error;
  r.first_vertices = r.out.vertex_count();
  r.first_triangles = r.out.triangle_count();
  ChunkPass second;
  second.target_triangles = params.target_triangles;
  if (hand_on) second.attached_in = &r.points;
  r.second_max = decimate_chunks(r.out, error, plan_seam_chunks(r.out, 1500, tree), params, diag, second, {}, nullptr)
                     ->engine.max_accumulated_error;
  return r;
}

double mean_of(const std::vector<float>& d) {
  double s = 0;
  for (float x : d) s += x;
  return s / double(std::max<std::size_t>(1, d.size()));
}

}  // namespace

// Issue 15: the seam pass measured against the first pass's output alone,
// with a carried bound per vertex for what the first pass removed; the bound
// overstates the error along the seams, so a chunked run lost mean distance
// to a one-chunk run. Handed the removed vertices, it measures them exactly.
TEST(DecimateChunks, TheSeamPassMeasuresTheFirstPassesRemovedVertices) {
  const Mesh m = bumpy_sphere();
  const TwoPasses with = two_passes(m, 8, true);
  // Every vertex the first pass removed lies under one of its triangles.
  EXPECT_EQ(with.points.triangle.size(), m.vertex_count() - with.first_vertices);
  EXPECT_EQ(with.points.positions.size(), 3 * with.points.triangle.size());
  for (std::uint32_t t : with.points.triangle) ASSERT_LT(t, with.first_triangles);
  expect_same_topology(m, with.out);
  EXPECT_LE(with.out.triangle_count(), m.triangle_count() / 8);

  // The seam pass's largest cost bounds every original vertex's distance,
  // the first pass's removed ones too.
  const std::vector<float> d = *metrics::vertex_distances(m, with.out);
  EXPECT_LE(*std::max_element(d.begin(), d.end()), std::max(with.first_max, with.second_max) * (1 + 1e-5) + 1e-6);

  // One chunk is the reference; the carried bound's loss shows against it.
  Mesh one = m;
  std::vector<float> error;
  ChunkPass pass;
  pass.target_triangles = target_params(m, 8).target_triangles;
  decimate_chunks(one, error, ChunkPlan{std::vector<ChunkId>(m.triangle_count(), 0), 1}, target_params(m, 8),
                  compute_bounds(m.positions).diagonal(), pass, {}, nullptr);
  const TwoPasses without = two_passes(m, 8, false);
  const double mean_one = mean_of(*metrics::vertex_distances(m, one));
  const double mean_with = mean_of(d), mean_without = mean_of(*metrics::vertex_distances(m, without.out));
  std::printf("mean distance: one chunk %.6f, handed on %.6f, carried bound %.6f\n", mean_one, mean_with,
              mean_without);
  // note: these chunks are tiny (a tenth of the sphere each), so the seams
  // are a large share; measured 0.24 of the carried bound's gap remains.
  EXPECT_LT(mean_with - mean_one, (mean_without - mean_one) / 3);
}

TEST(DecimateChunks, EmptyAndAllBoundaryChunks) {
  // A thin strip: every chunk's vertices touch a cut or the real boundary, and
  // a plan over no triangles has no chunks.
  const Mesh strip = test::grid(60);
  Mesh out = strip;
  std::vector<float> error;
  ChunkPass pass;
  pass.target_triangles = strip.triangle_count() / 3;
  const ChunkPlan plan = plan_chunks(out, 60, false);
  ASSERT_GT(plan.chunk_count, 50u);
  decimate_chunks(out, error, plan, target_params(strip, 3), 0, pass, {}, nullptr);
  expect_same_topology(strip, out);

  Mesh empty;
  std::vector<float> none;
  const ChunkPlan nothing = plan_chunks(empty, 100, false);
  EXPECT_EQ(nothing.chunk_count, 0u);
  const auto st = *decimate_chunks(empty, none, nothing, target_params(strip, 3), 1.0, pass, {}, nullptr);
  EXPECT_EQ(st.triangles_out, 0u);
  EXPECT_EQ(empty.triangle_count(), 0u);
}

// Regressions (issue 19, point 7): a chunked target run counted its chunks
// done only when the pass ended, left `sweeps` empty, and counted the
// chunk-cut vertices of a closed surface as boundary vertices.
TEST(DecimateChunks, CountsSweepsAndClassesOfAChunkedRunAreTheWholeMeshs) {
  const Mesh m = bumpy_sphere();
  const double diag = compute_bounds(m.positions).diagonal();
  Mesh out = m;
  std::vector<float> error;
  ChunkPass pass;
  pass.target_triangles = m.triangle_count() / 8;
  std::vector<std::uint64_t> done;
  pass.on_counts = [&](std::uint64_t chunks_done, std::uint64_t) { done.push_back(chunks_done); };
  const ChunkPlan plan = plan_chunks(out, 2000, false);
  ASSERT_GT(plan.chunk_count, 4u);
  auto r = decimate_chunks(out, error, plan, target_params(m, 8), diag, pass, {}, nullptr);
  ASSERT_TRUE(r);
  const ChunkPassStats& st = r.value();
  ASSERT_GE(done.size(), 3u);
  EXPECT_TRUE(std::is_sorted(done.begin(), done.end()));
  EXPECT_EQ(done.back(), plan.chunk_count);
  // Some chunks are done before the last report: at their share of the target.
  EXPECT_GT(done[done.size() - 2], 0u);
  ASSERT_FALSE(st.engine.sweeps.empty());
  EXPECT_EQ(st.engine.sweeps.back().triangles_after, out.triangle_count());
  std::uint64_t removed = 0;
  for (const auto& s : st.engine.sweeps) removed += s.removed;
  EXPECT_EQ(removed, m.triangle_count() - out.triangle_count());
  EXPECT_EQ(st.engine.initial_classes[std::size_t(engine::VertexClass::Boundary)], 0u) << "a closed surface";
}

// Partitioning on another thread (and locating in parallel) appends the same
// triangles in the same order, and finds the same shared vertices.
TEST(Partitioner, ThreadsDoNotChangeWhatTheStoreGets) {
  const Mesh m = bumpy_sphere();
  const ChunkTree tree = plan_tree(m.positions, 1500, false);
  ASSERT_GT(tree.chunk_count, 4u);
  std::vector<std::vector<VertexIndex>> loaded[2];
  std::vector<std::uint8_t> shared[2];
  for (int t = 0; t < 2; ++t) {
    auto store = memory_store(tree.chunk_count);
    Partitioner p(tree, m.positions, *store, t + 1);
    for (std::size_t i = 0; i < m.triangles.size(); i += 3 * 777)
      ASSERT_TRUE(p.add(std::span<const VertexIndex>(m.triangles).subspan(i, std::min<std::size_t>(3 * 777, m.triangles.size() - i))));
    ASSERT_TRUE(p.finish());
    ASSERT_TRUE(store->seal());
    EXPECT_EQ(p.triangles(), m.triangle_count());
    shared[t] = p.take_shared();
    loaded[t].resize(tree.chunk_count);
    for (ChunkId c = 0; c < tree.chunk_count; ++c) ASSERT_TRUE(store->load(c, loaded[t][c]));
  }
  EXPECT_EQ(loaded[0], loaded[1]);
  EXPECT_EQ(shared[0], shared[1]);
}

namespace {

struct StoredRun {
  Mesh mesh;
  std::vector<float> error;
  std::vector<std::uint8_t> locked_out;
  Attachments attached;
  ChunkPassStats stats;
};

StoredRun run_stored(const Mesh& m, bool target, bool spill, int threads) {
  const ChunkTree tree = plan_tree(m.positions, 1500, false);
  auto store = memory_store(tree.chunk_count);
  Partitioner p(tree, m.positions, *store, 1);
  EXPECT_TRUE(p.add(m.triangles));
  EXPECT_TRUE(p.finish());
  EXPECT_TRUE(store->seal());
  const std::vector<std::uint8_t> locked = p.take_shared();
  StoredRun r;
  r.mesh = m;
  r.mesh.triangles = {};
  if (spill) {
    EXPECT_TRUE(spill_vertices(*store, r.mesh, threads));
    EXPECT_EQ(r.mesh.vertex_count(), 0u) << "the positions stayed in memory";
    EXPECT_EQ(store->spilled_vertices(), m.vertex_count());
  }
  ChunkPass pass;
  pass.threads = threads;
  engine::Parameters params = target_params(m, 6);
  if (target) {
    pass.target_triangles = m.triangle_count() / 6;
    pass.attached_out = &r.attached;
  } else {
    params.target_triangles = 0;
  }
  auto st = decimate_stored(r.mesh, r.error, *store, locked, params, compute_bounds(m.positions).diagonal(), pass, {},
                            nullptr, &r.locked_out);
  EXPECT_TRUE(st);
  if (st) r.stats = *st;
  return r;
}

}  // namespace

// Under --memory the first pass spills the input's vertices with its chunks;
// what it makes from them is what it makes from vertices in memory: the
// same positions, attributes, triangles, errors, locks and removed points.
TEST(DecimateStored, SpilledVerticesGiveTheSameResultAsVerticesInMemory) {
  Mesh m = bumpy_sphere();
  VertexAttribute tag;  // two attributes of different strides, each vertex's own
  tag.name = "tag";
  tag.type = ScalarType::UInt16;
  tag.components = 1;
  VertexAttribute normal;
  normal.name = "n";
  normal.semantic = AttributeSemantic::Normal;
  normal.components = 3;
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    const auto t = std::uint16_t(v * 40503u);
    tag.data.push_back(std::byte(t & 0xFF));
    tag.data.push_back(std::byte(t >> 8));
    const float n[3] = {m.positions[3 * v], -float(v), 0.5f};
    const auto* b = reinterpret_cast<const std::byte*>(n);
    normal.data.insert(normal.data.end(), b, b + 12);
  }
  m.attributes = {tag, normal};
  for (bool target : {true, false}) {
    const StoredRun base = run_stored(m, target, false, 1);
    ASSERT_GT(base.stats.chunks, 4u);
    // The paper's fixed thresholds (resolved for 6:1) remove less than a target does.
    ASSERT_LT(base.mesh.triangle_count(), target ? m.triangle_count() / 3 : m.triangle_count() - 1000);
    if (target) {
      ASSERT_GT(base.attached.triangle.size(), m.vertex_count() / 2);
    }
    for (int threads : {1, 2}) {
      SCOPED_TRACE(std::string(target ? "target" : "fixed") + ", threads " + std::to_string(threads));
      const StoredRun s = run_stored(m, target, true, threads);
      EXPECT_EQ(s.mesh.positions, base.mesh.positions);
      EXPECT_EQ(s.mesh.triangles, base.mesh.triangles);
      ASSERT_EQ(s.mesh.attributes.size(), 2u);
      EXPECT_EQ(s.mesh.attributes[0].data, base.mesh.attributes[0].data);
      EXPECT_EQ(s.mesh.attributes[1].data, base.mesh.attributes[1].data);
      EXPECT_EQ(s.error, base.error);
      EXPECT_EQ(s.locked_out, base.locked_out);
      EXPECT_EQ(s.attached.positions, base.attached.positions);
      EXPECT_EQ(s.attached.triangle, base.attached.triangle);
    }
    // Each survivor keeps its own attributes: the tag still matches the
    // position it was made from.
    const Mesh& out = base.mesh;
    std::size_t matched = 0;
    for (std::size_t v = 0; v < out.vertex_count(); ++v) {
      float n0;
      std::memcpy(&n0, &out.attributes[1].data[12 * v], 4);
      matched += n0 == out.positions[3 * v];
    }
    EXPECT_EQ(matched, out.vertex_count());
  }
}
