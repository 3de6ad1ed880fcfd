// PLY reading and writing: the three encodings, every scalar and list type,
// skipped properties and elements, and attributes carried exactly.
#include <gtest/gtest.h>

#include <tuple>

#include "common/shapes.h"
#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;
using test::ByteWriter;

namespace {

enum class Enc { Ascii, Little, Big };

const char* format_line(Enc e) {
  switch (e) {
    case Enc::Ascii: return "format ascii 1.0\n";
    case Enc::Little: return "format binary_little_endian 1.0\n";
    case Enc::Big: return "format binary_big_endian 1.0\n";
  }
  return "";
}

const float kTetraPos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
const std::vector<VertexIndex> kTetraTris = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

// A record writer that emits ASCII tokens or binary scalars.
class Body {
 public:
  explicit Body(Enc e) : enc_(e), bin_(e == Enc::Big) {}
  Body& value(std::string_view type, double v) {
    if (enc_ == Enc::Ascii) {
      if (!line_.empty()) line_ += ' ';
      char buf[64];
      if (type == "float" || type == "double")
        std::snprintf(buf, sizeof buf, "%.17g", v);
      else
        std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v));
      line_ += buf;
    } else {
      bin_.put_as(type, v);
    }
    return *this;
  }
  Body& end_record() {
    if (enc_ == Enc::Ascii) {
      text_ += line_ + "\n";
      line_.clear();
    }
    return *this;
  }
  std::string str() const { return enc_ == Enc::Ascii ? text_ : bin_.str(); }

 private:
  Enc enc_;
  ByteWriter bin_;
  std::string line_, text_;
};

// The tetrahedron with the given coordinate type and face list types.
std::string tetra_ply(Enc enc, std::string_view coord, std::string_view count_type, std::string_view index_type) {
  std::string h = "ply\n";
  h += format_line(enc);
  h += "element vertex 4\n";
  for (const char* n : {"x", "y", "z"}) h += "property " + std::string(coord) + " " + n + "\n";
  h += "element face 4\nproperty list " + std::string(count_type) + " " + std::string(index_type) +
       " vertex_indices\nend_header\n";
  Body b(enc);
  for (int v = 0; v < 4; ++v)
    for (int k = 0; k < 3; ++k) {
      b.value(coord, kTetraPos[3 * v + k]);
      if (k == 2) b.end_record();
    }
  for (int t = 0; t < 4; ++t) {
    b.value(count_type, 3);
    for (int k = 0; k < 3; ++k) b.value(index_type, kTetraTris[3 * t + k]);
    b.end_record();
  }
  return h + b.str();
}

Mesh tetra() {
  Mesh m;
  m.positions.assign(std::begin(kTetraPos), std::end(kTetraPos));
  m.triangles = kTetraTris;
  return m;
}

io::WriteOptions opts(io::Encoding e) {
  io::WriteOptions o;
  o.encoding = e;
  return o;
}

}  // namespace

// ---- reading -------------------------------------------------------------

TEST(PlyRead, AsciiQuadsAreFanTriangulatedInOrder) {
  const std::string ply =
      "ply\nformat ascii 1.0\ncomment a unit square split in two quads\nelement vertex 6\n"
      "property float x\nproperty float y\nproperty float z\nelement face 2\n"
      "property list uchar int vertex_indices\nend_header\n"
      "0 0 0\n0.5 0 0\n1 0 0\n1 1 0\n0.5 1 0\n0 1 0\n"
      "4 0 1 4 5\n4 1 2 3 4\n";
  io::ReadInfo info;
  auto r = test::read_bytes(ply, io::Format::Ply, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 4, 0, 4, 5, 1, 2, 3, 1, 3, 4}));
  EXPECT_EQ(r->positions[3 * 4], 0.5f);
  EXPECT_EQ(info.extra_triangles_from_polygons, 2u);
  EXPECT_FALSE(info.binary);
  EXPECT_EQ(info.format, io::Format::Ply);
}

TEST(PlyRead, LittleAndBigEndianAndAsciiGiveTheSameMesh) {
  for (Enc e : {Enc::Ascii, Enc::Little, Enc::Big}) {
    io::ReadInfo info;
    auto r = test::read_bytes(tetra_ply(e, "float", "uchar", "int"), io::Format::Ply, &info);
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_TRUE(test::same_mesh(*r, tetra())) << int(e);
    EXPECT_EQ(info.binary, e != Enc::Ascii);
    EXPECT_EQ(info.big_endian, e == Enc::Big);
  }
}

