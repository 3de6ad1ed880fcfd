// The prepared triangle behind Klein's attached points and the new edges'
// distance: it must give the distance of the Voronoi-region reference for any
// point, inside or outside, and for slivers and zero-area triangles too; and
// its plane distance, with which a search passes triangles over, must never
// exceed that distance, or a nearest triangle would be skipped.
#include <gtest/gtest.h>

#include <random>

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
