// The hostile-file collection: files a scanner, an exporter or a stranger
// could hand pare, generated here byte by byte and read from disk through
// read_mesh / read_volume as `pare decimate` would. For every reader:
// truncation at every section boundary, header counts far beyond the file's
// size, a billion-element header on a 1 KB file, negative and out-of-range
// indices, NaN and infinite coordinates, face lists of length 0, 1, 2 and 255,
// and gzip bombs for the compressed volumes.
//
// Each refused file must be an InvalidInput whose message starts with the
// file's path and places the error (a byte offset or a line), and no single
// allocation may exceed a bound tied to the file's real size.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "io/io_test_util.h"
#include "pare/io/draco_io.h"
#include "pare/io/mesh_io.h"
#include "pare/io/mesh_stream.h"
#include "pare/io/volume_io.h"

using namespace pare;
using test::ByteWriter;

namespace {

// Mesh readers: the file is read whole, and the mesh it can describe is a
// small multiple of its size (a 6-byte ASCII vertex becomes 12 bytes of floats).
std::size_t mesh_bound(std::size_t file_bytes) { return 16 * file_bytes + (1u << 20); }
// Compressed volumes may inflate up to deflate's limit, 1032:1.
std::size_t gzip_bound(std::size_t file_bytes) { return 1032 * file_bytes + (1u << 20); }

// InvalidInput, the message starts with the path, and it places the error:
// "PATH: byte N: ", "PATH:LINE: " or, for the chunked Draco stream,
// "PATH: chunk C at byte N: ".
::testing::AssertionResult located(const Status& s, const std::string& path) {
  if (s.is_ok()) return ::testing::AssertionFailure() << "expected an error, the file was read";
  if (s.code() != ErrorCode::InvalidInput)
    return ::testing::AssertionFailure() << "expected InvalidInput, got code " << int(s.code()) << ": " << s.message();
  const std::string& m = s.message();
  if (m.rfind(path + ":", 0) != 0)
    return ::testing::AssertionFailure() << "message does not start with the path: " << m;
  const std::string_view rest = std::string_view(m).substr(path.size() + 1);
  std::size_t digits = 0;
  while (digits < rest.size() && rest[digits] >= '0' && rest[digits] <= '9') ++digits;
  if (digits > 0 && rest.substr(digits, 2) == ": ") return ::testing::AssertionSuccess();  // a line
  const std::size_t at = rest.find("byte ");
  if (at != std::string_view::npos && at + 5 < rest.size() && rest[at + 5] >= '0' && rest[at + 5] <= '9' &&
      rest.substr(0, at).find(": ") == std::string_view::npos)
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "message names no byte offset or line: " << m;
}

enum class Expect { Refused, ReadOrRefused };

class HostileFiles : public ::testing::Test {
 protected:
  // Writes `bytes` as `name` and reads it as a mesh.
  Result<Mesh> mesh(const std::string& name, std::string_view bytes, Expect expect = Expect::Refused,
                    io::ReadInfo* info = nullptr) {
    const std::string path = dir_.file(name);
    test::write_file_bytes(path, bytes);
    test::AllocationWatch watch;
    Result<Mesh> m = io::read_mesh(path, info);
    const std::size_t largest = watch.largest();
    EXPECT_LE(largest, mesh_bound(bytes.size())) << name << " (" << bytes.size() << " bytes)";
    if (expect == Expect::Refused || !m) {
      EXPECT_TRUE(located(m.status(), path)) << name;
    }
    if (m) {
      EXPECT_TRUE(test::well_formed(m.value())) << name;
    }
    return m;
  }
  Result<Volume> volume(const std::string& name, std::string_view bytes, Expect expect = Expect::Refused,
                        std::size_t bound = 0) {
    const std::string path = dir_.file(name);
    test::write_file_bytes(path, bytes);
    test::AllocationWatch watch;
    Result<Volume> v = io::read_volume(path);
    const std::size_t largest = watch.largest();
    EXPECT_LE(largest, bound ? bound : mesh_bound(bytes.size())) << name << " (" << bytes.size() << " bytes)";
    if (expect == Expect::Refused || !v) {
      EXPECT_TRUE(located(v.status(), path)) << name;
    }
    if (v) {
      EXPECT_EQ(v->data.size(), v->voxel_count() * v->voxel_bytes()) << name;
      for (double x : v->spacing) EXPECT_TRUE(std::isfinite(x)) << name << ": spacing " << x;
      for (double x : v->affine) EXPECT_TRUE(std::isfinite(x)) << name << ": affine " << x;
    }
    return v;
  }
  // Every prefix ending at one of `cuts` (the full length excluded) is refused.
  void every_cut_refused(const std::string& name, const std::string& bytes, const std::vector<std::size_t>& cuts,
                         bool is_volume = false) {
    for (std::size_t cut : cuts) {
      if (cut >= bytes.size()) continue;
      SCOPED_TRACE(name + " cut at byte " + std::to_string(cut));
      if (is_volume)
        volume(name, std::string_view(bytes).substr(0, cut));
      else
        mesh(name, std::string_view(bytes).substr(0, cut));
    }
  }

  test::ScratchDir dir_;
};

std::vector<std::size_t> line_ends(std::string_view s, std::size_t limit = std::string_view::npos) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < s.size() && i < limit; ++i)
    if (s[i] == '\n') out.push_back(i + 1);
  return out;
}

// ---- PLY -------------------------------------------------------------------