TEST(PlyRead, DoubleCoordinatesBecomeTheNearestFloat) {
  for (Enc e : {Enc::Ascii, Enc::Little, Enc::Big}) {
    std::string h = std::string("ply\n") + format_line(e) +
                    "element vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
                    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    Body b(e);
    const double v[9] = {0.1, 1e-7, 123456.789012345, -2.5, 1.0 / 3.0, 7, 0, 0, 1e30};
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) b.value("double", v[3 * i + k]);
      b.end_record();
    }
    b.value("uchar", 3).value("int", 0).value("int", 1).value("int", 2).end_record();
    auto r = test::read_bytes(h + b.str(), io::Format::Ply);
    ASSERT_TRUE(r) << r.status().message();
    for (int i = 0; i < 9; ++i) EXPECT_EQ(r->positions[i], static_cast<float>(v[i])) << i;
  }
}

TEST(PlyRead, IntegerCoordinateTypesAreRead) {
  for (const char* t : {"char", "uchar", "short", "ushort", "int", "uint"}) {
    auto r = test::read_bytes(tetra_ply(Enc::Little, t, "uchar", "int"), io::Format::Ply);
    ASSERT_TRUE(r) << t << ": " << r.status().message();
    EXPECT_TRUE(test::same_mesh(*r, tetra())) << t;
  }
}

class PlyListTypes : public ::testing::TestWithParam<std::tuple<Enc, const char*, const char*>> {};

