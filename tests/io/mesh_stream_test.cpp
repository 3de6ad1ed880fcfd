// Streaming reads hand over exactly what read_mesh reads, in blocks, and fail
// the same way on bad files.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "common/shapes.h"
#include "io/io_test_util.h"
#include "pare/io/mesh_stream.h"

using namespace pare;
using namespace pare::test;

namespace {

struct Collected {
  Mesh mesh;
  std::size_t blocks = 0, largest_block = 0;
  bool vertices_first = true;
  Status status;
};

Collected stream(const std::string& path, std::size_t block, io::ReadInfo* info = nullptr) {
  Collected c;
  bool have_vertices = false;
  io::MeshStreamSink sink;
  sink.block_triangles = block;
  sink.vertices = [&](Mesh& v) {
    c.mesh.positions = std::move(v.positions);
    c.mesh.attributes = std::move(v.attributes);
    have_vertices = true;
    return Status::ok();
  };
  sink.triangles = [&](std::span<const VertexIndex> t) {
    if (!have_vertices) c.vertices_first = false;
    c.mesh.triangles.insert(c.mesh.triangles.end(), t.begin(), t.end());
    ++c.blocks;
    c.largest_block = std::max(c.largest_block, t.size() / 3);
    return Status::ok();
  };
  c.status = io::stream_mesh(path, sink, info);
  return c;
}

Mesh colored_torus() {
  Mesh m = test::torus(40, 16);
  VertexAttribute color;
  color.name = "color";
  color.semantic = AttributeSemantic::Color;
  color.type = ScalarType::UInt8;
  color.components = 3;
  color.data.resize(m.vertex_count() * 3);
  for (std::size_t i = 0; i < color.data.size(); ++i) color.data[i] = std::byte(i * 7);
  m.attributes.push_back(color);
  return m;
}

}  // namespace

TEST(MeshStream, EveryFormatHandsOverWhatReadMeshReads) {
  ScratchDir dir;
  const Mesh m = colored_torus();
  struct Case {
    const char* name;
    io::Encoding encoding;
  };
  for (const Case& k : {Case{"le.ply", io::Encoding::Binary}, Case{"be.ply", io::Encoding::BinaryBigEndian},
                        Case{"text.ply", io::Encoding::Ascii}, Case{"bin.stl", io::Encoding::Binary},
                        Case{"text.obj", io::Encoding::Ascii}}) {
    SCOPED_TRACE(k.name);
    const std::string path = dir.file(k.name);
    io::WriteOptions w;
    w.encoding = k.encoding;
    ASSERT_TRUE(io::write_mesh(m, path, w));
    auto whole = io::read_mesh(path);
    ASSERT_TRUE(whole) << whole.status().message();
    io::ReadInfo info;
    const Collected c = stream(path, 37, &info);
    ASSERT_TRUE(c.status) << c.status.message();
    EXPECT_TRUE(c.vertices_first);
    EXPECT_EQ(c.mesh.positions, whole.value().positions);
    EXPECT_EQ(c.mesh.triangles, whole.value().triangles);
    ASSERT_EQ(c.mesh.attributes.size(), whole.value().attributes.size());
    for (std::size_t a = 0; a < c.mesh.attributes.size(); ++a)
      EXPECT_EQ(c.mesh.attributes[a].data, whole.value().attributes[a].data);
    EXPECT_GE(c.blocks, m.triangle_count() / 37 / 2);
  }
}

TEST(MeshStream, BinaryPlyComesInBlocksOfTheAskedSize) {
  ScratchDir dir;
  const Mesh m = test::icosphere(4);  // 5120 triangles
  ASSERT_TRUE(io::write_mesh(m, dir.file("s.ply")));
  const Collected c = stream(dir.file("s.ply"), 1000);
  ASSERT_TRUE(c.status) << c.status.message();
  EXPECT_EQ(c.mesh.triangles, m.triangles);
  EXPECT_GE(c.blocks, 5u);
  // A block is handed over at the first poll after it fills (every 4096 faces).
  EXPECT_LE(c.largest_block, 1000u + 4096u);
}