const float kTetra[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
const int kTetraFaces[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

std::string ply_header(std::string_view format, std::string_view vertices, std::string_view faces,
                       std::string_view index_type = "int") {
  return "ply\nformat " + std::string(format) + " 1.0\nelement vertex " + std::string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::string(faces) +
         "\nproperty list uchar " + std::string(index_type) + " vertex_indices\nend_header\n";
}

// A binary tetrahedron; `faces` lists (count, indices...) per face, as written.
std::string binary_ply(const std::vector<std::vector<std::int64_t>>& faces, std::string_view vertices = "4",
                       std::string_view index_type = "int", const float* coords = kTetra) {
  ByteWriter w;
  w.text(ply_header("binary_little_endian", vertices, std::to_string(faces.size()), index_type));
  for (int i = 0; i < 12; ++i) w.put(coords[i]);
  for (const auto& f : faces) {
    w.put(std::uint8_t(f.size()));
    for (std::int64_t i : f) w.put_as(index_type, double(i));
  }
  return w.str();
}

std::vector<std::vector<std::int64_t>> tetra_faces() {
  std::vector<std::vector<std::int64_t>> out;
  for (int f = 0; f < 4; ++f) out.push_back({kTetraFaces[3 * f], kTetraFaces[3 * f + 1], kTetraFaces[3 * f + 2]});
  return out;
}

std::string ascii_ply(std::string_view vertices_text, std::string_view faces_text, std::size_t nv, std::size_t nf) {
  return ply_header("ascii", std::to_string(nv), std::to_string(nf)) + std::string(vertices_text) +
         std::string(faces_text);
}

const std::string kAsciiTetraVertices = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
const std::string kAsciiTetraFaces = "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

TEST_F(HostileFiles, BinaryPlyTruncatedAtEverySectionBoundary) {
  const std::string file = binary_ply(tetra_faces());
  const std::size_t header = file.find("end_header\n") + 11;
  std::vector<std::size_t> cuts = line_ends(file, header);                            // after each header line
  cuts.insert(cuts.begin(), {1, 3, 4});                                               // inside and after the magic
  for (std::size_t v = 0; v < 4; ++v) cuts.push_back(header + 12 * v + (v ? 0 : 4));  // vertex records
  const std::size_t faces = header + 48;
  for (std::size_t f = 0; f < 4; ++f) {
    cuts.push_back(faces + 13 * f);      // before a face's count
    cuts.push_back(faces + 13 * f + 1);  // after the count, before its indices
    cuts.push_back(faces + 13 * f + 5);  // between two indices
  }
  every_cut_refused("truncated_binary.ply", file, cuts);
}

TEST_F(HostileFiles, AsciiPlyTruncatedAtEveryLine) {
  const std::string file = ascii_ply(kAsciiTetraVertices, kAsciiTetraFaces, 4, 4);
  std::vector<std::size_t> cuts = line_ends(file);
  cuts.pop_back();                                                              // the whole file
  for (std::size_t& c : std::vector<std::size_t>(cuts)) cuts.push_back(c - 1);  // before each newline
  every_cut_refused("truncated_ascii.ply", file, cuts);
}

TEST_F(HostileFiles, PlyHeaderCountsFarBeyondTheFileAreRefusedWithoutAllocating) {
  const std::vector<std::pair<std::string, std::string>> counts = {{"1000000", "4"},
                                                                   {"4", "100000000"},
                                                                   {"2147483647", "4"},
                                                                   {"4294967295", "4294967295"},
                                                                   {"18446744073709551615", "1"},
                                                                   {"99999999999999999999999", "1"},
                                                                   {"-4", "4"},
                                                                   {"4", "-1"}};
  for (const auto& [nv, nf] : counts) {
    SCOPED_TRACE("vertex " + nv + ", face " + nf);
    ByteWriter w;
    w.text(ply_header("binary_little_endian", nv, nf));
    for (float c : kTetra) w.put(c);
    mesh("huge_counts.ply", w.str());
    mesh("huge_counts_ascii.ply", ply_header("ascii", nv, nf) + kAsciiTetraVertices + kAsciiTetraFaces);
  }
}

TEST_F(HostileFiles, BillionVertexPlyHeaderOnA1KBFile) {
  for (std::string_view format : {"binary_little_endian", "binary_big_endian", "ascii"}) {
    SCOPED_TRACE(format);
    std::string file = ply_header(format, "1000000000", "1000000000");
    file.resize(1024, format == "ascii" ? '0' : '\0');
    if (format == "ascii")
      for (std::size_t i = file.find("end_header\n") + 11; i + 1 < file.size(); i += 2) file[i + 1] = ' ';
    mesh("billion.ply", file);
  }
}

TEST_F(HostileFiles, PlyNegativeAndOutOfRangeIndicesAreRefused) {
  for (std::int64_t bad :
       {std::int64_t{-1}, std::int64_t{4}, std::int64_t{-2147483647 - 1}, std::int64_t{2147483647}}) {
    SCOPED_TRACE(bad);
    auto faces = tetra_faces();
    faces[2][1] = bad;
    mesh("bad_index.ply", binary_ply(faces));
    mesh("bad_index_ascii.ply",
         ascii_ply(kAsciiTetraVertices, "3 0 2 1\n3 0 1 3\n3 0 " + std::to_string(bad) + " 2\n3 1 2 3\n", 4, 4));
  }
  for (double bad : {4.0, 4294967295.0}) {
    auto faces = tetra_faces();
    faces[3][2] = std::int64_t(bad);
    mesh("bad_index_uint.ply", binary_ply(faces, "4", "uint"));
  }
  // A signed char index type: -1 is 0xff.
  auto faces = tetra_faces();
  faces[0][0] = -1;
  mesh("bad_index_char.ply", binary_ply(faces, "4", "char"));
}

TEST_F(HostileFiles, PlyNonFiniteCoordinatesAreRefused) {
  const float inf = std::numeric_limits<float>::infinity();
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), inf, -inf}) {
    float coords[12];
    std::memcpy(coords, kTetra, sizeof coords);
    coords[7] = bad;
    mesh("non_finite.ply", binary_ply(tetra_faces(), "4", "int", coords));
  }
  for (std::string_view bad : {"nan", "NaN", "inf", "-inf", "infinity", "1e39", "-1e400"}) {
    SCOPED_TRACE(bad);
    mesh("non_finite_ascii.ply",
         ascii_ply("0 0 0\n1 0 0\n0 " + std::string(bad) + " 0\n0 0 1\n", kAsciiTetraFaces, 4, 4));
  }
  // A double that does not fit in a float.
  ByteWriter w;
  w.text(
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
      "property double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n");
  for (double c : {0.0, 0.0, 0.0, 1e300, 0.0, 0.0, 0.0, 1.0, 0.0}) w.put(c);
  w.put(std::uint8_t{3}).put(std::int32_t{0}).put(std::int32_t{1}).put(std::int32_t{2});
  mesh("too_big_double.ply", w.str());
}