TEST_P(PlyListTypes, TetrahedronFacesReadWithThisCountAndIndexType) {
  const auto [enc, count_type, index_type] = GetParam();
  auto r = test::read_bytes(tetra_ply(enc, "float", count_type, index_type), io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(test::same_mesh(*r, tetra()));
}

INSTANTIATE_TEST_SUITE_P(AllTypes, PlyListTypes,
                         ::testing::Combine(::testing::Values(Enc::Ascii, Enc::Little, Enc::Big),
                                            ::testing::Values("uchar", "char", "ushort", "short", "uint", "int"),
                                            ::testing::Values("uchar", "char", "ushort", "short", "uint", "int")));

TEST(PlyRead, Int8AndUint8TypeAliasesAreAccepted) {
  auto r = test::read_bytes(tetra_ply(Enc::Little, "float32", "uint8", "int32"), io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(test::same_mesh(*r, tetra()));
}

TEST(PlyRead, UnknownPropertiesAndElementsAreSkippedInEveryEncoding) {
  for (Enc e : {Enc::Ascii, Enc::Little, Enc::Big}) {
    // Unknown things everywhere: a vertex list, face scalars and lists around the
    // index list, an element with a list and one without, before and after.
    std::string h = std::string("ply\n") + format_line(e) +
                    "element material 2\nproperty uchar ambient\nproperty float shine\n"
                    "element vertex 4\nproperty float x\nproperty list uchar short neighbours\n"
                    "property float y\nproperty float z\n"
                    "element face 4\nproperty uchar flags\nproperty list ushort float texcoord\n"
                    "property list uchar uint vertex_index\nproperty int tag\n"
                    "element edge 1\nproperty list uchar int vertices\nproperty uchar crease\nend_header\n";
    Body b(e);
    b.value("uchar", 1).value("float", 0.5).end_record();
    b.value("uchar", 2).value("float", 0.25).end_record();
    for (int v = 0; v < 4; ++v) {
      b.value("float", kTetraPos[3 * v]);
      b.value("uchar", v % 3);
      for (int k = 0; k < v % 3; ++k) b.value("short", -k);
      b.value("float", kTetraPos[3 * v + 1]).value("float", kTetraPos[3 * v + 2]).end_record();
    }
    for (int t = 0; t < 4; ++t) {
      b.value("uchar", 255).value("ushort", 2 * t);
      for (int k = 0; k < 2 * t; ++k) b.value("float", k * 0.5);
      b.value("uchar", 3);
      for (int k = 0; k < 3; ++k) b.value("uint", kTetraTris[3 * t + k]);
      b.value("int", -t).end_record();
    }
    b.value("uchar", 2).value("int", 0).value("int", 1).value("uchar", 9).end_record();
    io::ReadInfo info;
    auto r = test::read_bytes(h + b.str(), io::Format::Ply, &info);
    ASSERT_TRUE(r) << int(e) << ": " << r.status().message();
    EXPECT_TRUE(test::same_mesh(*r, tetra())) << int(e);
    for (const char* what : {"'neighbours'", "'flags'", "'texcoord'", "'tag'", "'material'", "'edge'"})
      EXPECT_NE(info.dropped_attributes.find(what), std::string::npos) << what << " in " << info.dropped_attributes;
    EXPECT_TRUE(info.warnings.empty()) << info.warnings;
  }
}

TEST(PlyRead, ColoursNormalsTexcoordsAndOtherScalarsBecomeAttributes) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
      "property float u\nproperty float v\nproperty double confidence\nproperty short label\n"
      "element face 0\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0 0 0 1 255 128 0 7 0.25 0.75 0.1 -3\n"
      "1 2 3 1 0 0 1 2 3 4 1e-3 2 1e300 32767\n";
  auto r = test::read_bytes(ply, io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->attributes.size(), 5u);
  const auto& a = r->attributes;
  EXPECT_EQ(a[0].semantic, AttributeSemantic::Normal);
  EXPECT_EQ(a[0].type, ScalarType::Float32);
  EXPECT_EQ(a[0].components, 3u);
  EXPECT_EQ(a[0].data, test::make_attribute("", AttributeSemantic::Normal, ScalarType::Float32, 3,
                                            std::vector<float>{0, 0, 1, 1, 0, 0})
                           .data);
  EXPECT_EQ(a[1].semantic, AttributeSemantic::Color);
  EXPECT_EQ(a[1].type, ScalarType::UInt8);
  EXPECT_EQ(a[1].components, 4u);
  EXPECT_EQ(a[1].component_names, (std::vector<std::string>{"red", "green", "blue", "alpha"}));
  EXPECT_EQ(a[1].data, test::make_attribute("", AttributeSemantic::Color, ScalarType::UInt8, 4,
                                            std::vector<std::uint8_t>{255, 128, 0, 7, 1, 2, 3, 4})
                           .data);
  EXPECT_EQ(a[2].semantic, AttributeSemantic::TexCoord);
  EXPECT_EQ(a[2].data, test::make_attribute("", AttributeSemantic::TexCoord, ScalarType::Float32, 2,
                                            std::vector<float>{0.25f, 0.75f, 1e-3f, 2.0f})
                           .data);
  EXPECT_EQ(a[3].semantic, AttributeSemantic::Generic);
  EXPECT_EQ(a[3].name, "confidence");
  EXPECT_EQ(a[3].type, ScalarType::Float64);
  EXPECT_EQ(a[3].data, test::make_attribute("", AttributeSemantic::Generic, ScalarType::Float64, 1,
                                            std::vector<double>{0.1, 1e300})
                           .data);
  EXPECT_EQ(a[4].name, "label");
  EXPECT_EQ(a[4].type, ScalarType::Int16);
  EXPECT_EQ(a[4].data, test::make_attribute("", AttributeSemantic::Generic, ScalarType::Int16, 1,
                                            std::vector<std::int16_t>{-3, 32767})
                           .data);
}

TEST(PlyRead, DiffuseColourAndNormalUnderscoreNamesAreRecognised) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
      "property ushort diffuse_red\nproperty ushort diffuse_green\nproperty ushort diffuse_blue\n"
      "property double normal_x\nproperty double normal_y\nproperty double normal_z\n"
      "property float texture_u\nproperty float texture_v\nend_header\n"
      "0 0 0 65535 0 1 0.5 0.5 0.5 0 1\n";
  auto r = test::read_bytes(ply, io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->attributes.size(), 3u);
  EXPECT_EQ(r->attributes[0].semantic, AttributeSemantic::Color);
  EXPECT_EQ(r->attributes[0].type, ScalarType::UInt16);
  EXPECT_EQ(r->attributes[1].semantic, AttributeSemantic::Normal);
  EXPECT_EQ(r->attributes[1].type, ScalarType::Float64);
  EXPECT_EQ(r->attributes[2].semantic, AttributeSemantic::TexCoord);
}

