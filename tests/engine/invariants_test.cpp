// Invariants decimation must hold on any input (3.6: never change topology):
// Euler characteristic, boundary loops, components, manifoldness, no
// degenerate, duplicate or flipped triangles, locked vertices untouched,
// identical output on a rerun.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <functional>
#include <random>

#include "common/shapes.h"
#include "engine_fixtures.h"
#include "pare/io/mesh_io.h"

using namespace pare;

namespace {

engine::Parameters target_params(const Mesh& m, double ratio, bool normal = true) {
  engine::ParameterSpec spec;
  spec.ratio = ratio;
  spec.normal_criterion = normal;
  return engine::resolve(spec, compute_bounds(m.positions).diagonal(), m.triangle_count());
}

void expect_same_topology(const Mesh& in, const Mesh& out, const std::string& what) {
  const auto a = metrics::analyze_topology(in);
  const auto b = metrics::analyze_topology(out);
  EXPECT_EQ(a.euler, b.euler) << what;
  EXPECT_EQ(a.boundary_loops, b.boundary_loops) << what;
  EXPECT_EQ(a.components, b.components) << what;
  if (a.non_manifold_edges == 0) {
    EXPECT_EQ(b.non_manifold_edges, 0u) << what;
  }
  if (a.non_manifold_vertices == 0) {
    EXPECT_EQ(b.non_manifold_vertices, 0u) << what;
  }
  if (a.inconsistently_oriented_edges == 0) {
    EXPECT_EQ(b.inconsistently_oriented_edges, 0u) << what;
  }
  EXPECT_EQ(b.degenerate_triangles, a.degenerate_triangles > 0 ? b.degenerate_triangles : 0u) << what;
  EXPECT_EQ(b.duplicate_triangles, 0u) << what;
}

struct Shape {
  const char* name;
  std::function<Mesh()> make;
};

const Shape kShapes[] = {
    {"icosphere", [] { return test::icosphere(5); }},
    {"jittered_sphere",
     [] {
       Mesh m = test::icosphere(5);
       test::jitter_radial(m, 0.01f, 7);
       return m;
     }},
    {"uv_sphere", [] { return test::uv_sphere(60, 120); }},
    {"torus", [] { return test::torus(120, 48); }},
    {"grid", [] { return test::grid(80); }},
    {"grid_with_hole", [] { return test::grid_with_hole(80, 20); }},
    {"cube", [] { return test::cube(24); }},
};

class Invariants : public ::testing::TestWithParam<std::tuple<int, double, bool>> {};

}  // namespace

TEST_P(Invariants, TopologyKeptAndNothingFlips) {
  const auto [shape, ratio, normal] = GetParam();
  const Mesh in = kShapes[shape].make();
  const engine::Output o = engine::decimate(test::input_of(in), target_params(in, ratio, normal));
  const Mesh out = test::mesh_of(o);
  const std::string what = std::string(kShapes[shape].name) + " at " + std::to_string(ratio);
  expect_same_topology(in, out, what);
  EXPECT_LT(out.triangle_count(), in.triangle_count()) << what;
  // Closed shapes keep their volume sign and most of their volume: a fold or
  // flipped triangle would show as lost volume.
  if (metrics::analyze_topology(in).is_closed()) {
    const double v0 = test::signed_volume(in), v1 = test::signed_volume(out);
    EXPECT_GT(v1, 0.9 * v0) << what;
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, Invariants,
                         ::testing::Combine(::testing::Range(0, int(std::size(kShapes))), ::testing::Values(2.0, 8.5),
                                            ::testing::Bool()));

TEST(Invariants, TargetRatioIsReachedOnSmoothShapes) {
  for (int s : {0, 1, 3}) {
    const Mesh in = kShapes[s].make();
    const engine::Output o = engine::decimate(test::input_of(in), target_params(in, 8.5));
    EXPECT_TRUE(o.stats.target_met) << kShapes[s].name;
    EXPECT_LE(o.triangles.size() / 3, std::size_t(double(in.triangle_count()) / 8.5) + 1) << kShapes[s].name;
  }
}

TEST(Invariants, LockedVerticesAreNeverRemovedOrMoved) {
  Mesh in = test::icosphere(5);
  test::jitter_radial(in, 0.005f, 3);
  std::vector<std::uint8_t> locked(in.vertex_count(), 0);
  std::mt19937 rng(11);
  for (auto& l : locked) l = (rng() % 5) == 0;
  const engine::Output o = engine::decimate(test::input_of(in, &locked), target_params(in, 8.5));
  std::size_t checked = 0;
  for (std::size_t v = 0; v < in.vertex_count(); ++v) {
    if (!locked[v]) continue;
    ASSERT_NE(o.vertex_map[v], kInvalidVertex) << "locked vertex " << v << " removed";
    for (int k = 0; k < 3; ++k) EXPECT_EQ(o.positions[3 * o.vertex_map[v] + k], in.positions[3 * v + k]);
    ++checked;
  }
  EXPECT_GT(checked, in.vertex_count() / 10);
  // Unlocked vertices still went: locks do not stall the rest.
  EXPECT_LT(o.positions.size() / 3, in.vertex_count() / 2);
}

TEST(Invariants, SameInputSameBytes) {
  Mesh in = test::torus(100, 40);
  test::jitter_radial(in, 0.01f, 5);
  const auto p = target_params(in, 8.5);
  const engine::Output a = engine::decimate(test::input_of(in), p);
  const engine::Output b = engine::decimate(test::input_of(in), p);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.vertex_map, b.vertex_map);
}

