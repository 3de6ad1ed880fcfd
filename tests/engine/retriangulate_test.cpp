// Section 3.5: removing a fan's centre and filling the loop. Loop vertices are
// locked so only the centre can go; each test lists what it must leave.
#include <gtest/gtest.h>

#include <algorithm>

#include "engine_fixtures.h"

using namespace pare;

namespace {

struct Removal {
  bool removed = false;
  Mesh out;
};

Removal remove_centre(const std::vector<std::array<float, 3>>& loop, std::array<float, 3> centre, bool closed,
                      engine::Parameters p = test::permissive()) {
  const Mesh m = test::make_fan(loop, centre, closed);
  std::vector<std::uint8_t> locked(m.vertex_count(), 1);
  locked[0] = 0;
  const engine::Output o = engine::decimate(test::input_of(m, &locked), p);
  return {o.vertex_map[0] == kInvalidVertex, test::mesh_of(o)};
}

double polygon_area(const std::vector<std::array<float, 3>>& loop) {
  double a = 0;
  for (std::size_t i = 0; i < loop.size(); ++i) {
    const auto& p = loop[i];
    const auto& q = loop[(i + 1) % loop.size()];
    a += double(p[0]) * q[1] - double(q[0]) * p[1];
  }
  return 0.5 * a;
}

// All triangles face +z and tile the polygon exactly: with every signed area
// positive, a total equal to the polygon's area means nothing overlaps.
void expect_tiles(const Removal& r, const std::vector<std::array<float, 3>>& loop) {
  ASSERT_TRUE(r.removed);
  ASSERT_EQ(r.out.triangle_count(), loop.size() - 2);
  double total = 0;
  for (std::size_t t = 0; t < r.out.triangle_count(); ++t) {
    const double a = test::signed_area_z(r.out, t);
    EXPECT_GT(a, 0) << "triangle " << t << " is flipped or degenerate";
    total += a;
  }
  EXPECT_NEAR(total, polygon_area(loop), 1e-5);
}

}  // namespace

TEST(Retriangulate, SquareGivesTwoTrianglesAlongTheFirstBestDiagonal) {
  const std::vector<std::array<float, 3>> loop = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const Removal r = remove_centre(loop, {0.5f, 0.5f, 0}, true);
  expect_tiles(r, loop);
  // Loop vertices 1..4 become 0..3; the split 0-2 is found first among equals.
  const std::vector<VertexIndex> expected = {0, 1, 2, 2, 3, 0};
  EXPECT_EQ(r.out.triangles, expected);
}

TEST(Retriangulate, KitePrefersTheShortDiagonal) {
  // A kite long along x: splitting along the short y diagonal leaves fat
  // triangles (ratio 1.0), the long x diagonal thin ones (ratio 0.1).
  const std::vector<std::array<float, 3>> loop = {{-5, 0, 0}, {0, -0.5f, 0}, {5, 0, 0}, {0, 0.5f, 0}};
  const Removal r = remove_centre(loop, {0, 0, 0}, true);
  expect_tiles(r, loop);
  const std::vector<VertexIndex> expected = {1, 2, 3, 3, 0, 1};
  EXPECT_EQ(r.out.triangles, expected);
}

TEST(Retriangulate, ConvexHexagon) {
  std::vector<std::array<float, 3>> loop;
  for (int i = 0; i < 6; ++i) loop.push_back({float(std::cos(i * 1.0471975512)), float(std::sin(i * 1.0471975512)), 0});
  expect_tiles(remove_centre(loop, {0.1f, 0.05f, 0}, true), loop);
}

TEST(Retriangulate, ConcaveLoop) {
  // An arrow head: vertex 3 pokes inward. Splits through the notch must be
  // refused. The centre sits in the loop's kernel, so every fan triangle faces
  // +z as a real mesh's would, and no three loop vertices are collinear (the
  // split-plane test rightly refuses a vertex lying on a split plane).
  const std::vector<std::array<float, 3>> loop = {{0, -1, 0},   {2, -1, 0}, {2, 1, 0},
                                                  {1.3f, 0, 0}, {0, 1, 0},  {-1, 0, 0}};
  expect_tiles(remove_centre(loop, {1.2f, -0.6f, 0}, true), loop);
}

TEST(Retriangulate, StarShapedLoop) {
  std::vector<std::array<float, 3>> loop;
  for (int i = 0; i < 10; ++i) {
    const double r = i % 2 ? 0.6 : 1.0, a = i * 3.14159265358979 / 5.0;
    loop.push_back({float(r * std::cos(a)), float(r * std::sin(a)), 0});
  }
  expect_tiles(remove_centre(loop, {0, 0, 0}, true), loop);
}