TEST_F(HostileFiles, PlyFaceListsOfLength0_1_2And255) {
  // 0, 1 and 2 corners: no triangle, dropped and counted (mesh_io.h), the rest kept.
  for (std::size_t n : {0u, 1u, 2u}) {
    SCOPED_TRACE(n);
    auto faces = tetra_faces();
    faces[1].resize(n);
    io::ReadInfo info;
    Result<Mesh> m = mesh("short_face.ply", binary_ply(faces), Expect::ReadOrRefused, &info);
    if (m) {
      EXPECT_EQ(m->triangle_count(), 3u);
      EXPECT_EQ(info.dropped_degenerate_faces, 1u);
    }
    std::string face_line = std::to_string(n);
    for (std::size_t k = 0; k < n; ++k) face_line.append(" ").append(std::to_string(k));
    m = mesh("short_face_ascii.ply",
             ascii_ply(kAsciiTetraVertices, "3 0 2 1\n" + face_line + "\n3 0 3 2\n3 1 2 3\n", 4, 4),
             Expect::ReadOrRefused, &info);
    if (m) {
      EXPECT_EQ(m->triangle_count(), 3u);
    }
  }
  // 255 corners announced, 3 present: truncated.
  {
    auto faces = tetra_faces();
    std::string file = binary_ply(faces);
    file[file.find("end_header\n") + 11 + 48 + 13 * 3] = char(255);
    mesh("count_255_truncated.ply", file);
  }
  // 255 real corners cycling over the four vertices: a fan whose pieces repeat
  // vertices, each dropped or kept, never an out-of-range triangle.
  {
    std::vector<std::int64_t> big;
    for (int k = 0; k < 255; ++k) big.push_back(k % 4);
    auto faces = tetra_faces();
    faces.push_back(big);
    io::ReadInfo info;
    Result<Mesh> m = mesh("count_255.ply", binary_ply(faces), Expect::ReadOrRefused, &info);
    if (m) {
      EXPECT_EQ(info.extra_triangles_from_polygons, 252u);
    }
  }
}

// ---- STL -------------------------------------------------------------------

std::string binary_stl(std::uint32_t declared, const std::vector<float>& corners) {
  ByteWriter w;
  w.text(std::string(80, ' '));
  w.put(declared);
  for (std::size_t t = 0; t * 9 < corners.size(); ++t) {
    for (int k = 0; k < 3; ++k) w.put(0.0f);
    for (int k = 0; k < 9; ++k) w.put(corners[9 * t + k]);
    w.put(std::uint16_t{0});
  }
  return w.str();
}

std::vector<float> tetra_corners() {
  std::vector<float> c;
  for (int i : kTetraFaces) c.insert(c.end(), {kTetra[3 * i], kTetra[3 * i + 1], kTetra[3 * i + 2]});
  return c;
}

const std::string kAsciiStl =
    "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n"
    " endfacet\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 0 1 0\n   vertex 0 0 1\n  endloop\n"
    " endfacet\nendsolid t\n";

TEST_F(HostileFiles, BinaryStlTruncatedAtEverySectionBoundary) {
  const std::string file = binary_stl(4, tetra_corners());
  std::vector<std::size_t> cuts = {1, 40, 80, 82};
  // Before each triangle, after its normal, inside its corners and before its attribute bytes.
  for (std::size_t t = 0; t < 4; ++t)
    for (std::size_t in : {0u, 12u, 24u, 48u}) cuts.push_back(84 + 50 * t + in);
  // A binary STL's size must be 84 + 50 x the count it declares.
  every_cut_refused("truncated.stl", file, cuts);
}

TEST_F(HostileFiles, AsciiStlTruncatedAtEveryLineReadsOrFailsLocated) {
  std::vector<std::size_t> cuts = line_ends(kAsciiStl);
  cuts.pop_back();
  for (std::size_t cut : cuts) {
    SCOPED_TRACE(cut);
    mesh("truncated_ascii.stl", std::string_view(kAsciiStl).substr(0, cut), Expect::ReadOrRefused);
  }
}

TEST_F(HostileFiles, StlCountsFarBeyondTheFileAreRefused) {
  for (std::uint32_t declared : {5u, 1000000u, 0xffffffffu}) {
    SCOPED_TRACE(declared);
    mesh("huge_count.stl", binary_stl(declared, tetra_corners()));
  }
  // A billion triangles announced on a 1 KB file.
  std::string file = binary_stl(1000000000u, {});
  file.resize(1024, '\0');
  mesh("billion.stl", file);
}

TEST_F(HostileFiles, StlNonFiniteCoordinatesAreRefused) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    std::vector<float> c = tetra_corners();
    c[13] = bad;
    mesh("non_finite.stl", binary_stl(4, c));
  }
  for (std::string_view bad : {"nan", "inf", "-infinity", "3e38000"}) {
    std::string text = kAsciiStl;
    text.replace(text.find("vertex 1 0 0") + 7, 1, bad);
    mesh("non_finite_ascii.stl", text);
  }
}

// A facet of 0, 1 or 2 corners is dropped as degenerate and one of 4 is
// fan-triangulated (as PLY and OBJ polygons are): read or refused, never more.
TEST_F(HostileFiles, AsciiStlFacetsWithTheWrongNumberOfCornersReadOrFailLocated) {
  for (int corners : {0, 1, 2, 4, 255}) {
    SCOPED_TRACE(corners);
    std::string facet = "solid t\n facet normal 0 0 1\n  outer loop\n";
    for (int k = 0; k < corners; ++k) facet += "   vertex " + std::to_string(k) + " 0 " + std::to_string(k * k) + "\n";
    facet += "  endloop\n endfacet\nendsolid t\n";
    io::ReadInfo info;
    Result<Mesh> m = mesh("corners.stl", facet, Expect::ReadOrRefused, &info);
    if (m && corners < 3) {
      EXPECT_EQ(m->triangle_count(), 0u);
    }
    if (m && corners > 3) {
      EXPECT_LE(m->triangle_count(), std::size_t(corners - 2));
    }
  }
}

// ---- OBJ -------------------------------------------------------------------

const std::string kObj =
    "# tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n"
    "f 1 3 2\nf 1/1 2/1 4/1\nf 1//1 4//1 3//1\nf 2/1/1 3/1/1 4/1/1\n";

TEST_F(HostileFiles, ObjTruncatedAtEveryLineAndMidStatementReadsOrFailsLocated) {
  std::vector<std::size_t> cuts = line_ends(kObj);
  cuts.pop_back();
  for (std::size_t& c : std::vector<std::size_t>(cuts)) cuts.push_back(c - 2);  // mid-statement
  for (std::size_t cut : cuts) {
    SCOPED_TRACE(cut);
    mesh("truncated.obj", std::string_view(kObj).substr(0, cut), Expect::ReadOrRefused);
  }
}

TEST_F(HostileFiles, ObjNegativeAndOutOfRangeIndicesAreRefused) {
  for (std::string_view face : {"f 1 2 5", "f 0 1 2", "f -5 1 2", "f 1 2 99999999999999999999", "f 1 2 -0",
                                "f 1/9 2/1 3/1", "f 1//9 2//1 3//1", "f 1/1/-3 2/1/1 3/1/1", "f 1 2 4294967297"}) {
    SCOPED_TRACE(face);
    mesh("bad_index.obj", kObj + std::string(face) + "\n");
  }
}