TEST(MeshStream, FacesBeforeVerticesAreHeldUntilTheVerticesArrive) {
  ScratchDir dir;
  ByteWriter b;
  b.text(
      "ply\nformat binary_little_endian 1.0\nelement face 2\nproperty list uchar int vertex_indices\n"
      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
  b.put<std::uint8_t>(3).put<std::int32_t>(0).put<std::int32_t>(1).put<std::int32_t>(2);
  b.put<std::uint8_t>(3).put<std::int32_t>(0).put<std::int32_t>(2).put<std::int32_t>(3);
  const float v[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  for (float x : v) b.put<float>(x);
  write_file_bytes(dir.file("late.ply"), b.str());
  const Collected c = stream(dir.file("late.ply"), 1);
  ASSERT_TRUE(c.status) << c.status.message();
  EXPECT_TRUE(c.vertices_first);
  EXPECT_EQ(c.mesh.triangles, (std::vector<VertexIndex>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(c.mesh.positions.size(), 12u);
}

TEST(MeshStream, ATruncatedFileFailsWithTheFileAndOffsetNamed) {
  ScratchDir dir;
  const Mesh m = test::icosphere(3);
  ASSERT_TRUE(io::write_mesh(m, dir.file("t.ply")));
  std::string bytes = read_file_bytes(dir.file("t.ply"));
  bytes.resize(bytes.size() - 100);
  write_file_bytes(dir.file("t.ply"), bytes);
  const Collected c = stream(dir.file("t.ply"), 64);
  ASSERT_FALSE(c.status);
  EXPECT_TRUE(is_located_error(c.status, dir.file("t.ply")));
  auto whole = io::read_mesh(dir.file("t.ply"));
  ASSERT_FALSE(whole);
  EXPECT_EQ(c.status.message(), whole.status().message());
}

TEST(MeshStream, ASinkErrorStopsTheRead) {
  ScratchDir dir;
  ASSERT_TRUE(io::write_mesh(test::icosphere(4), dir.file("s.ply")));
  io::MeshStreamSink sink;
  sink.block_triangles = 100;
  int blocks = 0;
  sink.vertices = [](Mesh&) { return Status::ok(); };
  sink.triangles = [&](std::span<const VertexIndex>) {
    return ++blocks == 2 ? Status(ErrorCode::Cancelled, "stop here") : Status::ok();
  };
  const Status s = io::stream_mesh(dir.file("s.ply"), sink);
  EXPECT_EQ(s.code(), ErrorCode::Cancelled);
  EXPECT_EQ(blocks, 2);
}

TEST(MeshStream, MissingAndEmptyFiles) {
  ScratchDir dir;
  io::MeshStreamSink sink;
  sink.vertices = [](Mesh&) { return Status::ok(); };
  sink.triangles = [](std::span<const VertexIndex>) { return Status::ok(); };
  const Status missing = io::stream_mesh(dir.file("none.ply"), sink);
  EXPECT_EQ(missing.code(), ErrorCode::IoError);
  EXPECT_NE(missing.message().find("none.ply"), std::string::npos);
  write_file_bytes(dir.file("empty.ply"), "");
  const Status empty = io::stream_mesh(dir.file("empty.ply"), sink);
  EXPECT_FALSE(empty);
  EXPECT_NE(empty.message().find("empty.ply"), std::string::npos);
}

// A binary STL streams like PLY: welded exactly as read_mesh welds it, in
// blocks of the asked size, never whole.
TEST(MeshStream, BinaryStlComesInBlocksWeldedAsReadMeshWeldsIt) {
  ScratchDir dir;
  const Mesh m = test::icosphere(4);
  const std::string path = dir.file("s.stl");
  ASSERT_TRUE(io::write_mesh(m, path));
  auto whole = io::read_mesh(path);
  ASSERT_TRUE(whole);
  io::ReadInfo info;
  const Collected c = stream(path, 1000, &info);
  ASSERT_TRUE(c.status) << c.status.message();
  EXPECT_TRUE(c.vertices_first);
  EXPECT_EQ(c.largest_block, 1000u);
  EXPECT_GT(c.blocks, 5u);
  EXPECT_EQ(c.mesh.positions, whole.value().positions);
  EXPECT_EQ(c.mesh.triangles, whole.value().triangles);
  EXPECT_EQ(info.welded_vertices, 3 * m.triangle_count() - m.vertex_count());
}

namespace {

// An OBJ the way real files mix things: vertices and faces interleaved (each
// row's faces after the next row's vertices), quads and pentagons, negative
// (relative) and positive indices, v/vt/vn, v//vn and bare corners, comments,
// blank lines, CRLF, '\' continuations, ignored statements and degenerate
// faces. Over 65536 lines, so the reader drops pages behind itself and starts
// its second pass over the mapping again. `attributes`: every corner carries
// vt and vn (so both survive, with vertex colours); otherwise corner forms are
// mixed and the reader drops them with a note.
std::string mixed_obj(int n, bool attributes) {
  std::string s = "\xef\xbb\xbf# generated\nmtllib none.mtl\n\n";
  auto num = [&](double x) { s += std::to_string(x); };
  std::size_t nv = 0;
  auto row = [&](int j) {
    for (int i = 0; i < n; ++i) {
      s += "v ";
      num(i * 0.5);
      s += ' ';
      num(j * 0.25 + 0.01 * (i % 3));
      s += ' ';
      num(0.001 * i * j);
      if (attributes) s += " 0.5 0.25 1";
      s += (i % 5 == 0) ? "\r\n" : "\n";
      s += "vt " + std::to_string(i) + " " + std::to_string(j) + "\n";
      s += "vn 0 0 1   # up\n";
      ++nv;
    }
  };
  // Corner of vertex v (0-based) written in one of the forms; `rel`: as a negative index.
  auto corner = [&](std::size_t v, bool rel, int form) {
    std::string i = rel ? std::to_string(std::int64_t(v) - std::int64_t(nv)) : std::to_string(v + 1);
    if (attributes || form == 0) return i + "/" + i + "/" + i;
    if (form == 1) return i + "//" + i;
    if (form == 2) return i + "/" + i;
    return i;
  };
  row(0);
  for (int j = 1; j < n; ++j) {
    row(j);
    s += (j % 7 == 0) ? "g part" + std::to_string(j) + "\ns off\n" : "";
    const std::size_t a = std::size_t(j - 1) * n, b = std::size_t(j) * n;
    for (int i = 0; i + 1 < n; ++i) {
      const bool rel = (i + j) % 3 == 0;
      const int form = (i * 7 + j) % 4;
      const std::size_t c00 = a + i, c10 = a + i + 1, c01 = b + i, c11 = b + i + 1;
      if (i % 4 == 0) {
        s += "f " + corner(c00, rel, form) + " " + corner(c10, rel, form) + " " + corner(c11, rel, form) + " " +
             corner(c01, rel, form) + "\r\n";
      } else if (i % 4 == 1) {
        s += "f " + corner(c00, rel, form) + " " + corner(c10, !rel, form) + " \\\n   " + corner(c11, rel, form) +
             "\n";
        s += "f " + corner(c00, rel, form) + " " + corner(c11, rel, form) + " " + corner(c01, rel, form) + "\n\n";
      } else if (i % 4 == 2) {
        // A pentagon whose fan repeats a corner: one fan triangle is dropped.
        s += "f " + corner(c00, rel, form) + " " + corner(c10, rel, form) + " " + corner(c11, rel, form) + " " +
             corner(c11, rel, form) + " " + corner(c01, rel, form) + "  # pentagon\n";
      } else {
        s += "f\t" + corner(c00, rel, form) + "\t" + corner(c10, rel, form) + "\t" + corner(c11, rel, form) + "\n";
        s += "f " + corner(c00, rel, form) + " " + corner(c11, rel, form) + "\n";  // two corners: dropped
        s += "f " + corner(c00, rel, form) + " " + corner(c11, rel, form) + " " + corner(c01, rel, form) + "\n";
      }
    }
    s += "# end of row " + std::to_string(j) + "\n";
  }
  s += "l 1 2\n";  // no final newline after the last face
  s += "f " + corner(0, false, 0) + " " + corner(1, true, 0) + " " + corner(std::size_t(n), false, 0);
  return s;
}

void expect_same(const Collected& c, const Mesh& whole) {
  EXPECT_TRUE(c.vertices_first);
  EXPECT_EQ(c.mesh.positions, whole.positions);
  EXPECT_EQ(c.mesh.triangles, whole.triangles);
  ASSERT_EQ(c.mesh.attributes.size(), whole.attributes.size());
  for (std::size_t a = 0; a < c.mesh.attributes.size(); ++a) {
    EXPECT_EQ(c.mesh.attributes[a].name, whole.attributes[a].name);
    EXPECT_EQ(c.mesh.attributes[a].data, whole.attributes[a].data);
  }
}

void expect_same(const io::ReadInfo& s, const io::ReadInfo& w) {
  EXPECT_EQ(s.format, w.format);
  EXPECT_EQ(s.binary, w.binary);
  EXPECT_EQ(s.file_bytes, w.file_bytes);
  EXPECT_EQ(s.welded_vertices, w.welded_vertices);
  EXPECT_EQ(s.extra_triangles_from_polygons, w.extra_triangles_from_polygons);
  EXPECT_EQ(s.dropped_degenerate_faces, w.dropped_degenerate_faces);
  EXPECT_EQ(s.dropped_attributes, w.dropped_attributes);
  EXPECT_EQ(s.warnings, w.warnings);
}

// A file's stream against its in-core read; the in-core read's error when it has one.
void expect_streams_as_read(const std::string& path, std::size_t block) {
  io::ReadInfo whole_info, info;
  auto whole = io::read_mesh(path, &whole_info);
  const Collected c = stream(path, block, &info);
  if (!whole) {
    ASSERT_FALSE(c.status);
    EXPECT_EQ(c.status.message(), whole.status().message());
    // Every line was checked before the first triangle went out.
    EXPECT_EQ(c.blocks, 0u);
    return;
  }
  ASSERT_TRUE(c.status) << c.status.message();
  expect_same(c, whole.value());
  expect_same(info, whole_info);
  EXPECT_LE(c.largest_block, block);
  EXPECT_GE(c.blocks, whole.value().triangle_count() / block);
}

}  // namespace

// OBJ streams in two passes; the mesh (vertex order, triangles, attributes)
// and what ReadInfo says are read_mesh's, so a decimation's output is too.
TEST(MeshStream, ObjWithInterleavedFacesStreamsAsReadMeshReadsIt) {
  ScratchDir dir;
  for (bool attributes : {true, false}) {
    SCOPED_TRACE(attributes ? "with vt/vn and colours" : "mixed corner forms");
    const std::string path = dir.file("mixed.obj");
    write_file_bytes(path, mixed_obj(120, attributes));
    auto whole = io::read_mesh(path);
    ASSERT_TRUE(whole) << whole.status().message();
    // The file is what the test claims: big, attributes kept or not, faces dropped.
    EXPECT_GT(whole.value().triangle_count(), 20000u);
    EXPECT_EQ(whole.value().attributes.size(), attributes ? 3u : 0u);
    expect_streams_as_read(path, 1000);
  }
}

TEST(MeshStream, AsciiStlStreamsWeldedAsReadMeshWeldsIt) {
  ScratchDir dir;
  const Mesh m = test::icosphere(4);
  io::WriteOptions w;
  w.encoding = io::Encoding::Ascii;
  ASSERT_TRUE(io::write_mesh(m, dir.file("s.stl"), w));
  expect_streams_as_read(dir.file("s.stl"), 700);
  // Several solids, a quad loop, a two-corner loop, a facet whose corners weld, odd spacing and case.
  std::string hand = read_file_bytes(dir.file("s.stl"));
  hand +=
      "SOLID second\r\n facet normal nan nan nan\r\n  outer loop\r\n   vertex 0 0 0\r\n vertex 1 0 0\r\n"
      "   vertex 1 1 0\r\n   vertex 0 1 0\r\n  endloop\r\n endfacet\r\n"
      "facet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 endloop endfacet\n"
      "facet\touter loop\n vertex 2 2 2\n vertex -0 2 2\n vertex 0 2 2\n endloop\n endfacet\n"
      "endsolid second\n";
  write_file_bytes(dir.file("hand.stl"), hand);
  expect_streams_as_read(dir.file("hand.stl"), 700);
  io::ReadInfo info;
  ASSERT_TRUE(io::read_mesh(dir.file("hand.stl"), &info));
  EXPECT_EQ(info.extra_triangles_from_polygons, 1u);
  EXPECT_EQ(info.dropped_degenerate_faces, 2u);
}

// A streamed file fails as read_mesh fails it, naming the same line, and
// before any triangle is handed over, however far into the file the error is.
TEST(MeshStream, ErrorsNameTheLineReadMeshNames) {
  ScratchDir dir;
  const std::string good = mixed_obj(40, true);
  const std::string path = dir.file("bad.obj");
  std::size_t lines = 0;
  for (char ch : good) lines += ch == '\n';
  struct Case {
    const char* what;
    std::string text;
    std::size_t line;
  };
  const std::vector<Case> cases = {
      {"a face index past the vertices so far", good + "\nf 1 2 99999\n", lines + 2},
      {"a relative index before the first vertex", good + "\r\n# x\nf -1 -2 -4801\n", lines + 3},
      {"a bad texture index", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n", 5},
      // The face on line 4 comes before the bad vertex on line 5: the face is the first error.
      {"a face error before a vertex error", "v 0 0 0\r\nv 1 0 0\r\n\r\nf 1 2 3\r\nv 1 2 x\r\n", 4},
      {"a continued face", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 \\\n 2 \\\n 0\nf 1 2 3\n", 4},
      {"a vertex late in the file", good + "\nv 1 2\n", lines + 2},
      {"an unknown statement", good.substr(0, good.size() / 2) + "\nvx 1 2 3\n" + good.substr(good.size() / 2), 0},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.what);
    write_file_bytes(path, k.text);
    auto whole = io::read_mesh(path);
    ASSERT_FALSE(whole);
    if (k.line > 0) {
      EXPECT_TRUE(at_line(whole.status(), path, k.line)) << whole.status().message();
    }
    expect_streams_as_read(path, 50);
  }
  // ASCII STL: a bad coordinate well after the first block's worth of facets.
  io::WriteOptions w;
  w.encoding = io::Encoding::Ascii;
  ASSERT_TRUE(io::write_mesh(test::icosphere(3), dir.file("bad.stl"), w));
  std::string stl = read_file_bytes(dir.file("bad.stl"));
  const std::size_t at = stl.rfind("vertex ");
  stl.insert(at + 7, "q");
  write_file_bytes(dir.file("bad.stl"), stl);
  auto whole = io::read_mesh(dir.file("bad.stl"));
  ASSERT_FALSE(whole);
  EXPECT_TRUE(is_located_error(whole.status(), dir.file("bad.stl")));
  expect_streams_as_read(dir.file("bad.stl"), 50);
}

namespace {

// The resident pages of file mappings (/proc/self/status RssFile), in bytes.
std::uint64_t resident_file_bytes() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("RssFile:", 0) == 0) return std::strtoull(line.c_str() + 8, nullptr, 10) * 1024;
  return 0;
}

}  // namespace

// A binary PLY's vertex records are dropped from the mapping as they are
// parsed: when the vertices are handed over, the 48 MB of records are not
// resident beside the positions made from them (at 136M triangles they were
// 800 MB).
TEST(MeshStream, ABinaryPlysVertexPagesAreDroppedAsTheyAreParsed) {
  ScratchDir dir;
  const std::string path = dir.file("many_vertices.ply");
  constexpr std::uint32_t kVertices = 4'000'000;
  {
    std::ofstream f(path, std::ios::binary);
    f << "ply\nformat binary_little_endian 1.0\nelement vertex " << kVertices
      << "\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
         "property list uchar int vertex_indices\nend_header\n";
    std::vector<float> xyz(3 * std::size_t{kVertices});
    for (std::size_t i = 0; i < xyz.size(); ++i) xyz[i] = float(i % 1000) * 0.5f;
    f.write(reinterpret_cast<const char*>(xyz.data()), std::streamsize(xyz.size() * 4));
    const unsigned char n = 3;
    const std::int32_t tri[3] = {0, 1, 2};
    f.write(reinterpret_cast<const char*>(&n), 1);
    f.write(reinterpret_cast<const char*>(tri), 12);
  }
  const std::uint64_t before = resident_file_bytes();
  std::uint64_t at_hand_over = 0;
  std::size_t vertices = 0;
  io::MeshStreamSink sink;
  sink.vertices = [&](Mesh& v) {
    at_hand_over = resident_file_bytes();
    vertices = v.vertex_count();
    return Status::ok();
  };
  sink.triangles = [](std::span<const VertexIndex>) { return Status::ok(); };
  ASSERT_TRUE(io::stream_mesh(path, sink));
  EXPECT_EQ(vertices, kVertices);
  // At most a million records (12 MB) and the window around them stay.
  EXPECT_LT(at_hand_over, before + (24u << 20)) << "vertex pages held: " << (at_hand_over - before) / 1024 << " KiB";
}
