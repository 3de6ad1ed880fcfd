// Real files from Debian's assimp-testmodels: every PLY, STL and OBJ there
// reads into a well-formed mesh or fails with a clean error, the files under
// invalid/ all fail cleanly, and files that hold the same model in different
// formats read to the same mesh. Skipped when the package is not installed.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "io/io_test_util.h"
#include "pare/io/mesh_io.h"

using namespace pare;
namespace fs = std::filesystem;

namespace {

const fs::path kModels = "/usr/share/assimp/models";

#define SKIP_WITHOUT_MODELS() \
  if (!fs::is_directory(kModels)) GTEST_SKIP() << kModels << " is missing (apt-get install assimp-testmodels)"

std::vector<fs::path> files_in(const char* sub) {
  std::vector<fs::path> out;
  if (!fs::is_directory(kModels / sub)) return out;
  for (const auto& e : fs::directory_iterator(kModels / sub))
    if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

Result<Mesh> read(const fs::path& p, io::ReadInfo* info = nullptr) { return io::read_mesh(p.string(), info); }

}  // namespace

TEST(RealModels, EveryPlyStlAndObjReadsWellFormedOrFailsCleanly) {
  SKIP_WITHOUT_MODELS();
  std::size_t read_ok = 0, mesh_files = 0;
  for (const char* sub : {"PLY", "STL", "OBJ"}) {
    for (const fs::path& p : files_in(sub)) {
      const io::Format by_ext = io::format_from_path(p.string());
      io::ReadInfo info;
      auto r = read(p, &info);
      if (r) {
        ++read_ok;
        EXPECT_TRUE(test::well_formed(*r)) << p;
        continue;
      }
      if (by_ext == io::Format::Unknown && r.status().code() == ErrorCode::Unsupported) {
        // Textures and material libraries beside the models.
        EXPECT_EQ(r.status().message().rfind(p.string() + ": ", 0), 0u) << r.status().message();
        continue;
      }
      ++mesh_files;
      EXPECT_TRUE(test::is_located_error(r.status(), p.string())) << p;
    }
  }
  // Most of them are meant to be read.
  EXPECT_GE(read_ok, 30u);
  EXPECT_LE(mesh_files, 5u);
}

TEST(RealModels, EveryFileUnderInvalidFailsCleanly) {
  SKIP_WITHOUT_MODELS();
  const auto files = files_in("invalid");
  ASSERT_FALSE(files.empty());
  for (const fs::path& p : files) {
    auto r = read(p);
    ASSERT_FALSE(r) << p << " read as a mesh";
    const ErrorCode c = r.status().code();
    if (c == ErrorCode::Unsupported) {
      EXPECT_EQ(r.status().message().rfind(p.string() + ": ", 0), 0u) << r.status().message();
    } else {
      EXPECT_TRUE(test::is_located_error(r.status(), p.string())) << p;
    }
    if (fs::file_size(p) == 0) {
      EXPECT_TRUE(test::at_byte(r.status(), 0)) << r.status().message();
    }
  }
}

// What each known file gives, so a change in behaviour on real data shows up.
TEST(RealModels, KnownFilesGiveTheirKnownResults) {
  SKIP_WITHOUT_MODELS();
  struct Expect {
    const char* file;
    std::size_t vertices, triangles;
  };
  const Expect reads[] = {
      {"PLY/Wuson.ply", 11184, 3732},
      {"PLY/cube.ply", 8, 12},
      {"PLY/cube_binary.ply", 8, 12},
      {"PLY/cube_uv.ply", 24, 12},
      {"PLY/float-color.ply", 3, 1},
      {"PLY/points.ply", 4, 0},
      {"STL/3DSMaxExport.STL", 1042, 2000},
      {"STL/Spider_ascii.stl", 722, 1312},
      {"STL/Spider_binary.stl", 722, 1312},
      {"STL/Wuson.stl", 2117, 3732},
      {"STL/sphereWithHole.stl", 146, 285},
      {"STL/triangle_with_two_solids.stl", 6, 2},
      {"STL/formatDetection", 3, 1},
      {"OBJ/WusonOBJ.obj", 2117, 3732},
      {"OBJ/box.obj", 8, 12},
      {"OBJ/spider.obj", 762, 1368},
      {"OBJ/regr01.obj", 2108, 2710},
      {"OBJ/testpoints.obj", 8, 0},
  };
  for (const Expect& e : reads) {
    auto r = read(kModels / e.file);
    ASSERT_TRUE(r) << e.file << ": " << r.status().message();
    EXPECT_EQ(r->vertex_count(), e.vertices) << e.file;
    EXPECT_EQ(r->triangle_count(), e.triangles) << e.file;
  }
  struct Refuse {
    const char* file;
    const char* why;
  };
  const Refuse refused[] = {
      // Its vertex element declares a vertex_indices list that no line holds.
      {"PLY/issue623.ply", ":13: vertex 0: missing value for 'vertex_indices'"},
      // 70051 vertices of 31 bytes do not fit in what follows the header.
      {"PLY/pond.0.ply", "header declares 70051 'vertex' elements"},
      {"OBJ/box_UTF16BE.obj", "UTF-16"},
      // "3.1+e2" is not a number (assimp's own test expects it to be tolerated).
      {"OBJ/number_formats.obj", ":11: bad number '3.1+e2'"},
      {"invalid/malformed.obj", ":23: vertex index 12 out of range"},
  };
  for (const Refuse& f : refused) {
    auto r = read(kModels / f.file);
    ASSERT_FALSE(r) << f.file;
    EXPECT_NE(r.status().message().find(f.why), std::string::npos) << r.status().message();
  }
}

TEST(RealModels, SameModelInDifferentFormatsReadsToTheSameMesh) {
  SKIP_WITHOUT_MODELS();
  // Wuson as STL and OBJ: same positions bit for bit, same triangles.
  auto stl = read(kModels / "STL/Wuson.stl");
  auto obj = read(kModels / "OBJ/WusonOBJ.obj");
  ASSERT_TRUE(stl && obj);
  EXPECT_EQ(stl->positions, obj->positions);
  EXPECT_EQ(stl->triangles, obj->triangles);
  // The cube as ASCII quads and binary triangles.
  auto a = read(kModels / "PLY/cube.ply");
  auto b = read(kModels / "PLY/cube_binary.ply");
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->positions, b->positions);
  EXPECT_EQ(a->triangles, b->triangles);
  // The spider as ASCII and binary STL: the same welding, positions equal up to
  // the ASCII file's printed precision.
  io::ReadInfo ia, ib;
  auto sa = read(kModels / "STL/Spider_ascii.stl", &ia);
  auto sb = read(kModels / "STL/Spider_binary.stl", &ib);
  ASSERT_TRUE(sa && sb);
  EXPECT_FALSE(ia.binary);
  EXPECT_TRUE(ib.binary);
  EXPECT_EQ(sa->triangles, sb->triangles);
  EXPECT_EQ(ia.welded_vertices, ib.welded_vertices);
  ASSERT_EQ(sa->positions.size(), sb->positions.size());
  for (std::size_t i = 0; i < sa->positions.size(); ++i)
    ASSERT_NEAR(sa->positions[i], sb->positions[i], 1e-4 * (1 + std::fabs(sb->positions[i]))) << i;
}

