// The whole job, file to file, through the public pipeline.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "common/shapes.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"
#include "pare/partition/pipeline.h"

using namespace pare;

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

struct TempDir {
  std::filesystem::path path;
  TempDir() {
    path = std::filesystem::temp_directory_path() / ("pare_pipeline_" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

}  // namespace

// Regression: the default chunk size was derived from --threads, so a mesh of a
// million triangles or more came out differently with 1 and 2 threads.
TEST(Pipeline, DefaultChunkSizeDoesNotDependOnThreads) {
  TempDir dir;
  Mesh m = test::icosphere(8);  // 1,310,720 triangles: above the one-chunk limit
  test::jitter_radial(m, 0.002f, 3);
  const auto in = dir.path / "in.ply";
  ASSERT_TRUE(io::write_mesh(m, in.string()));
  std::string bytes[2];
  for (int t = 1; t <= 2; ++t) {
    partition::DecimateJob job;
    job.input = in.string();
    job.output = (dir.path / ("out" + std::to_string(t) + ".ply")).string();
    job.spec.ratio = 8.5;
    job.threads = t;
    auto r = partition::run_decimate(job);
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_GT(r.value().chunks, 1u);
    EXPECT_TRUE(r.value().stats.target_met);
    bytes[t - 1] = slurp(job.output);
  }
  ASSERT_FALSE(bytes[0].empty());
  EXPECT_TRUE(bytes[0] == bytes[1]) << "output bytes differ between 1 and 2 threads";
  auto out = io::read_mesh((dir.path / "out1.ply").string());
  ASSERT_TRUE(out);
  const auto a = metrics::analyze_topology(m), b = metrics::analyze_topology(out.value());
  EXPECT_EQ(a.euler, b.euler);
  EXPECT_EQ(b.non_manifold_edges, 0u);
}

TEST(Pipeline, BadInputFailsWithTheFileNamedAndNoOutput) {
  TempDir dir;
  const auto in = dir.path / "broken.ply";
  std::ofstream(in) << "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\nend_header\n";
  partition::DecimateJob job;
  job.input = in.string();
  job.output = (dir.path / "out.ply").string();
  job.spec.ratio = 2;
  auto r = partition::run_decimate(job);
  ASSERT_FALSE(r);
  EXPECT_NE(r.status().message().find("broken.ply"), std::string::npos) << r.status().message();
  EXPECT_FALSE(std::filesystem::exists(job.output));
}
