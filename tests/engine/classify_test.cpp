// Section 3.3: one hand-made mesh per class.
#include <gtest/gtest.h>

#include "common/shapes.h"
#include "engine_fixtures.h"

using namespace pare;
using engine::VertexClass;

namespace {

std::vector<std::array<float, 3>> hexagon(float r = 1.0f, float z = 0.0f) {
  std::vector<std::array<float, 3>> ring;
  for (int i = 0; i < 6; ++i) {
    const double a = i * 3.14159265358979 / 3.0;
    ring.push_back({float(r * std::cos(a)), float(r * std::sin(a)), z});
  }
  return ring;
}

VertexClass class_of(const Mesh& m, VertexIndex v, double feature_angle = 60) {
  engine::Parameters p;
  p.feature_angle = feature_angle;
  return engine::classify_vertices(test::input_of(m), p)[v];
}

}  // namespace

TEST(Classify, FlatClosedFanIsSimple) {
  const Mesh m = test::make_fan(hexagon(), {0, 0, 0}, true);
  EXPECT_EQ(class_of(m, 0), VertexClass::Simple);
}

TEST(Classify, SlightlyRaisedCentreIsStillSimple) {
  const Mesh m = test::make_fan(hexagon(), {0, 0, 0.2f}, true);
  EXPECT_EQ(class_of(m, 0), VertexClass::Simple);
}

TEST(Classify, FoldedCreaseIsInteriorEdge) {
  // A fan folded 90 degrees along the line y = 0: loop vertices with y > 0 rise.
  std::vector<std::array<float, 3>> ring = {{1, 0, 0},  {0.5f, 0, 0.866f},   {-0.5f, 0, 0.866f},
                                            {-1, 0, 0}, {-0.5f, -0.866f, 0}, {0.5f, -0.866f, 0}};
  const Mesh m = test::make_fan(ring, {0, 0, 0}, true);
  EXPECT_EQ(class_of(m, 0), VertexClass::InteriorEdge);
  // Above the dihedral angle the crease is no feature at all.
  EXPECT_EQ(class_of(m, 0, 100), VertexClass::Simple);
}

TEST(Classify, CubeCornerIsCorner) {
  const Mesh m = test::cube(2);
  // The cube's 8 corners have three feature edges each; edge midpoints two; face centres none.
  const auto cls = engine::classify_vertices(test::input_of(m), engine::Parameters{});
  int corners = 0, edges = 0, simple = 0;
  for (VertexClass c : cls) {
    corners += c == VertexClass::Corner;
    edges += c == VertexClass::InteriorEdge;
    simple += c == VertexClass::Simple;
  }
  EXPECT_EQ(corners, 8);
  EXPECT_EQ(edges, 12);
  EXPECT_EQ(simple, 6);
}

TEST(Classify, OpenDiskEdgeIsBoundary) {
  const Mesh m = test::make_fan(hexagon(), {0, 0, 0}, false);
  EXPECT_EQ(class_of(m, 0), VertexClass::Boundary);
  // Every rim vertex of the open fan is on the boundary as well (or a lone corner: COMPLEX).
  const auto cls = engine::classify_vertices(test::input_of(m), engine::Parameters{});
  EXPECT_EQ(cls[2], VertexClass::Boundary);
  EXPECT_EQ(cls[1], VertexClass::Complex);  // a single triangle's corner has nothing to retriangulate
}

TEST(Classify, BowtieIsComplex) {
  // Two fans meeting at vertex 0 only.
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0, 0, 1, 0, 0, -1, 0};
  m.triangles = {0, 1, 2, 0, 2, 5, 0, 3, 4, 0, 4, 6};
  EXPECT_EQ(class_of(m, 0), VertexClass::Complex);
}

TEST(Classify, EdgeWithThreeTrianglesIsComplex) {
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1};
  m.triangles = {0, 1, 2, 1, 0, 3, 0, 1, 4};
  EXPECT_EQ(class_of(m, 0), VertexClass::Complex);
  EXPECT_EQ(class_of(m, 1), VertexClass::Complex);
}

// Marching Cubes makes zero-area triangles where a voxel equals the iso
// value; a vertex that touches one must stay removable, or every such
// triangle would reach the output (Schroeder's vtkDecimate calls a vertex
// COMPLEX only when its whole fan has no area).
TEST(Classify, ZeroAreaTriangleInTheFanDoesNotMakeComplex) {
  Mesh m = test::make_fan(hexagon(), {0, 0, 0}, true);
  m.positions[3 * 2 + 0] = m.positions[3 * 1 + 0];  // loop vertex 2 on top of vertex 1: zero-area triangle
  m.positions[3 * 2 + 1] = m.positions[3 * 1 + 1];
  EXPECT_EQ(class_of(m, 0), VertexClass::Simple);
  // Nor at a low feature angle: a zero-area triangle has no normal, so its
  // edges are never feature edges.
  EXPECT_EQ(class_of(m, 0, 1.0), VertexClass::Simple);
}

TEST(Classify, CentreOnALoopVertexIsSimple) {
  // A zero-length edge: the centre coincides with one of its neighbours, so
  // two of its triangles have no area.
  Mesh m = test::make_fan(hexagon(), {0, 0, 0}, true);
  m.positions[0] = m.positions[3 * 1 + 0];
  m.positions[1] = m.positions[3 * 1 + 1];
  EXPECT_EQ(class_of(m, 0), VertexClass::Simple);
}

TEST(Classify, FanWithNoAreaIsComplex) {
  Mesh m = test::make_fan(hexagon(), {0, 0, 0}, true);
  for (std::size_t i = 0; i < m.positions.size(); i += 3) m.positions[i + 1] = 0.0f;  // everything on a line
  EXPECT_EQ(class_of(m, 0), VertexClass::Complex);
}