TEST_F(HostileFiles, ObjNonFiniteCoordinatesAreRefused) {
  for (std::string_view v : {"v nan 0 0", "v 0 inf 0", "v 0 0 -inf", "v 1e39 0 0"}) {
    SCOPED_TRACE(v);
    mesh("non_finite.obj", std::string(v) + "\n" + kObj);
  }
  // Texture coordinates and normals are attributes, passed through: read or refused, never a crash.
  for (std::string_view v : {"vt nan 0", "vn 0 inf 0"})
    mesh("non_finite_attr.obj", kObj + std::string(v) + "\n", Expect::ReadOrRefused);
}

TEST_F(HostileFiles, ObjFacesOf0_1_2And255Corners) {
  for (std::string_view face : {"f", "f 1", "f 1 2"}) {
    SCOPED_TRACE(face);
    io::ReadInfo info;
    Result<Mesh> m = mesh("short_face.obj", kObj + std::string(face) + "\n", Expect::ReadOrRefused, &info);
    if (m) {
      EXPECT_EQ(m->triangle_count(), 4u);
    }
  }
  std::string big = "f";
  for (int k = 0; k < 255; ++k) big.append(" ").append(std::to_string(k % 4 + 1));
  io::ReadInfo info;
  Result<Mesh> m = mesh("face_255.obj", kObj + big + "\n", Expect::ReadOrRefused, &info);
  if (m) {
    EXPECT_EQ(info.extra_triangles_from_polygons, 252u);
  }
  // 255 corners, one of them out of range.
  mesh("face_255_bad.obj", kObj + big + " 5\n");
}

TEST_F(HostileFiles, BillionVertexObjIsJustTextOfItsOwnSize) {
  // OBJ has no header; a 1 KB file of "v" lines cannot hold more than ~150 vertices.
  std::string file;
  while (file.size() < 1000) file += "v 1 2 3\n";
  file += "f 1 2 1000000000\n";
  mesh("billion.obj", file);
}

// ---- Draco: .drc, the chunked stream, .glb -----------------------------------

Mesh grid_mesh(int n) {
  Mesh m;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) m.positions.insert(m.positions.end(), {float(x), float(y), float((x + y) % 2)});
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const VertexIndex a = VertexIndex(y * (n + 1) + x), b = a + 1, c = a + VertexIndex(n + 1), d = c + 1;
      m.triangles.insert(m.triangles.end(), {a, b, d, a, d, c});
    }
  return m;
}

std::string encoded(const Mesh& m, io::Format f) {
  Result<std::string> s = io::encode_mesh(m, f);
  EXPECT_TRUE(s) << s.status().message();
  return s ? s.value() : std::string();
}

std::vector<std::size_t> fractions(std::size_t size, std::size_t from) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < from && i < size; ++i) out.push_back(i);
  for (std::size_t k = 1; k < 16; ++k) out.push_back(size * k / 16);
  return out;
}

TEST_F(HostileFiles, DrcTruncatedAtTheHeaderFieldsAndThroughTheBody) {
  const std::string file = encoded(grid_mesh(4), io::Format::Drc);
  ASSERT_GT(file.size(), 40u);
  // Draco's header: "DRACO", version (2), encoder type, method, flags (2): 11 bytes.
  every_cut_refused("truncated.drc", file, fractions(file.size(), 12));
}

template <typename T>
void put_le(std::string& s, std::size_t off, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) s[off + i] = char((std::uint64_t(v) >> (8 * i)) & 0xff);
}
template <typename T>
T get_le(const std::string& s, std::size_t off) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) v |= std::uint64_t(std::uint8_t(s[off + i])) << (8 * i);
  return T(v);
}
std::uint32_t crc(const std::string& s, std::size_t off, std::size_t n) {
  return std::uint32_t(crc32(0, reinterpret_cast<const Bytef*>(s.data() + off), uInt(n)));
}

std::string chunked_stream(const Mesh& m, std::size_t chunk_triangles) {
  std::string out;
  io::DracoStreamWriter w;
  io::DracoStreamOptions o;
  o.bounds = compute_bounds(m.positions);
  EXPECT_TRUE(w.open_memory(&out, o));
  EXPECT_TRUE(io::write_draco_stream(m, w, chunk_triangles));
  EXPECT_TRUE(w.finish());
  return out;
}

TEST_F(HostileFiles, DracoStreamTruncatedAtEverySectionBoundary) {
  const std::string file = chunked_stream(grid_mesh(6), 12);
  Result<io::DracoStreamTable> table = io::read_draco_stream_table(test::as_bytes(file), "x.pdrc");
  ASSERT_TRUE(table) << table.status().message();
  ASSERT_GE(table->chunks.size(), 3u);
  std::vector<std::size_t> cuts = {1, 8, 12, 64, 92, 95, 96};
  for (const io::DracoChunkEntry& e : table->chunks) {
    const std::size_t rec = std::size_t(e.offset);
    for (std::size_t in : {0u, 4u, 8u, 16u, 48u, 52u, 56u, 57u}) cuts.push_back(rec + in);
    cuts.push_back(rec + 56 + std::size_t(e.draco_bytes) / 2);
    cuts.push_back(rec + 56 + std::size_t(e.draco_bytes) - 1);
  }
  const std::size_t last = std::size_t(table->chunks.back().offset + 56 + table->chunks.back().draco_bytes);
  for (std::size_t in : {0u, 4u, 24u, 30u}) cuts.push_back(last + in);
  for (std::size_t back : {1u, 8u, 16u, 20u}) cuts.push_back(file.size() - back);
  every_cut_refused("truncated.pdrc", file, cuts);
}