TEST(Retriangulate, AspectRatioRejectsPoorSplits) {
  // A square's best split (a diagonal) has quality: distance 0.707 over length
  // 1.414 = 0.5. An aspect ratio limit of 1.9 (quality >= 0.526) must keep the
  // vertex; 2.1 (quality >= 0.476) must remove it.
  const std::vector<std::array<float, 3>> loop = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  engine::Parameters strict = test::permissive();
  strict.aspect_ratio = 1.9;
  EXPECT_FALSE(remove_centre(loop, {0.5f, 0.5f, 0}, true, strict).removed);
  engine::Parameters loose = test::permissive();
  loose.aspect_ratio = 2.1;
  EXPECT_TRUE(remove_centre(loop, {0.5f, 0.5f, 0}, true, loose).removed);
}

TEST(Retriangulate, LoopThatFoldsInProjectionNeverYieldsAFlippedTriangle) {
  // The loop winds backwards in projection (its third vertex crosses over the
  // second): one fan triangle already faces down. Whatever the fill, no new
  // triangle may face down.
  const std::vector<std::array<float, 3>> loop = {{1, 0, 0}, {0, 1, 0}, {1.5f, 0.5f, 0}, {-1, 0, 0}, {0, -1, 0}};
  const Removal r = remove_centre(loop, {0, 0, 0}, true);
  if (!r.removed) return;
  for (std::size_t t = 0; t < r.out.triangle_count(); ++t) EXPECT_GT(test::signed_area_z(r.out, t), 0);
}

TEST(Retriangulate, DistanceToPlaneKeepsARaisedCentre) {
  std::vector<std::array<float, 3>> loop;
  for (int i = 0; i < 6; ++i) loop.push_back({float(std::cos(i * 1.0471975512)), float(std::sin(i * 1.0471975512)), 0});
  engine::Parameters p = test::permissive();
  p.distance_to_plane = 0.05;
  EXPECT_FALSE(remove_centre(loop, {0, 0, 0.1f}, true, p).removed);
  EXPECT_TRUE(remove_centre(loop, {0, 0, 0.04f}, true, p).removed);
}

TEST(Retriangulate, BoundaryVertexLeavesOneTriangleFewer) {
  // An open fan: the centre is on the boundary; its removal closes the
  // polygon with the new boundary edge from the last loop vertex to the first.
  const std::vector<std::array<float, 3>> loop = {{1, 0, 0}, {1, 1, 0}, {0, 1.2f, 0}, {-1, 1, 0}, {-1, 0, 0}};
  const Removal r = remove_centre(loop, {0, 0, 0}, false);
  ASSERT_TRUE(r.removed);
  EXPECT_EQ(r.out.triangle_count(), 3u);
  for (std::size_t t = 0; t < r.out.triangle_count(); ++t) EXPECT_GT(test::signed_area_z(r.out, t), 0);
  const auto topo = metrics::analyze_topology(r.out);
  EXPECT_EQ(topo.boundary_loops, 1u);
  EXPECT_EQ(topo.euler, 1);
}

TEST(Retriangulate, DistanceToEdgeOnBoundary) {
  const std::vector<std::array<float, 3>> loop = {{1, 0, 0}, {0.5f, 1, 0}, {-0.5f, 1, 0}, {-1, 0, 0}};
  engine::Parameters p = test::permissive();
  p.distance_to_edge = 0.1;
  EXPECT_FALSE(remove_centre(loop, {0, -0.2f, 0}, false, p).removed);
  EXPECT_TRUE(remove_centre(loop, {0, -0.05f, 0}, false, p).removed);
}

TEST(Retriangulate, InteriorEdgeSplitsAlongTheCrease) {
  // Folded 90 degrees along y = 0: the new triangles must keep the crease
  // (edge between loop vertices 1 and 4, i.e. (1,0,0)-(-1,0,0)).
  const std::vector<std::array<float, 3>> loop = {{1, 0, 0},  {0.5f, 0, 0.866f},   {-0.5f, 0, 0.866f},
                                                  {-1, 0, 0}, {-0.5f, -0.866f, 0}, {0.5f, -0.866f, 0}};
  const Removal r = remove_centre(loop, {0, 0, 0}, true);
  ASSERT_TRUE(r.removed);
  ASSERT_EQ(r.out.triangle_count(), 4u);
  int crease_uses = 0;
  for (std::size_t t = 0; t < 4; ++t) {
    const VertexIndex* c = &r.out.triangles[3 * t];
    const bool has0 = std::count(c, c + 3, 0u), has3 = std::count(c, c + 3, 3u);
    crease_uses += has0 && has3;
  }
  EXPECT_EQ(crease_uses, 2);  // one triangle each side of the crease
}

