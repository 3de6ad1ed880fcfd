// STL reading and writing: binary and ASCII, welding by exact position, the
// "binary file whose header starts with solid" trap.
#include <gtest/gtest.h>

#include <cmath>

#include "common/shapes.h"
#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;
using test::ByteWriter;

namespace {

struct Tri {
  float c[9];
};

std::string binary_stl(const std::vector<Tri>& tris, std::string_view header = "test") {
  ByteWriter w(false);
  std::string h(header);
  h.resize(80, '\0');
  w.text(h).put(static_cast<std::uint32_t>(tris.size()));
  for (const Tri& t : tris) {
    for (int k = 0; k < 3; ++k) w.put(0.0f);  // normal: ignored on read
    for (float f : t.c) w.put(f);
    w.put(std::uint16_t{0x1234});  // attribute bytes: ignored
  }
  return w.str();
}

// Two triangles sharing an edge (a unit square), and one apart.
const std::vector<Tri> kTris = {
    {{0, 0, 0, 1, 0, 0, 1, 1, 0}},
    {{0, 0, 0, 1, 1, 0, 0, 1, 0}},
    {{5, 5, 5, 6, 5, 5, 5, 6, 5}},
};

io::WriteOptions opts(io::Encoding e) {
  io::WriteOptions o;
  o.encoding = e;
  return o;
}

}  // namespace

TEST(StlRead, BinaryCornersAreWeldedByExactPositionInFirstUseOrder) {
  io::ReadInfo info;
  auto r = test::read_bytes(binary_stl(kTris), io::Format::Stl, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(info.binary);
  EXPECT_EQ(r->vertex_count(), 7u);
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3, 4, 5, 6}));
  EXPECT_EQ(info.welded_vertices, 2u);
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 5, 5, 6, 5, 5, 5, 6, 5}));
}

TEST(StlRead, NegativeZeroWeldsWithZeroButNearbyPositionsDoNot) {
  const float next = std::nextafter(1.0f, 2.0f);
  const std::vector<Tri> tris = {{{0, 0, 0, 1, 0, 0, 0, 1, 0}}, {{-0.0f, 0, -0.0f, 0, 1, 0, next, 0, 0}}};
  io::ReadInfo info;
  auto r = test::read_bytes(binary_stl(tris), io::Format::Stl, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 4u);
  EXPECT_EQ(info.welded_vertices, 2u);
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3}));
}

TEST(StlRead, TrianglesWhoseCornersWeldTogetherAreDroppedWithoutLeavingVertices) {
  const std::vector<Tri> tris = {{{0, 0, 0, 1, 0, 0, 0, 1, 0}}, {{7, 7, 7, 7, 7, 7, 8, 8, 8}}};
  io::ReadInfo info;
  auto r = test::read_bytes(binary_stl(tris), io::Format::Stl, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 3u);
  EXPECT_EQ(r->triangle_count(), 1u);
  EXPECT_EQ(info.dropped_degenerate_faces, 1u);
}