TEST_F(HostileFiles, DracoStreamCountsFarBeyondTheFileAreRefused) {
  const std::string file = chunked_stream(grid_mesh(4), 8);
  ASSERT_EQ(crc(file, 0, 92), get_le<std::uint32_t>(file, 92)) << "the header CRC is not zlib's CRC-32";
  // The header's totals: a billion vertices, 2^40 chunks, a billion triangles
  // (CRC fixed, so only the numbers are wrong).
  for (std::size_t field : {64u, 72u, 80u}) {
    for (std::uint64_t claim : {std::uint64_t{1000000000}, std::uint64_t{1} << 40, ~std::uint64_t{0} - 1}) {
      SCOPED_TRACE("header field " + std::to_string(field) + " = " + std::to_string(claim));
      std::string bad = file;
      put_le<std::uint64_t>(bad, field, claim);
      put_le<std::uint32_t>(bad, 92, crc(bad, 0, 92));
      mesh("huge_header.pdrc", bad);
    }
  }
  // The first record's Draco byte count, vertex and triangle counts.
  for (std::pair<std::size_t, std::uint64_t> f : {std::pair<std::size_t, std::uint64_t>{8, std::uint64_t{1} << 40},
                                                  {8, 1000000},
                                                  {16, 1000000000},
                                                  {20, 1000000000}}) {
    SCOPED_TRACE("record field " + std::to_string(f.first));
    std::string bad = file;
    if (f.first == 8)
      put_le<std::uint64_t>(bad, 96 + 8, f.second);
    else
      put_le<std::uint32_t>(bad, 96 + f.first, std::uint32_t(f.second));
    put_le<std::uint32_t>(bad, 96 + 52, crc(bad, 96, 52));
    // The record's vertex and triangle counts are "as written" (Draco may split
    // or drop some), so a reader may take them as hints: read or refused, but bounded.
    mesh("huge_record.pdrc", bad, f.first == 8 ? Expect::Refused : Expect::ReadOrRefused);
  }
}

struct Glb {
  std::string json, bin;
  std::string bytes() const {
    std::string j = json;
    while (j.size() % 4) j += ' ';
    std::string b = bin;
    while (b.size() % 4) b += '\0';
    std::string out(12, '\0');
    out.replace(0, 4, "glTF");
    put_le<std::uint32_t>(out, 4, 2);
    std::string c0(8, '\0');
    put_le<std::uint32_t>(c0, 0, std::uint32_t(j.size()));
    c0.replace(4, 4, "JSON");
    std::string c1(8, '\0');
    put_le<std::uint32_t>(c1, 0, std::uint32_t(b.size()));
    c1.replace(4, 4, std::string("BIN\0", 4));
    out += c0 + j + c1 + b;
    put_le<std::uint32_t>(out, 8, std::uint32_t(out.size()));
    return out;
  }
};

Glb split_glb(const std::string& file) {
  Glb g;
  const std::uint32_t jl = get_le<std::uint32_t>(file, 12);
  g.json = file.substr(20, jl);
  const std::uint32_t bl = get_le<std::uint32_t>(file, 20 + jl);
  g.bin = file.substr(28 + jl, bl);
  return g;
}

TEST_F(HostileFiles, GlbTruncatedAtEveryChunkBoundary) {
  const std::string file = encoded(grid_mesh(4), io::Format::Glb);
  const std::uint32_t jl = get_le<std::uint32_t>(file, 12);
  std::vector<std::size_t> cuts = {1, 4, 8, 12, 16, 20, 20 + jl / 2, 20 + jl, 24 + jl, 28 + jl, 28 + jl + 4};
  for (std::size_t c : fractions(file.size(), 0)) cuts.push_back(c);
  every_cut_refused("truncated.glb", file, cuts);
  // The length fields disagree with the file.
  for (std::pair<std::size_t, std::uint32_t> f :
       {std::pair<std::size_t, std::uint32_t>{8, 0xfffffff0u}, {12, 0x7ffffff0u}, {20 + jl, 0xfffffff0u}, {8, 12}}) {
    SCOPED_TRACE("length at byte " + std::to_string(f.first));
    std::string bad = file;
    put_le<std::uint32_t>(bad, f.first, f.second);
    mesh("bad_length.glb", bad);
  }
}

TEST_F(HostileFiles, GlbJsonCountsFarBeyondTheFileAreRefused) {
  const Glb g = split_glb(encoded(grid_mesh(4), io::Format::Glb));
  ASSERT_NE(g.json.find("\"count\""), std::string::npos) << g.json;
  for (std::string_view claim : {"1000000000", "4294967296", "-1", "1e300"}) {
    SCOPED_TRACE(claim);
    Glb bad = g;
    for (std::size_t at = bad.json.find("\"count\":"); at != std::string::npos;
         at = bad.json.find("\"count\":", at + 1)) {
      const std::size_t begin = at + 8, end = bad.json.find_first_of(",}", begin);
      bad.json.replace(begin, end - begin, claim);
    }
    mesh("huge_count.glb", bad.bytes(), Expect::ReadOrRefused);
  }
  // A buffer view running past the BIN chunk.
  Glb bad = g;
  const std::size_t at = bad.json.find("\"byteLength\":");
  ASSERT_NE(at, std::string::npos);
  const std::size_t begin = at + 13, end = bad.json.find_first_of(",}", begin);
  bad.json.replace(begin, end - begin, "1000000000");
  mesh("huge_view.glb", bad.bytes());
}

// ---- NIfTI -------------------------------------------------------------------

template <typename T>
void put_at(std::string& s, std::size_t off, T v) {
  std::memcpy(s.data() + off, &v, sizeof(T));
}

// A little-endian NIfTI-1 single file of uint8 voxels.
std::string nifti(std::int16_t nx, std::int16_t ny, std::int16_t nz, std::size_t data_bytes) {
  std::string h(352, '\0');
  put_at<std::int32_t>(h, 0, 348);
  const std::int16_t dim[8] = {3, nx, ny, nz, 1, 1, 1, 1};
  for (int i = 0; i < 8; ++i) put_at<std::int16_t>(h, 40 + 2 * std::size_t(i), dim[i]);
  put_at<std::int16_t>(h, 70, 2);  // uint8
  put_at<std::int16_t>(h, 72, 8);
  for (int i = 0; i < 4; ++i) put_at<float>(h, 76 + 4 * std::size_t(i), 1.0f);
  put_at<float>(h, 108, 352.0f);
  h[123] = 2;
  std::memcpy(h.data() + 344, "n+1\0", 4);
  return h + std::string(data_bytes, '\x05');
}

// gzip of `head` followed by `zeros` zero bytes, streamed so the zeros are never held.
std::string gzip_with_zeros(std::string_view head, std::size_t zeros) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out;
  std::vector<char> buf(1 << 16);
  const std::string block(1 << 20, '\0');
  auto pump = [&](const char* p, std::size_t n, int flush) {
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(p));
    z.avail_in = uInt(n);
    do {
      z.next_out = reinterpret_cast<Bytef*>(buf.data());
      z.avail_out = uInt(buf.size());
      deflate(&z, flush);
      out.append(buf.data(), buf.size() - z.avail_out);
    } while (z.avail_out == 0);
  };
  pump(head.data(), head.size(), Z_NO_FLUSH);
  for (std::size_t left = zeros; left > 0;) {
    const std::size_t n = std::min(left, block.size());
    pump(block.data(), n, Z_NO_FLUSH);
    left -= n;
  }
  pump(nullptr, 0, Z_FINISH);
  deflateEnd(&z);
  return out;
}

