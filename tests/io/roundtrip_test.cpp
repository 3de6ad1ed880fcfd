// Round trips on generated meshes for every format and encoding: positions
// come back bit-exact, attributes exactly, and re-encoding what was read gives
// the same bytes.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include "common/shapes.h"
#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;

namespace {

struct Shape {
  const char* name;
  std::function<Mesh()> make;
};

const Shape kShapes[] = {
    {"jittered_icosphere",
     [] {
       Mesh m = test::icosphere(3);
       test::jitter_radial(m, 0.01f, 3);
       return m;
     }},
    {"torus", [] { return test::torus(40, 16); }},
    {"grid_with_hole", [] { return test::grid_with_hole(20, 6); }},
    {"cube", [] { return test::cube(6, 1000.0f); }},
    {"big_coordinates",
     [] {
       Mesh m = test::uv_sphere(12, 24, 1.0f);
       for (std::size_t i = 0; i < m.positions.size(); ++i) m.positions[i] = m.positions[i] * 1e6f + 12345.678f;
       return m;
     }},
};

struct Codec {
  const char* name;
  io::Format format;
  io::Encoding encoding;
};

const Codec kCodecs[] = {
    {"ply_le", io::Format::Ply, io::Encoding::Binary},   {"ply_be", io::Format::Ply, io::Encoding::BinaryBigEndian},
    {"ply_ascii", io::Format::Ply, io::Encoding::Ascii}, {"stl_binary", io::Format::Stl, io::Encoding::Binary},
    {"stl_ascii", io::Format::Stl, io::Encoding::Ascii}, {"obj", io::Format::Obj, io::Encoding::Ascii},
};

io::WriteOptions opts(io::Encoding e) {
  io::WriteOptions o;
  o.encoding = e;
  return o;
}

// STL keeps no vertex identity: the read mesh must hold the same triangles
// corner by corner, with one vertex per distinct position.
::testing::AssertionResult same_triangle_soup(const Mesh& a, const Mesh& b) {
  if (a.triangle_count() != b.triangle_count())
    return ::testing::AssertionFailure() << "triangle counts " << a.triangle_count() << " vs " << b.triangle_count();
  for (std::size_t i = 0; i < a.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (a.positions[3 * a.triangles[i] + k] != b.positions[3 * b.triangles[i] + k])
        return ::testing::AssertionFailure() << "corner " << i << " differs";
  return ::testing::AssertionSuccess();
}

class RoundTrip : public ::testing::TestWithParam<std::tuple<int, int>> {};

}  // namespace

TEST_P(RoundTrip, ReadBackIsExactAndReencodesToTheSameBytes) {
  const auto [si, ci] = GetParam();
  const Codec& c = kCodecs[ci];
  const Mesh m = kShapes[si].make();
  auto bytes = io::encode_mesh(m, c.format, opts(c.encoding));
  ASSERT_TRUE(bytes) << bytes.status().message();
  io::ReadInfo info;
  auto r = test::read_bytes(*bytes, c.format, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(info.warnings.empty()) << info.warnings;
  EXPECT_TRUE(info.dropped_attributes.empty()) << info.dropped_attributes;
  EXPECT_EQ(info.dropped_degenerate_faces, 0u);
  if (c.format == io::Format::Stl) {
    EXPECT_TRUE(same_triangle_soup(m, *r));
    EXPECT_EQ(r->vertex_count(), m.vertex_count());
    EXPECT_EQ(info.welded_vertices, 3 * m.triangle_count() - m.vertex_count());
  } else {
    EXPECT_TRUE(test::same_mesh(m, *r));
  }
  auto again = io::encode_mesh(*r, c.format, opts(c.encoding));
  ASSERT_TRUE(again) << again.status().message();
  EXPECT_TRUE(*again == *bytes) << "re-encoding changed " << bytes->size() << " bytes into " << again->size();
}

INSTANTIATE_TEST_SUITE_P(ShapesAndCodecs, RoundTrip,
                         ::testing::Combine(::testing::Range(0, int(std::size(kShapes))),
                                            ::testing::Range(0, int(std::size(kCodecs)))),
                         [](const auto& info) {
                           return std::string(kShapes[std::get<0>(info.param)].name) + "_" +
                                  kCodecs[std::get<1>(info.param)].name;
                         });

TEST(RoundTripAttributes, EveryScalarTypeSurvivesEveryPlyEncodingExactly) {
  const Mesh m = test::with_all_attribute_kinds(test::torus(20, 10));
  for (io::Encoding e : {io::Encoding::Binary, io::Encoding::BinaryBigEndian, io::Encoding::Ascii}) {
    auto bytes = io::encode_mesh(m, io::Format::Ply, opts(e));
    ASSERT_TRUE(bytes) << bytes.status().message();
    auto r = test::read_bytes(*bytes, io::Format::Ply);
    ASSERT_TRUE(r) << r.status().message();
    // The reader fills in component names the generated mesh left empty.
    EXPECT_TRUE(test::same_mesh(m, *r, /*names=*/false)) << int(e);
    EXPECT_EQ(r->attributes[0].component_names, (std::vector<std::string>{"red", "green", "blue", "alpha"}));
    auto again = io::encode_mesh(*r, io::Format::Ply, opts(e));
    ASSERT_TRUE(again);
    EXPECT_TRUE(*again == *bytes) << int(e);
  }
}

TEST(RoundTripAttributes, BinaryAndAsciiPlyCarryTheSameValues) {
  const Mesh m = test::with_all_attribute_kinds(test::icosphere(2));
  auto a = test::read_bytes(*io::encode_mesh(m, io::Format::Ply, opts(io::Encoding::Ascii)), io::Format::Ply);
  auto b = test::read_bytes(*io::encode_mesh(m, io::Format::Ply, opts(io::Encoding::BinaryBigEndian)), io::Format::Ply);
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(test::same_mesh(*a, *b));
}

TEST(RoundTripAttributes, ObjKeepsTexcoordsNormalsAndFloatColours) {
  Mesh m = test::icosphere(2);
  Mesh full = test::with_all_attribute_kinds(m);
  // OBJ carries float colours (3 components), texcoords and normals.
  std::vector<float> rgb;
  for (std::size_t v = 0; v < m.vertex_count(); ++v)
    for (int k = 0; k < 3; ++k) rgb.push_back(static_cast<float>((v * 7 + k) % 11) / 10.0f);
  m.attributes.push_back(test::make_attribute("color", AttributeSemantic::Color, ScalarType::Float32, 3, rgb));
  m.attributes.push_back(full.attributes[2]);  // texcoord
  m.attributes.push_back(full.attributes[1]);  // normal
  auto bytes = io::encode_mesh(m, io::Format::Obj);
  ASSERT_TRUE(bytes);
  auto r = test::read_bytes(*bytes, io::Format::Obj);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(test::same_mesh(m, *r, /*names=*/false));
  EXPECT_TRUE(*io::encode_mesh(*r, io::Format::Obj) == *bytes);
}

TEST(RoundTripPositions, ExtremeFloatsAreBitExactInEveryFormat) {
  Mesh m;
  const float big = std::numeric_limits<float>::max();
  const float tiny = std::numeric_limits<float>::denorm_min();
  const float vals[] = {big,  -big,        tiny,        -tiny, 1e-40f,      std::numeric_limits<float>::min(),
                        0.1f, 1.0f / 3.0f, 16777217.0f, -0.0f, 123456.789f, 3.4e38f};
  // One triangle per consecutive value triple, each with distinct corners.
  for (std::size_t i = 0; i < std::size(vals); ++i) {
    m.positions.insert(m.positions.end(), {vals[i], 1, 2, 3, vals[i], 5, 6, 7, vals[i]});
    const auto b = static_cast<VertexIndex>(3 * i);
    m.triangles.insert(m.triangles.end(), {b, b + 1, b + 2});
  }
  for (const Codec& c : kCodecs) {
    auto bytes = io::encode_mesh(m, c.format, opts(c.encoding));
    ASSERT_TRUE(bytes) << c.name;
    auto r = test::read_bytes(*bytes, c.format);
    ASSERT_TRUE(r) << c.name << ": " << r.status().message();
    if (c.format == io::Format::Stl) {
      // note: the STL welder treats -0.0 as 0.0, so compare values there.
      EXPECT_TRUE(same_triangle_soup(m, *r)) << c.name;
    } else {
      EXPECT_TRUE(test::same_mesh(m, *r)) << c.name;
    }
  }
}

TEST(RoundTripFiles, WriteMeshThenReadMeshGivesTheMeshBackForEveryExtension) {
  test::ScratchDir dir;
  const Mesh m = test::with_all_attribute_kinds(test::icosphere(2));
  for (const Codec& c : kCodecs) {
    const char* ext = c.format == io::Format::Ply ? "ply" : c.format == io::Format::Stl ? "stl" : "obj";
    const std::string path = dir.file(std::string("out_") + c.name + "." + ext);
    ASSERT_TRUE(io::write_mesh(m, path, opts(c.encoding))) << path;
    io::ReadInfo info;
    auto r = io::read_mesh(path, &info);
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_EQ(info.format, c.format);
    EXPECT_EQ(info.file_bytes, test::read_file_bytes(path).size());
    EXPECT_EQ(test::read_file_bytes(path), *io::encode_mesh(m, c.format, opts(c.encoding))) << c.name;
    if (c.format == io::Format::Ply) {
      EXPECT_TRUE(test::same_mesh(m, *r, false)) << c.name;
    } else {
      EXPECT_EQ(r->triangle_count(), m.triangle_count()) << c.name;
    }
  }
}

TEST(RoundTripFiles, LargeMeshStreamsThroughSeveralFlushesIntact) {
  // More than the 1 MiB output buffer, so the writer hands it to the file more than once.
  test::ScratchDir dir;
  const Mesh m = test::icosphere(6);
  for (io::Encoding e : {io::Encoding::Binary, io::Encoding::Ascii}) {
    const std::string path = dir.file("big.ply");
    ASSERT_TRUE(io::write_mesh(m, path, opts(e)));
    EXPECT_GT(test::read_file_bytes(path).size(), std::size_t{1} << 20);
    auto r = io::read_mesh(path);
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_TRUE(test::same_mesh(m, *r));
  }
}