TEST(PlyRead, IntegerNormalsAndMixedTypeColoursStayGenericScalars) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
      "property short nx\nproperty short ny\nproperty short nz\n"
      "property uchar red\nproperty uchar green\nproperty float blue\nend_header\n"
      "0 0 0 1 2 3 4 5 6.5\n";
  auto r = test::read_bytes(ply, io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->attributes.size(), 6u);
  for (const auto& a : r->attributes) EXPECT_EQ(a.semantic, AttributeSemantic::Generic) << a.name;
  EXPECT_EQ(r->attributes[5].name, "blue");
}

TEST(PlyRead, PointCloudWithoutFacesReadsAsVerticesOnly) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "end_header\n1 2 3\n4 5 6\n7 8 9\n";
  auto r = test::read_bytes(ply, io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 3u);
  EXPECT_EQ(r->triangle_count(), 0u);
}

TEST(PlyRead, FacesRepeatingAVertexAreDroppedAndCounted) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n1 1 0\n"
      "3 0 1 2\n3 1 1 2\n2 0 1\n4 1 3 2 2\n";
  io::ReadInfo info;
  auto r = test::read_bytes(ply, io::Format::Ply, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->triangles, (std::vector<VertexIndex>{0, 1, 2, 1, 3, 2}));
  // (1 1 2), the two-corner face, and the fan piece (1 2 2) of the quad.
  EXPECT_EQ(info.dropped_degenerate_faces, 3u);
  EXPECT_EQ(info.extra_triangles_from_polygons, 1u);
}

