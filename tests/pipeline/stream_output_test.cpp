// A chunked Draco stream (.pdrc) from the pipeline is written chunk by chunk
// as the seam pass finishes them, and welds back to the mesh the same job
// writes as one Draco file (on the same grid).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "common/shapes.h"
#include "pare/io/draco_io.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"
#include "pare/pipeline/job.h"

using namespace pare;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("pare_stream_out_" + std::to_string(::getpid()));
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

// Each triangle rotated to start at its smallest index (orientation kept), sorted.
std::vector<std::array<VertexIndex, 3>> canonical(const Mesh& m) {
  std::vector<std::array<VertexIndex, 3>> t(m.triangle_count());
  for (std::size_t i = 0; i < t.size(); ++i) {
    std::array<VertexIndex, 3> a{m.triangles[3 * i], m.triangles[3 * i + 1], m.triangles[3 * i + 2]};
    std::rotate(a.begin(), std::min_element(a.begin(), a.end()), a.end());
    t[i] = a;
  }
  std::sort(t.begin(), t.end());
  return t;
}

std::uintmax_t temp_size(const fs::path& dir, const std::string& prefix) {
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
    if (e.path().filename().string().rfind(prefix, 0) == 0) return e.file_size(ec);
  return 0;
}

class StreamOutput : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override {
    Mesh m = test::icosphere(7);  // 327,680 triangles
    test::jitter_radial(m, 0.004f, 11);
    in_ = (dir_.path / "in.ply").string();
    ASSERT_TRUE(io::write_mesh(m, in_));
  }
  pipeline::DecimateJob job(const std::string& out, int threads) const {
    pipeline::DecimateJob j;
    j.input = in_;
    j.output = (dir_.path / out).string();
    j.chunk_triangles = 20000;  // the seam pass gets several chunks
    j.wave_triangles = 20000;   // target mode: several waves, so several emissions
    j.threads = threads;
    if (GetParam()) {
      j.spec.ratio = 8;
    } else {
      j.spec.distance_to_plane = 0.002;  // fixed thresholds: chunks finish in any order
      j.spec.iterations = 3;
    }
    return j;
  }
  TempDir dir_;
  std::string in_;
};

TEST_P(StreamOutput, ChunksAreWrittenAsTheSeamPassFinishesThemAndWeldToTheDracoOutput) {
  // Watches the stream's temporary while the seam pass reports progress.
  std::uintmax_t seen_during_pass2 = 0;
  pipeline::DecimateJob j = job("out.pdrc", 2);
  auto r = pipeline::run_decimate(j, {}, nullptr, [&](const ProgressCounts& c) {
    if (c.pass == 2) seen_during_pass2 = std::max(seen_during_pass2, temp_size(dir_.path, ".out.pdrc.tmp-"));
  });
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->passes.size(), 2u);
  auto table = io::read_draco_stream_table(j.output);
  ASSERT_TRUE(table) << table.status().message();
  EXPECT_TRUE(table->complete) << table->error.message();
  EXPECT_GT(table->chunks.size(), 1u) << "records come from several seam-pass chunks";
  if (GetParam()) {
    // In target mode waves finish one after another, so the first chunks
    // must be on disk before the last wave ends.
    EXPECT_GT(seen_during_pass2, table->chunks[0].offset) << "no chunk was written before the pass ended";
  }

  auto welded = io::read_mesh(j.output);
  ASSERT_TRUE(welded) << welded.status().message();
  // note: a Draco output's grid takes part in decimation (no fill may lay a
  // triangle flat on it), so the reference is a single Draco file on the
  // same grid, at the level that keeps the vertex order.
  pipeline::DecimateJob jp = job("out.drc", 2);
  jp.write.compression_level = 0;
  auto rp = pipeline::run_decimate(jp);
  ASSERT_TRUE(rp) << rp.status().message();
  auto one = io::read_mesh(jp.output);
  ASSERT_TRUE(one) << one.status().message();
  ASSERT_EQ(welded->vertex_count(), one->vertex_count());
  ASSERT_EQ(welded->triangle_count(), one->triangle_count());
  EXPECT_EQ(canonical(welded.value()), canonical(one.value())) << "the welded stream is not the same surface";
  const auto ta = metrics::analyze_topology(welded.value()), tb = metrics::analyze_topology(one.value());
  EXPECT_EQ(ta.euler, tb.euler);
  EXPECT_EQ(ta.non_manifold_edges, 0u);
  EXPECT_EQ(ta.boundary_edges, 0u);
  const double step = double(table->header.grid.range) / double((1u << table->header.grid.bits) - 1);
  // note: both meshes are decoded from the same grid, so a vertex of one
  // lies on the other's grid point; the weld is caught if it mixes vertices
  // up. The bound of the quantization itself (half a step, plus the float
  // rounding of origin + q x step) is tests/io/draco_test.cpp's.
  double worst = 0;
  for (std::size_t i = 0; i < welded->positions.size(); ++i) {
    const double d = std::abs(double(welded->positions[i]) - double(one->positions[i]));
    const double ulps =
        4.0 * std::numeric_limits<float>::epsilon() * std::max(1.0, std::abs(double(one->positions[i])));
    worst = std::max(worst, d - ulps);
  }
  EXPECT_LE(worst, 0.5 * step) << "a coordinate moved more than half a quantization step";
}

TEST_P(StreamOutput, SameBytesForOneAndTwoThreads) {
  auto r1 = pipeline::run_decimate(job("t1.pdrc", 1));
  auto r2 = pipeline::run_decimate(job("t2.pdrc", 2));
  ASSERT_TRUE(r1 && r2);
  const std::string a = slurp(dir_.path / "t1.pdrc"), b = slurp(dir_.path / "t2.pdrc");
  ASSERT_GT(a.size(), 100u);
  EXPECT_TRUE(a == b) << "stream bytes differ between 1 and 2 threads";
}

INSTANTIATE_TEST_SUITE_P(Modes, StreamOutput, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? "Target" : "FixedThresholds"; });

}  // namespace