TEST(Invariants, FixedThresholdModeRespectsItsDistance) {
  // A flat grid loses almost everything at any threshold; a sphere of radius 1
  // at a 1e-4 threshold can lose nearly nothing.
  Mesh flat = test::grid(40);
  engine::Parameters p;
  p.distance_to_plane = p.distance_to_edge = 1e-6;
  p.iterations = 20;
  EXPECT_LT(engine::decimate(test::input_of(flat), p).triangles.size() / 3, flat.triangle_count() / 10);
  Mesh round = test::icosphere(4);
  p.distance_to_plane = p.distance_to_edge = 1e-4;
  const auto o = engine::decimate(test::input_of(round), p);
  EXPECT_EQ(o.triangles.size() / 3, round.triangle_count());
}

// 3.6 special cases.
TEST(SpecialCases, TetrahedronStays) {
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.triangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  engine::Parameters p = test::permissive();
  p.target_triangles = 1;
  p.max_error = 1e9;
  const auto o = engine::decimate(test::input_of(m), p);
  EXPECT_EQ(o.triangles.size() / 3, 4u);
}

TEST(SpecialCases, OctahedronBottomsOutAtATetrahedron) {
  Mesh m;
  m.positions = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
  m.triangles = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  engine::Parameters p = test::permissive();
  p.iterations = 10;
  // note: the octahedron's faces meet at 70.5 degrees between normals; above
  // the feature angle every vertex would be a CORNER and nothing could go.
  p.feature_angle = 80;
  const auto o = engine::decimate(test::input_of(m), p);
  const Mesh out = test::mesh_of(o);
  EXPECT_EQ(out.triangle_count(), 4u);
  expect_same_topology(m, out, "octahedron");
}

TEST(SpecialCases, ThreeVertexHoleDoesNotCollapse) {
  // An octahedron without one face: a hole bounded by three vertices.
  Mesh m;
  m.positions = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
  m.triangles = {2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  engine::Parameters p = test::permissive();
  p.iterations = 10;
  p.feature_angle = 80;  // see OctahedronBottomsOutAtATetrahedron
  const Mesh out = test::mesh_of(engine::decimate(test::input_of(m), p));
  expect_same_topology(m, out, "holed octahedron");
  EXPECT_EQ(metrics::analyze_topology(out).boundary_loops, 1u);
  // Something must have gone, or the test proves nothing; the hole's three
  // vertices and at least one other must stay.
  EXPECT_LT(out.triangle_count(), m.triangle_count());
  EXPECT_GE(out.vertex_count(), 4u);
}

TEST(SpecialCases, TorusStaysATorusWhenDecimatedToTheBone) {
  const Mesh m = test::torus(60, 24);
  engine::Parameters p = test::permissive();
  p.target_triangles = 1;
  p.max_error = 1e9;
  p.initial_error = 1e9;
  const Mesh out = test::mesh_of(engine::decimate(test::input_of(m), p));
  expect_same_topology(m, out, "torus");
  EXPECT_LT(out.triangle_count(), 200u);
}

TEST(SpecialCases, SphereDecimatedToTheBoneStaysASphere) {
  const Mesh m = test::icosphere(4);
  engine::Parameters p = test::permissive();
  p.target_triangles = 1;
  p.max_error = 1e9;
  p.initial_error = 1e9;
  const Mesh out = test::mesh_of(engine::decimate(test::input_of(m), p));
  expect_same_topology(m, out, "sphere");
  EXPECT_LE(out.triangle_count(), 40u);
}

TEST(SpecialCases, NonManifoldInputIsLeftAroundItsDefects) {
  // Two icospheres sharing one vertex (a bowtie at that vertex) stay two
  // components joined there, with nothing else broken.
  Mesh a = test::icosphere(3), b = test::icosphere(3);
  const VertexIndex na = VertexIndex(a.vertex_count());
  for (std::size_t i = 0; i < b.positions.size(); i += 3) b.positions[i] += 2.0f;  // touching at x = 1
  Mesh m = a;
  // Find a's vertex with the largest x and b's with the smallest x; weld b's onto a's.
  VertexIndex va = 0, vb = 0;
  for (VertexIndex v = 0; v < a.vertex_count(); ++v)
    if (a.positions[3 * v] > a.positions[3 * va]) va = v;
  for (VertexIndex v = 0; v < b.vertex_count(); ++v)
    if (b.positions[3 * v] < b.positions[3 * vb]) vb = v;
  m.positions.insert(m.positions.end(), b.positions.begin(), b.positions.end());
  for (VertexIndex i : b.triangles) m.triangles.push_back(i == vb ? va : i + na);
  const auto before = metrics::analyze_topology(m);
  ASSERT_EQ(before.non_manifold_vertices, 1u);
  const Mesh out = test::mesh_of(engine::decimate(test::input_of(m), target_params(m, 4)));
  const auto after = metrics::analyze_topology(out);
  EXPECT_EQ(after.non_manifold_vertices, 1u);
  EXPECT_EQ(after.euler, before.euler);
  EXPECT_EQ(after.components, before.components);
}