TEST_F(HostileFiles, NiftiTruncatedAtEveryHeaderSection) {
  const std::string file = nifti(4, 4, 4, 64);
  // sizeof_hdr, dim, datatype, bitpix, pixdim, vox_offset, scl, magic, the end
  // of the header, the extension bytes, the data.
  every_cut_refused("truncated.nii", file,
                    {1, 4, 40, 56, 70, 72, 76, 108, 112, 252, 344, 347, 348, 351, 352, 353, 400, 415}, true);
}

TEST_F(HostileFiles, NiftiDimensionsFarBeyondTheFileAreRefused) {
  for (std::array<std::int16_t, 3> d :
       {std::array<std::int16_t, 3>{32767, 32767, 32767}, {1000, 1000, 1000}, {5, 4, 4}, {-1, 4, 4}, {0, 4, 4}}) {
    SCOPED_TRACE(std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]));
    volume("huge.nii", nifti(d[0], d[1], d[2], 64));
  }
  // A billion voxels announced on a 1 KB file.
  volume("billion.nii", nifti(1000, 1000, 1000, 1024 - 352));
  // vox_offset past the end, and non-finite.
  std::string far = nifti(4, 4, 4, 64);
  put_at<float>(far, 108, 1e9f);
  volume("vox_offset.nii", far);
  put_at<float>(far, 108, std::numeric_limits<float>::quiet_NaN());
  volume("vox_offset_nan.nii", far);
}

TEST_F(HostileFiles, NiftiNonFiniteGeometryIsRefused) {
  for (std::size_t field : {80u, 84u, 88u}) {  // pixdim[1..3]
    for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
      SCOPED_TRACE(field);
      std::string file = nifti(4, 4, 4, 64);
      put_at<float>(file, field, bad);
      volume("bad_pixdim.nii", file, Expect::ReadOrRefused);
    }
  }
  std::string file = nifti(4, 4, 4, 64);
  put_at<std::int16_t>(file, 254, 1);  // sform_code
  const float srow[12] = {1, 0, 0, 0, 0, std::numeric_limits<float>::infinity(), 0, 0, 0, 0, 1, 0};
  for (int i = 0; i < 12; ++i) put_at<float>(file, 280 + 4 * std::size_t(i), srow[i]);
  volume("bad_sform.nii", file, Expect::ReadOrRefused);
}

TEST_F(HostileFiles, NiftiGzipTruncatedIsRefused) {
  const std::string gz = gzip_with_zeros(nifti(8, 8, 8, 0), 512);
  // note: the reader stops inflating at the size the header announces, so a
  // cut inside gzip's 8-byte trailer (CRC-32 and length) may go unnoticed.
  std::vector<std::size_t> cuts;
  for (std::size_t c : fractions(gz.size(), 12))
    if (c < gz.size() - 8) cuts.push_back(c);
  every_cut_refused("truncated.nii.gz", gz, cuts, true);
  for (std::size_t c = gz.size() - 8; c < gz.size(); ++c)
    volume("trailer_cut.nii.gz", gz.substr(0, c), Expect::ReadOrRefused);
}

TEST_F(HostileFiles, NiftiGzipBombClaimingMoreThanDeflateCanHoldIsRefusedUpFront) {
  // 1 GB announced; the whole file is a few hundred bytes.
  const std::string gz = gzip_with_zeros(nifti(1024, 1024, 1024, 0), 4096);
  ASSERT_LT(gz.size(), 2048u);
  volume("claim.nii.gz", gz, Expect::Refused, gzip_bound(gz.size()));
}

TEST_F(HostileFiles, NiftiGzipBombInflatingFarPastItsHeaderStopsAtTheHeadersSize) {
  // 16^3 voxels announced, 64 MB of zeros inside (about 64 KB compressed).
  const std::string gz = gzip_with_zeros(nifti(16, 16, 16, 0), 64u << 20);
  const auto t0 = std::chrono::steady_clock::now();
  Result<Volume> v = volume("bomb.nii.gz", gz, Expect::ReadOrRefused, gzip_bound(gz.size()));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(seconds, 5.0) << "the reader inflated the whole bomb";
  if (v) {
    EXPECT_EQ(v->voxel_count(), 4096u);
  }
}

// ---- NRRD --------------------------------------------------------------------

std::string nrrd(std::string_view sizes, std::string_view encoding, std::string_view data,
                 std::string_view extra = "") {
  return "NRRD0004\ntype: uint8\ndimension: 3\nsizes: " + std::string(sizes) + "\nencoding: " + std::string(encoding) +
         "\nspacings: 1 1 1\n" + std::string(extra) + "\n" + std::string(data);
}

TEST_F(HostileFiles, NrrdTruncatedAtEveryHeaderLineAndInTheData) {
  const std::string file = nrrd("4 4 4", "raw", std::string(64, '\x07'));
  std::vector<std::size_t> cuts = line_ends(file, file.find("\n\n") + 2);
  for (std::size_t& c : std::vector<std::size_t>(cuts)) cuts.push_back(c - 1);
  cuts.insert(cuts.end(), {1, 4, file.size() - 64 + 1, file.size() - 1});
  every_cut_refused("truncated.nrrd", file, cuts, true);
  const std::string text = nrrd("2 2 2", "ascii", "1 2 3 4\n5 6 7 8\n");
  every_cut_refused("truncated_ascii.nrrd", text, {text.size() - 2, text.size() - 4, text.size() - 9}, true);
}

TEST_F(HostileFiles, NrrdSizesFarBeyondTheFileAreRefused) {
  for (std::string_view sizes : {"1000 1000 1000", "4294967296 4294967296 4294967296", "18446744073709551615 2 1",
                                 "5 4 4", "-4 4 4", "0 4 4", "4 4"}) {
    SCOPED_TRACE(sizes);
    volume("huge.nrrd", nrrd(sizes, "raw", std::string(64, '\x07')));
  }
  std::string billion = nrrd("1000 1000 1000", "raw", "");
  billion.resize(1024, '\x01');
  volume("billion.nrrd", billion);
  volume("byte_skip.nrrd", nrrd("4 4 4", "raw", std::string(64, '\x07'), "byte skip: 999999999\n"));
  volume("line_skip.nrrd", nrrd("4 4 4", "raw", std::string(64, '\x07'), "line skip: 999999999\n"));
}

