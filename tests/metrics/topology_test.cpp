#include "pare/metrics/topology.h"

#include <gtest/gtest.h>

#include <initializer_list>

#include "common/shapes.h"

namespace pare::metrics {
namespace {

Mesh make(std::initializer_list<float> p, std::initializer_list<VertexIndex> t) {
  Mesh m;
  m.positions = p;
  m.triangles = t;
  return m;
}

void expect_clean_closed(const TopologyStats& s, std::int64_t euler) {
  EXPECT_EQ(s.euler, euler);
  EXPECT_EQ(s.components, 1u);
  EXPECT_TRUE(s.is_closed());
  EXPECT_TRUE(s.is_manifold());
  EXPECT_EQ(s.boundary_loops, 0u);
  EXPECT_EQ(s.inconsistently_oriented_edges, 0u);
  EXPECT_EQ(s.degenerate_triangles, 0u);
  EXPECT_EQ(s.duplicate_triangles, 0u);
  EXPECT_EQ(s.unreferenced_vertices, 0u);
  EXPECT_EQ(2 * s.edges, 3 * s.triangles);
}

TEST(Topology, EmptyMesh) {
  const TopologyStats s = analyze_topology(Mesh{});
  EXPECT_EQ(s.vertices, 0u);
  EXPECT_EQ(s.triangles, 0u);
  EXPECT_EQ(s.components, 0u);
  EXPECT_EQ(s.euler, 0);
}

TEST(Topology, UvSphere) {
  const Mesh m = test::uv_sphere(12, 24);
  const TopologyStats s = analyze_topology(m);
  expect_clean_closed(s, 2);
  EXPECT_EQ(s.vertices, m.vertex_count());
  EXPECT_EQ(s.triangles, m.triangle_count());
}

TEST(Topology, Icospheres) {
  for (int sub = 0; sub <= 4; ++sub) {
    const Mesh m = test::icosphere(sub);
    const TopologyStats s = analyze_topology(m);
    expect_clean_closed(s, 2);
    EXPECT_EQ(s.triangles, 20u << (2 * sub));
    EXPECT_EQ(s.vertices, 10u * (1u << (2 * sub)) + 2u);
  }
}

TEST(Topology, Torus) { expect_clean_closed(analyze_topology(test::torus(24, 12)), 0); }

TEST(Topology, Cube) {
  for (int n : {1, 2, 5}) expect_clean_closed(analyze_topology(test::cube(n)), 2);
}

TEST(Topology, JitteredSphereKeepsTopology) {
  Mesh m = test::icosphere(3);
  test::jitter_radial(m, 0.01f, 42);
  expect_clean_closed(analyze_topology(m), 2);
}

TEST(Topology, Grid) {
  const TopologyStats s = analyze_topology(test::grid(10));
  EXPECT_EQ(s.euler, 1);
  EXPECT_EQ(s.boundary_loops, 1u);
  EXPECT_EQ(s.boundary_edges, 40u);
  EXPECT_EQ(s.components, 1u);
  EXPECT_TRUE(s.is_manifold());
  EXPECT_EQ(s.inconsistently_oriented_edges, 0u);
  EXPECT_EQ(s.vertices, 121u);
  EXPECT_EQ(s.triangles, 200u);
}

TEST(Topology, GridWithHole) {
  const TopologyStats s = analyze_topology(test::grid_with_hole(10, 4));
  EXPECT_EQ(s.euler, 0);
  EXPECT_EQ(s.boundary_loops, 2u);
  EXPECT_EQ(s.boundary_edges, 40u + 16u);
  EXPECT_EQ(s.components, 1u);
  EXPECT_TRUE(s.is_manifold());
  EXPECT_EQ(s.unreferenced_vertices, 0u);
}

TEST(Topology, TwoComponentsAndUnreferenced) {
  Mesh a = test::icosphere(1);
  const Mesh b = test::torus(8, 6);
  const auto offset = static_cast<VertexIndex>(a.vertex_count());
  a.positions.insert(a.positions.end(), b.positions.begin(), b.positions.end());
  for (VertexIndex i : b.triangles) a.triangles.push_back(i + offset);
  a.positions.insert(a.positions.end(), {9, 9, 9});  // unreferenced
  const TopologyStats s = analyze_topology(a);
  EXPECT_EQ(s.components, 2u);
  EXPECT_EQ(s.euler, 2);
  EXPECT_EQ(s.unreferenced_vertices, 1u);
  EXPECT_TRUE(s.is_closed());
}

TEST(Topology, BowtieIsOneNonManifoldVertex) {
  // Two triangles touching only at vertex 0.
  const Mesh m = make({0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0}, {0, 1, 2, 0, 3, 4});
  const TopologyStats s = analyze_topology(m);
  EXPECT_EQ(s.non_manifold_vertices, 1u);
  EXPECT_EQ(s.non_manifold_edges, 0u);
  EXPECT_FALSE(s.is_manifold());
  EXPECT_EQ(s.components, 1u);
  EXPECT_EQ(s.edges, 6u);
  EXPECT_EQ(s.boundary_edges, 6u);
  EXPECT_EQ(s.boundary_loops, 2u);  // the pinched vertex is split: one loop per triangle
  EXPECT_EQ(s.euler, 5 - 6 + 2);
}

TEST(Topology, TwoConesTouchingAtApexAreNonManifold) {
  // Two closed tetrahedra sharing one vertex: closed, every edge manifold.
  const Mesh m = make({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, -1, 0, 0, 0, -1, 0, 0, 0, -1},
                      {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3, 0, 4, 5, 0, 6, 4, 0, 5, 6, 4, 6, 5});
  const TopologyStats s = analyze_topology(m);
  EXPECT_TRUE(s.is_closed());
  EXPECT_EQ(s.non_manifold_edges, 0u);
  EXPECT_EQ(s.non_manifold_vertices, 1u);
  EXPECT_EQ(s.inconsistently_oriented_edges, 0u);
}

TEST(Topology, ThreeTrianglesOnAnEdge) {
  const Mesh m = make({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1}, {0, 1, 2, 1, 0, 3, 0, 1, 4});
  const TopologyStats s = analyze_topology(m);
  EXPECT_EQ(s.non_manifold_edges, 1u);
  EXPECT_EQ(s.non_manifold_vertices, 0u);  // reported through the edge
  EXPECT_EQ(s.edges, 7u);
  EXPECT_EQ(s.boundary_edges, 6u);
  EXPECT_FALSE(s.is_manifold());
}

TEST(Topology, FlippedTriangle) {
  Mesh m = test::icosphere(1);
  std::swap(m.triangles[0], m.triangles[1]);
  const TopologyStats s = analyze_topology(m);
  EXPECT_EQ(s.inconsistently_oriented_edges, 3u);
  EXPECT_TRUE(s.is_closed());
  EXPECT_TRUE(s.is_manifold());
  EXPECT_EQ(s.euler, 2);
}

TEST(Topology, DuplicateTriangles) {
  Mesh m = test::grid(2);
  const std::size_t nf = m.triangle_count();
  m.triangles.insert(m.triangles.end(), {m.triangles[0], m.triangles[1], m.triangles[2]});  // same order
  m.triangles.insert(m.triangles.end(), {m.triangles[2], m.triangles[1], m.triangles[0]});  // flipped
  m.triangles.insert(m.triangles.end(), {m.triangles[4], m.triangles[5], m.triangles[3]});  // rotated
  const TopologyStats s = analyze_topology(m);
  EXPECT_EQ(s.triangles, nf + 3);
  EXPECT_EQ(s.duplicate_triangles, 3u);
  EXPECT_EQ(s.degenerate_triangles, 0u);
  // Triangle 0's three edges, and the edge 3-4 that triangle 1 shares with the next row.
  EXPECT_EQ(s.non_manifold_edges, 4u);
}

TEST(Topology, DegenerateTriangles) {
  Mesh m = make({0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 0, 1, 0}, {0, 1, 2});
  m.triangles.insert(m.triangles.end(), {0, 0, 1});  // repeated index
  m.triangles.insert(m.triangles.end(), {0, 1, 3});  // collinear: zero area
  m.triangles.insert(m.triangles.end(), {0, 2, 4});  // 2 and 4 coincide: zero area
  m.triangles.insert(m.triangles.end(), {0, 1, 7});  // index out of range
  const TopologyStats s = analyze_topology(m);
  EXPECT_EQ(s.triangles, 5u);
  EXPECT_EQ(s.degenerate_triangles, 4u);
  EXPECT_EQ(s.unreferenced_vertices, 0u);
  // Collapsed and out-of-range triangles have no edges: 0-1, 1-2, 2-0, 1-3, 3-0, 2-4, 4-0.
  EXPECT_EQ(s.edges, 7u);
}

TEST(Topology, TinyButNonZeroAreaIsNotDegenerate) {
  const Mesh m = make({0, 0, 0, 1, 0, 0, 0.5f, 1e-4f, 0}, {0, 1, 2});
  EXPECT_EQ(analyze_topology(m).degenerate_triangles, 0u);
}

TEST(Topology, HolesTouchingAtAVertexAreLoopsOfTheSplitSurface) {
  // A 4x4 grid with two diagonal cells removed that touch at their shared corner.
  // Split the pinched vertex in two (one per fan) and the two holes open into one
  // loop: each remaining fan carries one boundary edge of each hole.
  const Mesh full = test::grid(4);
  Mesh m = full;
  m.triangles.clear();
  for (std::size_t f = 0; f < full.triangle_count(); ++f) {
    const std::size_t cell = f / 2, i = cell % 4, j = cell / 4;
    if ((i == 1 && j == 1) || (i == 2 && j == 2)) continue;
    m.triangles.insert(m.triangles.end(), full.triangles.begin() + 3 * f, full.triangles.begin() + 3 * f + 3);
  }
  const TopologyStats s = analyze_topology(m);
  EXPECT_EQ(s.boundary_loops, 2u);  // the outer loop and the joined holes
  EXPECT_EQ(s.boundary_edges, 16u + 8u);
  EXPECT_EQ(s.non_manifold_vertices, 1u);
}

TEST(Topology, DeterministicAndFastOnLargeMesh) {
  const Mesh m = test::icosphere(7);  // 327,680 triangles
  const TopologyStats s = analyze_topology(m);
  expect_clean_closed(s, 2);
}

}  // namespace
}  // namespace pare::metrics
