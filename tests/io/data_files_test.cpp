// Small hand-made files in tests/data, each in the style of a real writer.
#include <gtest/gtest.h>

#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;

namespace {

std::string data(const char* name) { return std::string(PARE_TEST_DATA_DIR) + "/" + name; }

std::vector<float> floats_of(const VertexAttribute& a) {
  std::vector<float> out(a.data.size() / sizeof(float));
  std::memcpy(out.data(), a.data.data(), a.data.size());
  return out;
}

}  // namespace

TEST(DataFiles, StanfordRangeScanKeepsConfidenceAndSkipsTheRangeGrid) {
  io::ReadInfo info;
  auto r = io::read_mesh(data("scanner_range_grid.ply"), &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 5u);
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3, 4, 0, 3}));
  EXPECT_EQ(r->positions[0], -0.0378297f);
  ASSERT_EQ(r->attributes.size(), 2u);
  EXPECT_EQ(r->attributes[0].name, "confidence");
  EXPECT_EQ(floats_of(r->attributes[0]), (std::vector<float>{0.850855f, 0.900159f, 0.398443f, 0.85268f, 0.909007f}));
  EXPECT_EQ(r->attributes[1].name, "intensity");
  EXPECT_NE(info.dropped_attributes.find("'range_grid' (6) skipped"), std::string::npos) << info.dropped_attributes;
}

TEST(DataFiles, WindowsObjWithGroupsNegativeIndicesAndQuadsKeepsItsTexcoords) {
  io::ReadInfo info;
  auto r = io::read_mesh(data("two_quads_crlf.obj"), &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2}));
  EXPECT_EQ(info.extra_triangles_from_polygons, 2u);
  ASSERT_EQ(r->attributes.size(), 2u) << info.dropped_attributes;
  EXPECT_EQ(r->attributes[0].semantic, AttributeSemantic::TexCoord);
  EXPECT_EQ(floats_of(r->attributes[0]), (std::vector<float>{0, 0, 0.5f, 0, 0.5f, 1, 0, 1, 1, 0, 1, 1}));
  EXPECT_EQ(r->attributes[1].semantic, AttributeSemantic::Normal);
}

TEST(DataFiles, CadStlWithTwoSolidsAndUpperCaseKeywordsWeldsAcrossSolids) {
  io::ReadInfo info;
  auto r = io::read_mesh(data("mixed_case_two_solids.stl"), &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_FALSE(info.binary);
  EXPECT_EQ(r->positions, (std::vector<float>{0, 0, 0, 0, 10, 0, 10, 0, 0, 10, 10, 0}));
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 2, 1, 3}));
  EXPECT_EQ(info.welded_vertices, 2u);
}