TEST_F(HostileFiles, NrrdNonFiniteGeometryIsRefused) {
  for (std::string_view extra : {"space directions: (nan,0,0) (0,1,0) (0,0,1)\nspace: RAS\n",
                                 "space directions: (1,0,0) (0,inf,0) (0,0,1)\nspace: RAS\n",
                                 "space origin: (inf,0,0)\nspace: RAS\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"}) {
    SCOPED_TRACE(extra);
    std::string file = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n" + std::string(extra) +
                       "\n" + std::string(8, '\x01');
    volume("bad_space.nrrd", file, Expect::ReadOrRefused);
  }
  volume("bad_spacing.nrrd",
         "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\nspacings: nan 1 1\n\n" +
             std::string(8, '\x01'),
         Expect::ReadOrRefused);
  volume("bad_ascii_value.nrrd", nrrd("2 2 2", "ascii", "1 2 3 nan 5 6 7 8\n"), Expect::ReadOrRefused);
}

TEST_F(HostileFiles, NrrdGzipBombsAreBounded) {
  const std::string head = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 16\nencoding: gzip\nspacings: 1 1 1\n\n";
  const std::string bomb = head + gzip_with_zeros("", 64u << 20);
  const auto t0 = std::chrono::steady_clock::now();
  Result<Volume> v = volume("bomb.nrrd", bomb, Expect::ReadOrRefused, gzip_bound(bomb.size()));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  if (v) {
    EXPECT_EQ(v->voxel_count(), 4096u);
  }
  const std::string claim =
      "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1024 1024 1024\nencoding: gzip\n\n" + gzip_with_zeros("", 4096);
  volume("claim.nrrd", claim, Expect::Refused, gzip_bound(claim.size()));
}

// ---- regressions found by the fuzzers ---------------------------------------------

// fuzz_ply_stream: a PLY whose face element comes before its vertex element
// streamed its held faces inside the vertex hand-over (Mesh::triangles), so a
// sink that moves the Mesh out, as partition's pipeline does, took them with
// it and no triangle block followed: `pare decimate` wrote an empty mesh.
TEST_F(HostileFiles, PlyStreamFacesBeforeVerticesLoseTheirTriangles) {
  for (bool binary : {true, false}) {
    SCOPED_TRACE(binary ? "binary" : "ascii");
    ByteWriter w;
    w.text(std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") +
           " 1.0\nelement face 4\nproperty list uchar int vertex_indices\nelement vertex 4\nproperty float x\n"
           "property float y\nproperty float z\nend_header\n");
    if (binary) {
      for (int f = 0; f < 4; ++f) {
        w.put(std::uint8_t{3});
        for (int k = 0; k < 3; ++k) w.put(std::int32_t(kTetraFaces[3 * f + k]));
      }
      for (float c : kTetra) w.put(c);
    } else {
      w.text(kAsciiTetraFaces).text(kAsciiTetraVertices);
    }
    const std::string path = dir_.file("faces_first.ply");
    test::write_file_bytes(path, w.str());
    Mesh taken;
    std::size_t handed_triangles = 0, streamed = 0;
    io::MeshStreamSink sink;
    sink.vertices = [&](Mesh& v) {
      handed_triangles = v.triangle_count();
      taken = std::move(v);  // as partition/src/pipeline.cpp does
      return Status::ok();
    };
    sink.triangles = [&](std::span<const VertexIndex> t) {
      streamed += t.size() / 3;
      return Status::ok();
    };
    ASSERT_TRUE(io::stream_mesh(path, sink));
    EXPECT_EQ(handed_triangles, 0u) << "the vertex hand-over carried triangles (mesh_stream.h: \"no triangles\")";
    EXPECT_EQ(streamed, 4u) << "the faces read before the vertices were never streamed";
    EXPECT_EQ(taken.vertex_count(), 4u);
  }
}

std::string from_hex(std::string_view hex) {
  std::string out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
    out.push_back(char(std::stoi(std::string(hex.substr(i, 2)), nullptr, 16)));
  return out;
}

// fuzz_drc (a timeout, minimized by hand to 36 bytes): a Draco 1.1 edgebreaker
// header whose connectivity counts are 0x01010101 made Draco's CornerTable
// reserve and fill ~400 MB for 16.8M faces and take 7 s (Release) before it
// failed, because read_drc handed the buffer to Draco without checking the
// counts. Its current-format (2.2) sibling, 79 bytes claiming 240M faces, took
// 5.6 GB and 54 s. Both must now be refused from the header, at once.
TEST_F(HostileFiles, DrcConnectivityCountsIn36BytesMakeDracoAllocate400MB) {
  for (std::string_view hex : {"445241434f01010101010101010101010101010101010101010101010101010101010202",
                               "445241434f0202010100000010eeffedf20006dfd3a75a7d0aff011101ff0001e101000903000002010111"
                               "000f032701140110010ca4aaa92aaa00000054550020000000ff3f00000000000040400e"}) {
    SCOPED_TRACE(hex.substr(0, 24));
    const auto t0 = std::chrono::steady_clock::now();
    Result<Mesh> m = mesh("counts.drc", from_hex(hex));
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
    ASSERT_FALSE(m);
    EXPECT_NE(m.status().message().find("claims"), std::string::npos) << m.status().message();
  }
}

// fuzz_drc (out-of-memory, malloc(3.2 GB), 42 bytes, in CI): a Draco 1.1
// edgebreaker header whose flags have the metadata bit set. Draco reads
// metadata only from 1.3 on, but check_draco_counts skipped it for any
// version, failed on the "metadata", and let the buffer through unchecked;
// Draco then reserved 0x30303030 ints for the faces. The counts must be read
// where Draco reads them, and refused.
TEST_F(HostileFiles, DrcOldVersionWithTheMetadataFlagHidItsCountsFromTheCheck) {
  const auto t0 = std::chrono::steady_clock::now();
  Result<Mesh> m =
      mesh("old_metadata_flag.drc",
           from_hex("445241434f0101010101fb010100005b0000303030303030303030303030303030fe000000000000000c"));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.5);
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().message().find("claims"), std::string::npos) << m.status().message();
}