// Regression: two chunks each joined the same pair of seam vertices, and the
// stitched 1.07M-triangle MRI scalp came out with 3 duplicate triangles and 3
// non-manifold edges. With seam locks no new edge joins two locked vertices.
TEST(Retriangulate, NoNewEdgeBetweenTwoSeamVertices) {
  const std::vector<std::array<float, 3>> loop = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const Mesh m = test::make_fan(loop, {0.5f, 0.5f, 0}, true);
  std::vector<std::uint8_t> all(m.vertex_count(), 1);
  all[0] = 0;
  engine::Input in = test::input_of(m, &all);
  in.locks_are_seams = true;
  const engine::Output kept = engine::decimate(in, test::permissive());
  EXPECT_NE(kept.vertex_map[0], kInvalidVertex) << "every split joins two seam vertices: the centre must stay";

  // Opposite corners 1 and 3 on the seam: the centre goes, split along 2-4.
  std::vector<std::uint8_t> two(m.vertex_count(), 0);
  two[1] = two[3] = 1;
  in = test::input_of(m, &two);
  in.locks_are_seams = true;
  engine::Parameters p = test::permissive();
  const engine::Output o = engine::decimate(in, p);
  ASSERT_EQ(o.vertex_map[0], kInvalidVertex);
  const VertexIndex a = o.vertex_map[1], b = o.vertex_map[3];
  for (std::size_t t = 0; t < o.triangles.size() / 3; ++t) {
    int hits = 0;
    for (int k = 0; k < 3; ++k) hits += o.triangles[3 * t + k] == a || o.triangles[3 * t + k] == b;
    EXPECT_LT(hits, 2) << "triangle " << t << " joins the two seam vertices";
  }
  // Without seam semantics the first best diagonal, 1-3, is taken.
  const engine::Output plain = engine::decimate(test::input_of(m, &two), p);
  ASSERT_EQ(plain.vertex_map[0], kInvalidVertex);
  bool joined = false;
  for (std::size_t t = 0; t < plain.triangles.size() / 3; ++t) {
    int hits = 0;
    for (int k = 0; k < 3; ++k)
      hits += plain.triangles[3 * t + k] == plain.vertex_map[1] || plain.triangles[3 * t + k] == plain.vertex_map[3];
    joined = joined || hits == 2;
  }
  EXPECT_TRUE(joined) << "the test's square no longer prefers the 1-3 diagonal; it tests nothing";
}

// A Draco output stores positions on a grid, where a sliver can lose its
// area. Here only fans can fill the hole (the aspect ratio refuses every
// split), and the first fan (from loop vertex 0) has the sliver 0-1-2, 0.004
// high: on a grid of 0.01 its corners lie in a line. Given the grid, the
// engine takes a fan that keeps every triangle's area on it.
TEST(Retriangulate, GivenTheOutputGridNoNewTriangleIsFlatOnIt) {
  const std::vector<std::array<float, 3>> loop = {{0, 0, 0}, {0.5f, -0.004f, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  engine::Parameters p = test::permissive();
  p.aspect_ratio = 1.01;
  p.target_triangles = 3;
  engine::OutputGrid grid;
  for (float& o : grid.origin) o = -0.5f;
  grid.inverse_step = 100;
  auto flat = [&](const Mesh& m, std::size_t t) {
    long long q[3][3];
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k)
        q[c][k] = (long long)std::floor(
            (m.positions[3 * m.triangles[3 * t + c] + k] - grid.origin[k]) * grid.inverse_step + 0.5f);
    const long long u[3] = {q[1][0] - q[0][0], q[1][1] - q[0][1], q[1][2] - q[0][2]};
    const long long w[3] = {q[2][0] - q[0][0], q[2][1] - q[0][1], q[2][2] - q[0][2]};
    return u[1] * w[2] == u[2] * w[1] && u[2] * w[0] == u[0] * w[2] && u[0] * w[1] == u[1] * w[0];
  };
  const Removal plain = remove_centre(loop, {0.5f, 0.5f, 0}, true, p);
  expect_tiles(plain, loop);
  std::size_t flat_plain = 0;
  for (std::size_t t = 0; t < plain.out.triangle_count(); ++t) flat_plain += flat(plain.out, t);
  EXPECT_EQ(flat_plain, 1u) << "without the grid the first fan wins, sliver and all";

  p.output_grid = grid;
  const Removal kept = remove_centre(loop, {0.5f, 0.5f, 0}, true, p);
  expect_tiles(kept, loop);
  for (std::size_t t = 0; t < kept.out.triangle_count(); ++t) EXPECT_FALSE(flat(kept.out, t)) << "triangle " << t;
}
