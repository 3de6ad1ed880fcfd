// The closest-point primitive and the BVH: known answers drawn by hand, and
// bitwise agreement with the brute-force scan (same distance, same triangle,
// ties to the smaller index) on meshes with shared edges, slivers and
// degenerate triangles.
#include "pare/metrics/bvh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "common/shapes.h"

namespace pare::metrics {
namespace {

// Deterministic uniform doubles (no std:: distributions: their output is
// implementation-defined).
class Rng {
 public:
  explicit Rng(std::uint32_t seed) : gen_(seed) {}
  double uniform(double lo, double hi) { return lo + (hi - lo) * (double(gen_() >> 5) * 0x1p-27); }

 private:
  std::mt19937 gen_;
};

Mesh random_soup(int triangles, std::uint32_t seed, double extent = 1.0) {
  Rng rng(seed);
  Mesh m;
  for (int t = 0; t < triangles; ++t) {
    const double cx = rng.uniform(-extent, extent), cy = rng.uniform(-extent, extent),
                 cz = rng.uniform(-extent, extent);
    for (int v = 0; v < 3; ++v) {
      m.positions.push_back(float(cx + rng.uniform(-0.3, 0.3)));
      m.positions.push_back(float(cy + rng.uniform(-0.3, 0.3)));
      m.positions.push_back(float(cz + rng.uniform(-0.3, 0.3)));
      m.triangles.push_back(VertexIndex(3 * t + v));
    }
  }
  return m;
}

void expect_same_as_brute_force(const Mesh& m, const std::vector<double>& points) {
  const TriangleBvh bvh(m);
  ASSERT_EQ(bvh.triangle_count(), m.triangle_count());
  std::uint32_t hint = TriangleBvh::kNoHint;
  for (std::size_t i = 0; i + 2 < points.size(); i += 3) {
    const double* p = &points[i];
    const ClosestHit want = closest_brute_force(m, p);
    const ClosestHit got = bvh.closest(p, hint);
    ASSERT_EQ(got.distance_squared, want.distance_squared) << "point " << i / 3;
    ASSERT_EQ(got.triangle, want.triangle) << "point " << i / 3;
    // A hint changes speed only: a stale, a fresh and no hint give the same.
    const ClosestHit cold = bvh.closest(p);
    ASSERT_EQ(cold.triangle, want.triangle);
    ASSERT_EQ(cold.distance_squared, want.distance_squared);
    const ClosestHit other = bvh.closest(p, static_cast<std::uint32_t>((i / 3 * 7919) % m.triangle_count()));
    ASSERT_EQ(other.triangle, want.triangle);
    ASSERT_EQ(other.distance_squared, want.distance_squared);
    hint = got.slot;
  }
}

// Points near the mesh (around its vertices and inside its box) and far away.
std::vector<double> probe_points(const Mesh& m, int count, std::uint32_t seed) {
  Rng rng(seed);
  std::vector<double> pts;
  const Bounds b = compute_bounds(m.positions);
  const double d = b.diagonal();
  for (int i = 0; i < count; ++i) {
    const std::size_t v = static_cast<std::size_t>(rng.uniform(0, double(m.vertex_count()))) % m.vertex_count();
    const double r = (i % 3 == 0) ? 0.0 : (i % 3 == 1 ? 0.01 : 0.3) * d;
    for (int k = 0; k < 3; ++k) pts.push_back(m.positions[3 * v + k] + rng.uniform(-r, r));
  }
  for (int i = 0; i < count / 4; ++i)
    for (int k = 0; k < 3; ++k) pts.push_back(rng.uniform(b.min[k] - 3 * d, b.max[k] + 3 * d));
  return pts;
}

TEST(ClosestPointOnTriangle, KnownAnswers) {
  const double a[3] = {0, 0, 0}, b[3] = {2, 0, 0}, c[3] = {0, 2, 0};
  double q[3];
  const double above[3] = {0.5, 0.5, 3};  // over the interior: straight down
  EXPECT_DOUBLE_EQ(closest_point_on_triangle(above, a, b, c, q), 9.0);
  EXPECT_DOUBLE_EQ(q[0], 0.5);
  EXPECT_DOUBLE_EQ(q[1], 0.5);
  EXPECT_DOUBLE_EQ(q[2], 0.0);
  const double past_a[3] = {-1, -1, 0};  // vertex region of a
  EXPECT_DOUBLE_EQ(closest_point_on_triangle(past_a, a, b, c, q), 2.0);
  EXPECT_DOUBLE_EQ(q[0], 0.0);
  const double past_bc[3] = {2, 2, 1};  // edge region of b-c: closest (1, 1, 0)
  EXPECT_DOUBLE_EQ(closest_point_on_triangle(past_bc, a, b, c, q), 3.0);
  EXPECT_DOUBLE_EQ(q[0], 1.0);
  EXPECT_DOUBLE_EQ(q[1], 1.0);
  const double below_ab[3] = {1, -2, -2};  // edge region of a-b: closest (1, 0, 0)
  EXPECT_DOUBLE_EQ(closest_point_on_triangle(below_ab, a, b, c, q), 8.0);
  const double on[3] = {0.25, 1.0, 0};
  EXPECT_EQ(closest_point_on_triangle(on, a, b, c, nullptr), 0.0);
}

TEST(ClosestPointOnTriangle, DegenerateTriangles) {
  // Collinear corners: the triangle is the segment from (0,0,0) to (4,0,0).
  const double a[3] = {0, 0, 0}, b[3] = {4, 0, 0}, m[3] = {1, 0, 0};
  const double p[3] = {2, 3, 0};
  EXPECT_DOUBLE_EQ(closest_point_on_triangle(p, a, m, b, nullptr), 9.0);
  const double beyond[3] = {6, 0, 0};
  EXPECT_DOUBLE_EQ(closest_point_on_triangle(beyond, a, b, m, nullptr), 4.0);
  // All three corners at one point.
  const double z[3] = {1, 1, 1}, p2[3] = {1, 1, 4};
  double q[3];
  EXPECT_DOUBLE_EQ(closest_point_on_triangle(p2, z, z, z, q), 9.0);
  EXPECT_EQ(q[2], 1.0);
}

TEST(ClosestPointOnTriangle, SliverFallsBackToEdges) {
  // A needle: 1e-7 wide, 10 long. The point is beside the long edge.
  const double a[3] = {0, 0, 0}, b[3] = {10, 0, 0}, c[3] = {5, 1e-7, 0};
  const double p[3] = {5, -1, 0};
  EXPECT_NEAR(closest_point_on_triangle(p, a, b, c, nullptr), 1.0, 1e-12);
}

TEST(TriangleBvh, EmptyMesh) {
  const TriangleBvh bvh(Mesh{});
  const double p[3] = {0, 0, 0};
  const ClosestHit h = bvh.closest(p);
  EXPECT_TRUE(std::isinf(h.distance_squared));
  EXPECT_EQ(h.triangle, 0xFFFFFFFFu);
  EXPECT_EQ(bvh.triangle_count(), 0u);
}

// 1..13 triangles: the root as a leaf, partial last leaves, nodes with two
// to four children.
TEST(TriangleBvh, TinyMeshesMatchBruteForce) {
  for (int n = 1; n <= 13; ++n) {
    const Mesh m = random_soup(n, 100 + n);
    expect_same_as_brute_force(m, probe_points(m, 200, 7 + n));
  }
}

TEST(TriangleBvh, RandomSoupMatchesBruteForce) {
  const Mesh m = random_soup(3000, 42, 5.0);
  const TriangleBvh bvh(m);
  EXPECT_GT(bvh.node_count(), 0u);
  EXPECT_GE(bvh.depth(), 5);
  expect_same_as_brute_force(m, probe_points(m, 3000, 43));
}

// Connected surfaces: points on vertices and edges are at the same distance
// from several triangles, so the tie rule is exercised.
TEST(TriangleBvh, SharedEdgesTieToSmallerIndex) {
  const Mesh m = test::icosphere(3);
  std::vector<double> pts;
  for (std::size_t v = 0; v < m.vertex_count(); ++v)
    for (int k = 0; k < 3; ++k) pts.push_back(m.positions[3 * v + k]);
  for (std::size_t f = 0; f < m.triangle_count(); ++f) {  // edge midpoints, pushed outwards
    const float* a = &m.positions[3 * std::size_t{m.triangles[3 * f]}];
    const float* b = &m.positions[3 * std::size_t{m.triangles[3 * f + 1]}];
    for (int k = 0; k < 3; ++k) pts.push_back(0.5 * (double(a[k]) + b[k]) * 1.2);
  }
  expect_same_as_brute_force(m, pts);
  // The centre is equally far from many triangles.
  const double centre[3] = {0, 0, 0};
  const TriangleBvh bvh(m);
  EXPECT_EQ(bvh.closest(centre).triangle, closest_brute_force(m, centre).triangle);
}

TEST(TriangleBvh, DegenerateAndDuplicateTrianglesMatchBruteForce) {
  Mesh m = test::grid(12);
  // A collapsed triangle, a zero-area one, a sliver and a duplicate, on top.
  const auto nv = static_cast<VertexIndex>(m.vertex_count());
  m.positions.insert(m.positions.end(), {0.5f, 0.5f, 0.1f, 0.6f, 0.5f, 0.1f, 0.7f, 0.5f, 0.1f, 0.3f, 0.3f, -0.2f, 0.9f,
                                         0.3f, -0.2f, 0.6f, 0.3000001f, -0.2f});
  m.triangles.insert(m.triangles.end(),
                     {nv, nv, nv + 1, nv, nv + 1, nv + 2, nv + 3, nv + 4, nv + 5, 0, 1, 14, 0, 1, 14});
  expect_same_as_brute_force(m, probe_points(m, 2000, 5));
}

TEST(TriangleBvh, LargeMeshBuiltInParallelMatchesBruteForce) {
  Mesh m = test::uv_sphere(130, 140);  // ~36k triangles: above the parallel-build threshold
  test::jitter_radial(m, 0.01f, 3);
  ASSERT_GT(m.triangle_count(), 32768u);
  expect_same_as_brute_force(m, probe_points(m, 300, 11));
}

TEST(TriangleBvh, FarFromOriginMatchesBruteForce) {
  // Large coordinates with small features: the pruning margin must scale.
  Mesh m = random_soup(500, 9, 0.01);
  for (float& x : m.positions) x += 40000.0f;
  expect_same_as_brute_force(m, probe_points(m, 1000, 10));
}

}  // namespace
}  // namespace pare::metrics
