// OBJ reading and writing: every face-corner form, negative indices, polygons,
// vt/vn kept only when they are one per position, vertex colours.
#include <gtest/gtest.h>

#include "common/shapes.h"
#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;

namespace {

const std::string kSquare = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

std::vector<float> floats_of(const VertexAttribute& a) {
  std::vector<float> out(a.data.size() / sizeof(float));
  std::memcpy(out.data(), a.data.data(), a.data.size());
  return out;
}

}  // namespace

TEST(ObjRead, EveryCornerFormGivesTheSameTriangles) {
  const std::string vt = "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n";
  const std::string vn = "vn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n";
  for (const std::string& f : {std::string("f 1 2 3\nf 1 3 4\n"), std::string("f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"),
                               std::string("f 1//1 2//2 3//3\nf 1//1 3//3 4//4\n"),
                               std::string("f 1/1/1 2/2/2 3/3/3\nf 1/1/1 3/3/3 4/4/4\n")}) {
    auto r = test::read_bytes(kSquare + vt + vn + f, io::Format::Obj);
    ASSERT_TRUE(r) << f << r.status().message();
    EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3})) << f;
  }
}

TEST(ObjRead, NegativeIndicesCountBackFromTheLatestVertex) {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf -3 -2 -1\nv 0 1 0\nf -4 -2 -1\nf 1 -3 4\n";
  auto r = test::read_bytes(obj, io::Format::Obj);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3, 0, 1, 3}));
}

TEST(ObjRead, NegativeTexcoordAndNormalIndicesResolveToo) {
  const std::string obj = kSquare + "vt 0.5 0.25\nvn 0 0 1\nf 1/-1/-1 2/-1/-1 3/-1/-1\n";
  auto r = test::read_bytes(obj, io::Format::Obj);
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->attributes.size(), 2u);
  EXPECT_EQ(floats_of(r->attributes[0]), (std::vector<float>{0.5f, 0.25f, 0.5f, 0.25f, 0.5f, 0.25f, 0, 0}));
}

TEST(ObjRead, PolygonsAreFanTriangulatedFromTheirFirstCorner) {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\n";
  io::ReadInfo info;
  auto r = test::read_bytes(obj, io::Format::Obj, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3, 0, 3, 4}));
  EXPECT_EQ(info.extra_triangles_from_polygons, 2u);
}

TEST(ObjRead, TexcoordsAndNormalsOnePerPositionBecomeAttributes) {
  const std::string obj = kSquare +
                          "vt 0 0\nvt 1 0 0.5\nvt 1 1\nvt 0 1\n"
                          "vn 0 0 1\nvn 0 0.6 0.8\nvn 1 0 0\nvn 0 1 0\n"
                          "f 1/1/1 2/2/2 3/3/3\nf 1/1/1 3/3/3 4/4/4\n";
  io::ReadInfo info;
  auto r = test::read_bytes(obj, io::Format::Obj, &info);
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->attributes.size(), 2u) << info.dropped_attributes;
  EXPECT_EQ(r->attributes[0].semantic, AttributeSemantic::TexCoord);
  EXPECT_EQ(r->attributes[0].components, 2u);
  EXPECT_EQ(floats_of(r->attributes[0]), (std::vector<float>{0, 0, 1, 0, 1, 1, 0, 1}));
  EXPECT_EQ(r->attributes[1].semantic, AttributeSemantic::Normal);
  EXPECT_EQ(floats_of(r->attributes[1]), (std::vector<float>{0, 0, 1, 0, 0.6f, 0.8f, 1, 0, 0, 0, 1, 0}));
  EXPECT_TRUE(info.dropped_attributes.empty()) << info.dropped_attributes;
}

TEST(ObjRead, DistinctIndicesWithEqualValuesStillCountAsOnePerPosition) {
  const std::string obj = kSquare + "vn 0 0 1\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//2 3//2 4//2\n";
  auto r = test::read_bytes(obj, io::Format::Obj);
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->attributes.size(), 1u);
  EXPECT_EQ(r->attributes[0].semantic, AttributeSemantic::Normal);
}