TEST(PlyRead, CrlfHeaderAndBodyAreAccepted) {
  std::string ply = tetra_ply(Enc::Ascii, "float", "uchar", "int");
  std::string crlf;
  for (char c : ply) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  auto r = test::read_bytes(crlf, io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(test::same_mesh(*r, tetra()));

  // A binary body after a CRLF header starts right after "end_header\r\n".
  std::string bin = tetra_ply(Enc::Little, "float", "uchar", "int");
  const std::size_t body = bin.find("end_header\n") + 11;
  std::string head;
  for (char c : bin.substr(0, body)) {
    if (c == '\n') head += '\r';
    head += c;
  }
  auto rb = test::read_bytes(head + bin.substr(body), io::Format::Ply);
  ASSERT_TRUE(rb) << rb.status().message();
  EXPECT_TRUE(test::same_mesh(*rb, tetra()));
}

TEST(PlyRead, BlenderCreatedByHeaderLineIsAWarningNotAnError) {
  std::string ply = tetra_ply(Enc::Ascii, "float", "uchar", "int");
  ply.insert(ply.find("element"), "Created by Blender3D 247 - www.blender.org, source file: 'x.blend'\n");
  io::ReadInfo info;
  auto r = test::read_bytes(ply, io::Format::Ply, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_NE(info.warnings.find("line 3"), std::string::npos) << info.warnings;
}

TEST(PlyRead, TrailingBytesAfterTheLastElementAreAWarning) {
  io::ReadInfo info;
  auto r = test::read_bytes(tetra_ply(Enc::Little, "float", "uchar", "int") + "xyz", io::Format::Ply, &info);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_NE(info.warnings.find("3 bytes after the last element"), std::string::npos) << info.warnings;
}

// Regression: the "counts must fit the file" check wanted a newline after the
// last ASCII record, so a minimal file without one was refused as too short.
TEST(PlyRead, AsciiFileWhoseLastLineHasNoNewlineReads) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
      "end_header\n0 0 0";
  auto r = test::read_bytes(ply, io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->vertex_count(), 1u);
}

// ---- writing -------------------------------------------------------------

TEST(PlyWrite, AsciiEncodingOfATetrahedronWithColoursIsExactlyThis) {
  Mesh m = tetra();
  m.attributes.push_back(test::make_attribute("color", AttributeSemantic::Color, ScalarType::UInt8, 3,
                                              std::vector<std::uint8_t>{255, 0, 0, 0, 255, 0, 0, 0, 255, 9, 9, 9}));
  m.positions[3] = 0.1f;  // shortest round-trip text
  auto s = io::encode_mesh(m, io::Format::Ply, opts(io::Encoding::Ascii));
  ASSERT_TRUE(s) << s.status().message();
  EXPECT_EQ(*s,
            "ply\nformat ascii 1.0\ncomment written by pare\nelement vertex 4\n"
            "property float x\nproperty float y\nproperty float z\n"
            "property uchar red\nproperty uchar green\nproperty uchar blue\n"
            "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0 255 0 0\n0.1 0 0 0 255 0\n0 1 0 0 0 255\n0 0 1 9 9 9\n"
            "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
}

TEST(PlyWrite, BinaryLittleEndianBodyIsPackedFloatsAndUcharIntLists) {
  Mesh m = tetra();
  auto s = io::encode_mesh(m, io::Format::Ply, opts(io::Encoding::Binary));
  ASSERT_TRUE(s) << s.status().message();
  ByteWriter w(false);
  w.text(
      "ply\nformat binary_little_endian 1.0\ncomment written by pare\nelement vertex 4\n"
      "property float x\nproperty float y\nproperty float z\n"
      "element face 4\nproperty list uchar int vertex_indices\nend_header\n");
  for (float f : kTetraPos) w.put(f);
  for (int t = 0; t < 4; ++t) {
    w.put(std::uint8_t{3});
    for (int k = 0; k < 3; ++k) w.put(static_cast<std::int32_t>(kTetraTris[3 * t + k]));
  }
  EXPECT_EQ(*s, w.str());
}

TEST(PlyWrite, BigEndianBodyIsTheLittleEndianBodyWithEveryScalarSwapped) {
  const Mesh m = test::with_all_attribute_kinds(tetra());
  auto le = io::encode_mesh(m, io::Format::Ply, opts(io::Encoding::Binary));
  auto be = io::encode_mesh(m, io::Format::Ply, opts(io::Encoding::BinaryBigEndian));
  ASSERT_TRUE(le && be);
  ASSERT_EQ(le->size() - le->find("end_header"), be->size() - be->find("end_header"));
  // Both bodies, parsed by their own readers, give the same mesh; and no byte
  // of a multi-byte scalar sits where it did.
  auto a = test::read_bytes(*le, io::Format::Ply);
  auto b = test::read_bytes(*be, io::Format::Ply);
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(test::same_mesh(*a, *b));
  EXPECT_NE(le->substr(le->find("end_header")), be->substr(be->find("end_header")));
}

TEST(PlyWrite, AttributeNamesThatCannotBePropertiesAreRefused) {
  for (const char* bad : {"has space", "x", "tab\there", "caf\xc3\xa9"}) {
    Mesh m = tetra();
    m.attributes.push_back(
        test::make_attribute(bad, AttributeSemantic::Generic, ScalarType::Float32, 1, std::vector<float>{1, 2, 3, 4}));
    auto s = io::encode_mesh(m, io::Format::Ply);
    EXPECT_FALSE(s) << "'" << bad << "' was accepted";
    if (!s) {
      EXPECT_EQ(s.status().code(), ErrorCode::InvalidArgument);
    }
  }
}

TEST(PlyWrite, FileAttributeNamesTypesAndOrderAreKeptOnRewrite) {
  const std::string ply =
      "ply\nformat binary_little_endian 1.0\ncomment written by pare\nelement vertex 2\n"
      "property float x\nproperty float y\nproperty float z\n"
      "property double psz\nproperty uchar diffuse_red\nproperty uchar diffuse_green\n"
      "property uchar diffuse_blue\nproperty float normal_x\nproperty float normal_y\nproperty float normal_z\n"
      "property int segment\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n";
  ByteWriter w(false);
  w.text(ply);
  for (int v = 0; v < 2; ++v) {
    w.put(1.0f * v).put(2.0f).put(3.0f).put(0.1 * v).put(std::uint8_t(10)).put(std::uint8_t(20)).put(std::uint8_t(30));
    w.put(0.0f).put(-1.0f).put(0.0f).put(std::int32_t(-7 * v));
  }
  auto r = test::read_bytes(w.str(), io::Format::Ply);
  ASSERT_TRUE(r) << r.status().message();
  auto again = io::encode_mesh(*r, io::Format::Ply, opts(io::Encoding::Binary));
  ASSERT_TRUE(again) << again.status().message();
  EXPECT_EQ(*again, w.str());
}
