// The prepared triangle behind Klein's attached points and the new edges'
// distance: it must give the distance of the Voronoi-region reference for any
// point, inside or outside, and for slivers and zero-area triangles too; and
// its plane distance, with which a search passes triangles over, must never
// exceed that distance, or a nearest triangle would be skipped.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "geometry.h"

namespace pare::engine {
namespace {

void expect_matches_reference(Vec3 a, Vec3 b, Vec3 c, std::mt19937& rng, int points) {
  const PreparedTriangle t(a, b, c);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int i = 0; i < points; ++i) {
    const Vec3 q{u(rng), u(rng), u(rng)};
    const double want = distance2_to_triangle(q, a, b, c);
    const double got = t.distance2(q);
    ASSERT_NEAR(got, want, 1e-9 * (1.0 + want)) << "point " << i;
    ASSERT_LE(t.plane2(q), want + 1e-9 * (1.0 + want)) << "point " << i;
  }
}

TEST(PreparedTriangle, DistanceMatchesTheRegionsReference) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 200; ++k)
    expect_matches_reference({u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, rng, 200);
}

TEST(PreparedTriangle, SliversAndZeroAreaTrianglesFallBackExactly) {
  std::mt19937 rng(12);
  // Two coincident corners (Marching Cubes' zero-area triangles), three in a
  // line, a needle and all three corners at one point.
  expect_matches_reference({0, 0, 0}, {1, 0, 0}, {1, 0, 0}, rng, 500);
  expect_matches_reference({0, 0, 0}, {1, 1, 1}, {2, 2, 2}, rng, 500);
  expect_matches_reference({0, 0, 0}, {1, 0, 0}, {0.5, 1e-9, 0}, rng, 500);
  expect_matches_reference({0.3, 0.3, 0.3}, {0.3, 0.3, 0.3}, {0.3, 0.3, 0.3}, rng, 500);
}

// The nearest of a fine grid of points on the triangle: an independent
// reference, within the grid's spacing of the true distance.
double grid_distance2(Vec3 q, Vec3 a, Vec3 b, Vec3 c, int steps) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= steps; ++i)
    for (int j = 0; i + j <= steps; ++j)
      best = std::min(best, length2(q - (a + (b - a) * (double(i) / steps) + (c - a) * (double(j) / steps))));
  return best;
}

// Marching Cubes makes triangles whose corners are in a line; Ericson's
// regions alone gave one in eight of them too large a distance for some
// point (up to 240 times the squared distance).
TEST(DistanceToTriangle, IsTheNearestPointOfTheTriangleAlsoInALine) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  constexpr int kSteps = 300;
  for (int k = 0; k < 60; ++k) {
    const Vec3 a{u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng)};
    Vec3 c{u(rng), u(rng), u(rng)};
    if (k % 3 == 1) c = a + (b - a) * 0.3;  // in a line, c between
    if (k % 3 == 2) c = a + (b - a) * 1.7;  // in a line, b between
    const double reach = std::max({length(b - a), length(c - a), length(c - b)}) * 2.0 / kSteps;
    for (int i = 0; i < 20; ++i) {
      const Vec3 q{2 * u(rng), 2 * u(rng), 2 * u(rng)};
      const double want = grid_distance2(q, a, b, c, kSteps);
      const double got = distance2_to_triangle(q, a, b, c);
      // The grid's nearest point is at most `reach` from the true nearest.
      ASSERT_LE(got, want + 1e-12) << "triangle " << k << " point " << i;
      ASSERT_GE(std::sqrt(got), std::sqrt(want) - reach) << "triangle " << k << " point " << i;
    }
  }
}

// closer(): the batch over many points, against distance2() one by one,
// whatever the batch's length (vector or not); a point moves to a triangle
// only when strictly nearer, so an exact tie keeps the lowest index.
TEST(PreparedTriangle, CloserMatchesDistanceForEveryPointOfABatch) {
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t count : {1u, 3u, 4u, 8u, 13u}) {
    std::vector<Vec3> tri;
    for (int i = 0; i < 5; ++i) tri.push_back({u(rng), u(rng), u(rng)});
    tri.push_back(tri[0] + (tri[1] - tri[0]) * 0.5);  // (0, 1, 5): zero area
    const std::vector<PreparedTriangle> set = {PreparedTriangle(tri[0], tri[1], tri[2]),
                                               PreparedTriangle(tri[0], tri[1], tri[5]),
                                               PreparedTriangle(tri[2], tri[3], tri[4])};
    std::vector<double> xs(count), ys(count), zs(count);
    for (std::size_t j = 0; j < count; ++j) {
      xs[j] = 2 * u(rng);
      ys[j] = 2 * u(rng);
      zs[j] = 2 * u(rng);
    }
    std::vector<double> best(count, std::numeric_limits<double>::infinity());
    std::vector<std::uint64_t> nearest(count, 99);
    for (std::size_t i = 0; i < set.size(); ++i)
      set[i].closer(i, xs.data(), ys.data(), zs.data(), count, best.data(), nearest.data());
    for (std::size_t j = 0; j < count; ++j) {
      const Vec3 q{xs[j], ys[j], zs[j]};
      double want = std::numeric_limits<double>::infinity();
      for (const PreparedTriangle& t : set) want = std::min(want, t.distance2(q));
      EXPECT_NEAR(best[j], want, 1e-9 * (1 + want)) << count << " points, point " << j;
      // note: two triangles sharing the nearest edge tie but for rounding,
      // so the triangle named is one at the least distance, not the first.
      ASSERT_LT(nearest[j], set.size()) << count << " points, point " << j;
      EXPECT_NEAR(set[nearest[j]].distance2(q), want, 1e-9 * (1 + want)) << count << " points, point " << j;
    }
  }
  // A point on the edge two triangles share is as near to both: the first keeps it.
  const PreparedTriangle t0({0, 0, 0}, {1, 0, 0}, {0, 1, 0}), t1({1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  double x = 0.5, y = 0.5, z = 0.25, best = std::numeric_limits<double>::infinity();
  std::uint64_t nearest = 99;
  t0.closer(0, &x, &y, &z, 1, &best, &nearest);
  t1.closer(1, &x, &y, &z, 1, &best, &nearest);
  EXPECT_EQ(nearest, 0u);
  EXPECT_DOUBLE_EQ(best, 0.0625);
}

TEST(PreparedTriangle, PointsOverTheInsideAreAtTheirHeight) {
  const PreparedTriangle t({0, 0, 0}, {2, 0, 0}, {0, 2, 0});
  EXPECT_DOUBLE_EQ(t.distance2({0.5, 0.5, 0.25}), 0.0625);
  EXPECT_DOUBLE_EQ(t.plane2({0.5, 0.5, -0.25}), 0.0625);
  // Outside over the hypotenuse: the edge is nearer than the plane says.
  EXPECT_DOUBLE_EQ(t.plane2({2, 2, 0}), 0.0);
  EXPECT_DOUBLE_EQ(t.distance2({2, 2, 0}), 2.0);
}

}  // namespace
}  // namespace pare::engine