TEST(ObjRead, NormalsThatDifferPerCornerAreDroppedWithANote) {
  // A cube corner seen by two faces with different normals: not one per position.
  const std::string obj = kSquare + "v 0 0 1\nvn 0 0 1\nvn 0 -1 0\nf 1//1 2//1 3//1\nf 1//2 5//2 2//2\n";
  io::ReadInfo info;
  auto r = test::read_bytes(obj, io::Format::Obj, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(r->attributes.empty());
  EXPECT_NE(info.dropped_attributes.find("normals (vn) dropped"), std::string::npos) << info.dropped_attributes;
  EXPECT_EQ(r->triangle_count(), 2u);
}

TEST(ObjRead, TexcoordsOnSomeCornersOnlyAreDroppedWithANote) {
  const std::string obj = kSquare + "vt 0 0\nf 1/1 2/1 3/1\nf 1 3 4\n";
  io::ReadInfo info;
  auto r = test::read_bytes(obj, io::Format::Obj, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(r->attributes.empty());
  EXPECT_NE(info.dropped_attributes.find("some face corners"), std::string::npos) << info.dropped_attributes;
}

TEST(ObjRead, VertexColoursAreKeptOnlyWhenEveryVertexHasThem) {
  auto all = test::read_bytes("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 0.5\nf 1 2 3\n", io::Format::Obj);
  ASSERT_TRUE(all) << all.status().message();
  ASSERT_EQ(all->attributes.size(), 1u);
  EXPECT_EQ(all->attributes[0].semantic, AttributeSemantic::Color);
  EXPECT_EQ(floats_of(all->attributes[0]), (std::vector<float>{1, 0, 0, 0, 1, 0, 0, 0, 0.5f}));
  io::ReadInfo info;
  auto some = test::read_bytes("v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", io::Format::Obj, &info);
  ASSERT_TRUE(some) << some.status().message();
  EXPECT_TRUE(some->attributes.empty());
  EXPECT_NE(info.dropped_attributes.find("only 1 of 3"), std::string::npos) << info.dropped_attributes;
}

TEST(ObjRead, CommentsGroupsMaterialsCrlfContinuationsAndBomAreTolerated) {
  const std::string obj =
      "\xef\xbb\xbf# a comment\r\nmtllib x.mtl\r\no thing\r\ng part\r\ns 1\r\nusemtl red\r\n"
      "v 0 0 0 # trailing comment\r\nv +1 0 0\r\nv 0 \\\r\n 1 0\r\n\tf\t1  2 \t3\r\nl 1 2\r\np 3";
  io::ReadInfo info;
  auto r = test::read_bytes(obj, io::Format::Obj, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2}));
  EXPECT_NE(info.warnings.find("2 line/point"), std::string::npos) << info.warnings;
}

TEST(ObjRead, FourComponentVertexDropsW) {
  auto r = test::read_bytes("v 1 2 3 0.5\nv 4 5 6 1\nv 7 8 9\nf 1 2 3\n", io::Format::Obj);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->positions, (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_TRUE(r->attributes.empty());
}

TEST(ObjWrite, TetrahedronWithNormalsIsExactlyThis) {
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  m.triangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  m.attributes.push_back(test::make_attribute("normal", AttributeSemantic::Normal, ScalarType::Float32, 3,
                                              std::vector<float>{-1, -1, -1, 1, 0, 0, 0, 1, 0, 0, 0, 0.5f}));
  auto s = io::encode_mesh(m, io::Format::Obj);
  ASSERT_TRUE(s) << s.status().message();
  EXPECT_EQ(*s,
            "# written by pare\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
            "vn -1 -1 -1\nvn 1 0 0\nvn 0 1 0\nvn 0 0 0.5\n"
            "f 1//1 3//3 2//2\nf 1//1 2//2 4//4\nf 1//1 4//4 3//3\nf 2//2 3//3 4//4\n");
}

TEST(ObjWrite, ByteColoursAreScaledToUnitFloats) {
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  m.triangles = {0, 1, 2};
  m.attributes.push_back(test::make_attribute("color", AttributeSemantic::Color, ScalarType::UInt8, 4,
                                              std::vector<std::uint8_t>{255, 0, 51, 7, 0, 255, 0, 7, 0, 0, 255, 7}));
  auto s = io::encode_mesh(m, io::Format::Obj);
  ASSERT_TRUE(s) << s.status().message();
  EXPECT_NE(s->find("v 0 0 0 1 0 0.2\n"), std::string::npos) << *s;
  auto r = test::read_bytes(*s, io::Format::Obj);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->attributes.size(), 1u);
  EXPECT_EQ(r->attributes[0].type, ScalarType::Float32);
}

TEST(ObjWrite, TexcoordsAndNormalsAreWrittenAndReadBackExactly) {
  const Mesh m = test::with_all_attribute_kinds(test::icosphere(2));
  auto s = io::encode_mesh(m, io::Format::Obj);
  ASSERT_TRUE(s) << s.status().message();
  auto r = test::read_bytes(*s, io::Format::Obj);
  ASSERT_TRUE(r) << r.status().message();
  const VertexAttribute* tex = nullptr;
  const VertexAttribute* nrm = nullptr;
  for (const auto& a : r->attributes) {
    if (a.semantic == AttributeSemantic::TexCoord) tex = &a;
    if (a.semantic == AttributeSemantic::Normal) nrm = &a;
  }
  ASSERT_TRUE(tex && nrm);
  EXPECT_EQ(tex->data, m.attributes[2].data);
  EXPECT_EQ(nrm->data, m.attributes[1].data);
}