TEST(StlRead, BinaryFileWhoseHeaderStartsWithSolidIsStillBinary) {
  io::ReadInfo info;
  auto r = test::read_bytes(binary_stl(kTris, "solid exported by a CAD tool"), io::Format::Stl, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(info.binary);
  EXPECT_EQ(r->triangle_count(), 3u);
}

TEST(StlRead, AsciiWithTwoSolidsMixedCaseAndNanNormalsReads) {
  const std::string stl =
      "solid first\n"
      "  facet normal nan nan nan\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n"
      "      vertex 1 1 0\n    endloop\n  endfacet\n"
      "endsolid first\n"
      "SOLID second\n"
      "  FACET NORMAL 0 0 1\n    OUTER LOOP\n      VERTEX 0 0 0\n      VERTEX 1 1 0\n"
      "      VERTEX 0 1 0\n    ENDLOOP\n  ENDFACET\n"
      "ENDSOLID second\n";
  io::ReadInfo info;
  auto r = test::read_bytes(stl, io::Format::Stl, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_FALSE(info.binary);
  EXPECT_EQ(r->vertex_count(), 4u);
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(info.welded_vertices, 2u);
}

TEST(StlRead, AsciiLoopWithFourVerticesIsFanTriangulated) {
  const std::string stl =
      "solid q\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\n"
      "endloop\nendfacet\nendsolid q\n";
  io::ReadInfo info;
  auto r = test::read_bytes(stl, io::Format::Stl, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(info.extra_triangles_from_polygons, 1u);
}

TEST(StlRead, EmptyBinaryAndEmptySolidGiveEmptyMeshes) {
  auto b = test::read_bytes(binary_stl({}), io::Format::Stl);
  ASSERT_TRUE(b) << b.status().message();
  EXPECT_EQ(b->triangle_count(), 0u);
  auto a = test::read_bytes("solid empty\nendsolid empty\n", io::Format::Stl);
  ASSERT_TRUE(a) << a.status().message();
  EXPECT_EQ(a->triangle_count(), 0u);
}

TEST(StlWrite, BinaryRecordHoldsUnitNormalCornersAndZeroAttributeBytes) {
  Mesh m;
  m.positions = {0, 0, 0, 2, 0, 0, 0, 2, 0};
  m.triangles = {0, 1, 2};
  auto s = io::encode_mesh(m, io::Format::Stl, opts(io::Encoding::Binary));
  ASSERT_TRUE(s) << s.status().message();
  ByteWriter w(false);
  std::string header = "binary STL written by pare";
  header.resize(80, ' ');
  w.text(header).put(std::uint32_t{1});
  for (float f : {0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 2.0f, 0.0f, 0.0f, 0.0f, 2.0f, 0.0f}) w.put(f);
  w.put(std::uint16_t{0});
  EXPECT_EQ(*s, w.str());
}

TEST(StlWrite, AsciiIsExactlyThis) {
  Mesh m;
  m.positions = {0, 0, 0, 0.1f, 0, 0, 0, 1, 0};
  m.triangles = {0, 1, 2};
  auto s = io::encode_mesh(m, io::Format::Stl, opts(io::Encoding::Ascii));
  ASSERT_TRUE(s) << s.status().message();
  EXPECT_EQ(*s,
            "solid pare\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 0.1 0 0\n"
            "      vertex 0 1 0\n    endloop\n  endfacet\nendsolid pare\n");
}

TEST(StlWrite, DegenerateTriangleGetsAZeroNormal) {
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 2, 0, 0};
  m.triangles = {0, 1, 2};
  auto s = io::encode_mesh(m, io::Format::Stl, opts(io::Encoding::Ascii));
  ASSERT_TRUE(s);
  EXPECT_NE(s->find("facet normal 0 0 0\n"), std::string::npos) << *s;
}

TEST(StlWrite, BigEndianIsRefused) {
  auto s = io::encode_mesh(test::icosphere(1), io::Format::Stl, opts(io::Encoding::BinaryBigEndian));
  ASSERT_FALSE(s);
  EXPECT_EQ(s.status().code(), ErrorCode::InvalidArgument);
}

TEST(StlRoundTrip, WeldedCountIsCornersMinusDistinctPositions) {
  for (io::Encoding e : {io::Encoding::Binary, io::Encoding::Ascii}) {
    const Mesh m = test::torus(24, 12);
    auto s = io::encode_mesh(m, io::Format::Stl, opts(e));
    ASSERT_TRUE(s);
    io::ReadInfo info;
    auto r = test::read_bytes(*s, io::Format::Stl, &info);
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_EQ(r->vertex_count(), m.vertex_count());
    EXPECT_EQ(info.welded_vertices, 3 * m.triangle_count() - m.vertex_count());
    EXPECT_EQ(info.dropped_degenerate_faces, 0u);
  }
}