// fuzz_glb (heap-buffer-overflow under ASan, 22 bytes): a GLB whose header
// length (byte 8) is smaller than the 20 bytes of header and JSON chunk header.
// read_glb cut the input to that length, then `bytes.size() - 20` wrapped
// around, the JSON chunk length check passed, and the JSON parser read past
// the end of the buffer. Both forms: the fuzzer's, and the shortest (20 bytes).
TEST_F(HostileFiles, GlbLengthShorterThanItsHeaderReadsPastTheBuffer) {
  for (std::string_view hex :
       {"676c5446020000000a000000800200004a534f4e7b22", "676c5446020000000a000000ffffffff4a534f4e"}) {
    SCOPED_TRACE(hex);
    mesh("short_length.glb", from_hex(hex));
  }
}

// fuzz_nrrd (UBSan: "73002 is outside the range of representable values of
// type 'short'"): an ASCII NRRD value that does not fit the voxel type was
// cast from double with static_cast, which is undefined behaviour; it must be
// refused at its byte instead.
TEST_F(HostileFiles, NrrdAsciiValueOutsideItsTypeIsUndefinedBehaviour) {
  for (std::string_view type_value : {"short 73002", "uchar -7", "uchar 256", "int 3e9", "float 1e39"}) {
    SCOPED_TRACE(type_value);
    const std::size_t sp = type_value.find(' ');
    volume("out_of_type.nrrd", "NRRD0004\ntype: " + std::string(type_value.substr(0, sp)) +
                                   "\ndimension: 3\nsizes: 1 1 1\nencoding: ascii\n\n" +
                                   std::string(type_value.substr(sp + 1)) + "\n");
  }
}

// fuzz_drc (UBSan: "load of value 255, which is not a valid value for type
// 'const bool'" in draco::GeometryAttribute::ConvertTypedValue<bool, float>,
// called from from_draco): a .drc whose position attribute is declared DT_BOOL
// was converted to float byte by byte; a Release build reads 255 as a
// coordinate. Positions must be a numeric type; bool is refused.
TEST_F(HostileFiles, DrcPositionsDeclaredBoolLoadInvalidBoolValues) {
  mesh("bool_positions.drc", from_hex("445241434f02020101bc0000040400030000012f01013001ff000001000b03000f005f6e52413bff"
                                      "ffffffffffffffffff10000000ff117400"));
}

// fuzz_glb (timeouts, 10 min): a 1,152-byte .glb whose Draco buffer makes
// Debian's libdraco decode a texture-coordinate orientation count read from
// the buffer unchecked (MeshPredictionSchemeTexCoordsPortableDecoder, up to
// 2^31 bits). The fuzzer's file also misspells the extension's "attributes"
// key, which pare read only after decoding: 5.7 s and ~230 MB in Release,
// 10.7 s under ASan, then an error that named no offset. Now the JSON is
// checked first and the error names the JSON chunk. With the key repaired the
// file is a valid tetrahedron that still costs those seconds and megabytes:
// KNOWN LIMIT, inside Draco (pare cannot see that count without decoding the
// mesh itself), so the allocation bound of the other cases is not asserted;
// the file must still read as a well-formed mesh. The fuzz runs allow 30 s
// per input because of it.
TEST_F(HostileFiles, GlbWhoseDracoTexCoordOrientationCountIsUncheckedInsideDraco) {
  const std::string json =
      R"({"asset":{"version":"2.0","generator":"pare"},"extensionsUsed":["KHR_draco_mesh_compression"],"e)"
      R"(xtensionsRequired":["KHR_draco_mesh_compression"],"scene":0,"scenes":[{"nodes":[8]}],"nodes":[{")"
      R"(mesh":0,"scale":[0.001,0.001,0.001]}],"meshes":[{"primitives":[{"attributes":{"POSITION":1,"COLO)"
      R"(R_0":2,"NORMAL":6,"TEXCOORD_0":4},"indices":0,"mode":4,"extensions":{"KHR_draco_mesh_compression)"
      R"(":{"bufferView":0,"attrib$tes":{"POSITION":0,"COLOR_0":1,"NORMAL":2,"TEXCOORD_0":3}}}}]}],"acces)"
      R"(sors":[{"componentType":5123,"count":12,"type":"SCALAR"},{"componentType":5126,"count":8,"type":)"
      R"("VEC3","min":[0.0,0.0,0.0],"max":[1.0,1.0,1.0]},{"componentType":5121,"count":4,"type":"VEC3","n)"
      R"(ormalized":true},{"componentType":5126,"count":4,"type":"VEC3"},{"componentType":5126,"count":4,)"
      R"("type":"VEC2"}],"bufferViews":[{"buffar":1,"byteOffsdt":0,"byteLength":246}],"buffers":[{"byteLe)"
      R"(ngth":246}]})";
  const std::string bin = from_hex(
      "445241434f02020101000000040403030000012f010110ff026640ff026640ff02664004ff0000000000010000020000"
      "010009030000020102020301010101010903000203010309020003020101010003030110013003005082249104000000"
      "00ff3f00000000000000000000000000000000803f0e01010100091b012001200300e883f0b50e4f1ee0130f00ba0300"
      "00000000ff000000060301000b0301101b012001100300a090fcffafcaaa00fe03ff030000ff0100004003c086800a05"
      "0101000d03011023011001200300f090a52a00601500aacaaa026d696e8002807000000000ff0f000000000000000000"
      "3f0000403f0c0000");
  auto le32 = [](std::uint32_t v) {
    std::string s(4, '\0');
    for (int i = 0; i < 4; ++i) s[std::size_t(i)] = char((v >> (8 * i)) & 0xff);
    return s;
  };
  const std::string glb = "glTF" + le32(2) + le32(std::uint32_t(12 + 8 + json.size() + 8 + bin.size())) +
                          le32(std::uint32_t(json.size())) + "JSON" + json + le32(std::uint32_t(bin.size())) +
                          std::string("BIN\0", 4) + bin;
  ASSERT_EQ(glb.size(), 1152u);
  const std::string path = dir_.file("orientations.glb");
  test::write_file_bytes(path, glb);
  Result<Mesh> m = io::read_mesh(path);
  ASSERT_FALSE(m);
  EXPECT_TRUE(located(m.status(), path)) << m.status().message();
  EXPECT_NE(m.status().message().find("attributes"), std::string::npos) << m.status().message();

  std::string repaired = glb;
  const std::size_t typo = repaired.find("attrib$tes");
  ASSERT_NE(typo, std::string::npos);
  repaired.replace(typo, 10, "attributes");
  test::write_file_bytes(path, repaired);
  m = io::read_mesh(path);
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_TRUE(test::well_formed(m.value()));
  EXPECT_EQ(m->triangle_count(), 4u);
}

}  // namespace
