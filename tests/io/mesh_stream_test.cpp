// Streaming reads hand over exactly what read_mesh reads, in blocks, and fail
// the same way on bad files.
#include <gtest/gtest.h>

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