TEST(RealModels, RealFilesRoundTripThroughEveryFormat) {
  SKIP_WITHOUT_MODELS();
  for (const char* f : {"PLY/Wuson.ply", "STL/Spider_binary.stl", "OBJ/spider.obj", "PLY/cube_uv.ply"}) {
    auto m = read(kModels / f);
    ASSERT_TRUE(m) << f;
    for (io::Encoding e : {io::Encoding::Binary, io::Encoding::BinaryBigEndian, io::Encoding::Ascii}) {
      io::WriteOptions o;
      o.encoding = e;
      auto bytes = io::encode_mesh(*m, io::Format::Ply, o);
      ASSERT_TRUE(bytes) << f;
      auto back = test::read_bytes(*bytes, io::Format::Ply);
      ASSERT_TRUE(back) << f << ": " << back.status().message();
      EXPECT_TRUE(test::same_mesh(*m, *back)) << f << " encoding " << int(e);
    }
    auto objb = io::encode_mesh(*m, io::Format::Obj);
    ASSERT_TRUE(objb);
    auto back = test::read_bytes(*objb, io::Format::Obj);
    ASSERT_TRUE(back) << back.status().message();
    EXPECT_EQ(back->positions, m->positions) << f;
    EXPECT_EQ(back->triangles, m->triangles) << f;
  }
}
