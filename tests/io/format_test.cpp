// Which format a path or a byte string is, and the file-level errors of
// read_mesh and write_mesh that come before any parsing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <thread>

#include "common/shapes.h"
#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;

TEST(FormatFromPath, ExtensionDecidesCaseInsensitively) {
  EXPECT_EQ(io::format_from_path("a.ply"), io::Format::Ply);
  EXPECT_EQ(io::format_from_path("/x/y/A.PLY"), io::Format::Ply);
  EXPECT_EQ(io::format_from_path("scan.Stl"), io::Format::Stl);
  EXPECT_EQ(io::format_from_path("model.OBJ"), io::Format::Obj);
  EXPECT_EQ(io::format_from_path("archive.tar.obj"), io::Format::Obj);
  EXPECT_EQ(io::format_from_path("relative/dir.ply/file"), io::Format::Unknown);
  EXPECT_EQ(io::format_from_path("noextension"), io::Format::Unknown);
  EXPECT_EQ(io::format_from_path("file.plyx"), io::Format::Unknown);
  EXPECT_EQ(io::format_from_path("file.ply.bak"), io::Format::Unknown);
  EXPECT_EQ(io::format_from_path("file."), io::Format::Unknown);
  EXPECT_EQ(io::format_from_path(""), io::Format::Unknown);
}

TEST(FormatFromPath, NamesAreStable) {
  EXPECT_EQ(io::format_name(io::Format::Ply), "PLY");
  EXPECT_EQ(io::format_name(io::Format::Stl), "STL");
  EXPECT_EQ(io::format_name(io::Format::Obj), "OBJ");
  EXPECT_EQ(io::format_name(io::Format::Unknown), "unknown");
}

TEST(ReadMesh, ExtensionWinsOverContent) {
  test::ScratchDir dir;
  const std::string stl_bytes = *io::encode_mesh(test::icosphere(1), io::Format::Stl);
  const std::string path = dir.file("really_stl.ply");
  test::write_file_bytes(path, stl_bytes);
  auto r = io::read_mesh(path);
  ASSERT_FALSE(r);
  EXPECT_TRUE(test::is_located_error(r.status(), path));
  EXPECT_NE(r.status().message().find("not a PLY file"), std::string::npos) << r.status().message();
}

TEST(ReadMesh, UnknownExtensionFallsBackToContent) {
  test::ScratchDir dir;
  const Mesh m = test::icosphere(1);
  struct Case {
    io::Format f;
    io::Encoding e;
  };
  for (Case c : {Case{io::Format::Ply, io::Encoding::Binary}, Case{io::Format::Ply, io::Encoding::Ascii},
                 Case{io::Format::Stl, io::Encoding::Binary}, Case{io::Format::Stl, io::Encoding::Ascii}}) {
    io::WriteOptions o;
    o.encoding = c.e;
    const std::string path = dir.file("mesh.bin");
    test::write_file_bytes(path, *io::encode_mesh(m, c.f, o));
    io::ReadInfo info;
    auto r = io::read_mesh(path, &info);
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_EQ(info.format, c.f);
    EXPECT_EQ(r->triangle_count(), m.triangle_count());
  }
  // OBJ has no magic: it needs its extension.
  const std::string path = dir.file("mesh.txt");
  test::write_file_bytes(path, *io::encode_mesh(m, io::Format::Obj));
  auto r = io::read_mesh(path);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().code(), ErrorCode::Unsupported);
  EXPECT_EQ(r.status().message().rfind(path, 0), 0u) << r.status().message();
}

TEST(ReadMesh, EmptyFileIsInvalidInputAtByteZero) {
  test::ScratchDir dir;
  for (const char* name : {"e.ply", "e.stl", "e.obj", "e.dat"}) {
    const std::string path = dir.file(name);
    test::write_file_bytes(path, "");
    auto r = io::read_mesh(path);
    ASSERT_FALSE(r) << name;
    EXPECT_TRUE(test::is_located_error(r.status(), path));
    EXPECT_TRUE(test::at_byte(r.status(), 0)) << r.status().message();
  }
}

TEST(ReadMesh, MissingFileAndDirectoryAreIoErrorsNamingThePath) {
  test::ScratchDir dir;
  for (const std::string& path : {dir.file("absent.ply"), dir.path().string()}) {
    auto r = io::read_mesh(path);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.status().code(), ErrorCode::IoError);
    EXPECT_EQ(r.status().message().rfind(path + ": ", 0), 0u) << r.status().message();
  }
}

TEST(ReadMesh, ReadsFromAPipe) {
  // Not a regular file: the size is unknown and the buffer must grow.
  test::ScratchDir dir;
  const Mesh m = test::icosphere(6);
  const std::string bytes = *io::encode_mesh(m, io::Format::Ply);
  ASSERT_GT(bytes.size(), std::size_t{1} << 20);
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const std::string fifo = "/dev/fd/" + std::to_string(fds[0]);
  std::thread writer([&] {
    std::size_t off = 0;
    while (off < bytes.size()) {
      const ssize_t n = ::write(fds[1], bytes.data() + off, bytes.size() - off);
      if (n <= 0) break;
      off += static_cast<std::size_t>(n);
    }
    ::close(fds[1]);
  });
  io::ReadInfo info;
  auto r = io::read_mesh(fifo, &info);
  writer.join();
  ::close(fds[0]);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(info.format, io::Format::Ply);
  EXPECT_EQ(info.file_bytes, bytes.size());
  EXPECT_TRUE(test::same_mesh(m, *r));
}

TEST(WriteMesh, ExtensionChoosesTheFormat) {
  test::ScratchDir dir;
  const Mesh m = test::icosphere(1);
  ASSERT_TRUE(io::write_mesh(m, dir.file("a.PLY")));
  ASSERT_TRUE(io::write_mesh(m, dir.file("a.stl")));
  ASSERT_TRUE(io::write_mesh(m, dir.file("a.Obj")));
  EXPECT_EQ(test::read_file_bytes(dir.file("a.PLY")).substr(0, 4), "ply\n");
  EXPECT_EQ(test::read_file_bytes(dir.file("a.stl")).size(), 84 + 50 * m.triangle_count());
  EXPECT_EQ(test::read_file_bytes(dir.file("a.Obj")).substr(0, 17), "# written by pare");
}

TEST(WriteMesh, UnknownExtensionIsRefusedAndWritesNothing) {
  test::ScratchDir dir;
  const Status s = io::write_mesh(test::icosphere(1), dir.file("a.mesh"));
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find(dir.file("a.mesh")), std::string::npos) << s.message();
  EXPECT_TRUE(dir.entries().empty());
}
