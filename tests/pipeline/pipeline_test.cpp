// The whole job, file to file, through the public pipeline.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "common/shapes.h"
#include "pare/io/draco_io.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"
#include "pare/pipeline/job.h"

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
    pipeline::DecimateJob job;
    job.input = in.string();
    job.output = (dir.path / ("out" + std::to_string(t) + ".ply")).string();
    job.spec.ratio = 8.5;
    job.threads = t;
    auto r = pipeline::run_decimate(job);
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
  std::ofstream(in)
      << "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\nend_header\n";
  pipeline::DecimateJob job;
  job.input = in.string();
  job.output = (dir.path / "out.ply").string();
  job.spec.ratio = 2;
  auto r = pipeline::run_decimate(job);
  ASSERT_FALSE(r);
  EXPECT_NE(r.status().message().find("broken.ply"), std::string::npos) << r.status().message();
  EXPECT_FALSE(std::filesystem::exists(job.output));
}

namespace {

// A jittered sphere of 81,920 triangles written as binary PLY.
std::string sphere_file(const TempDir& dir, int subdivisions = 6) {
  Mesh m = test::icosphere(subdivisions);
  test::jitter_radial(m, 0.004f, 11);
  const auto in = dir.path / ("sphere" + std::to_string(subdivisions) + ".ply");
  EXPECT_TRUE(io::write_mesh(m, in.string()));
  return in.string();
}

bool empty_dir(const std::filesystem::path& p) {
  return std::filesystem::is_directory(p) && std::filesystem::is_empty(p);
}

}  // namespace

// Under a memory budget the chunks go through spill files; with room for every
// chunk in one wave, the output is byte for byte the in-memory one.
TEST(Pipeline, SpilledChunksGiveTheSameBytesAsChunksInMemory) {
  TempDir dir;
  const std::string in = sphere_file(dir);
  const auto spill = dir.path / "spill";
  std::filesystem::create_directories(spill);
  std::string bytes[2];
  for (int spilled = 0; spilled < 2; ++spilled) {
    pipeline::DecimateJob job;
    job.input = in;
    job.output = (dir.path / ("out" + std::to_string(spilled) + ".ply")).string();
    job.spec.ratio = 6;
    job.chunk_triangles = 8000;
    if (spilled) {
      job.memory_bytes = 1ull << 30;
      job.temp_dir = spill.string();
    }
    auto r = pipeline::run_decimate(job);
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_GT(r.value().chunks, 4u);
    // Every input triangle goes to the spill file once, as three 32-bit ids,
    // and every chunk's vertices, as an id and a position (16 bytes): each
    // input vertex once, and a seam vertex once more for each other chunk.
    if (spilled) {
      const std::uint64_t t = 12 * r.value().input_triangles, v = r.value().input_vertices;
      const std::uint64_t vertex_bytes = r.value().temp_disk_bytes - t;
      EXPECT_EQ(vertex_bytes % 16, 0u);
      EXPECT_GE(vertex_bytes, 16 * v);
      EXPECT_LT(vertex_bytes, 16 * (v + 4 * r.value().passes[0].locked_vertices));
    } else {
      EXPECT_EQ(r.value().temp_disk_bytes, 0u);
    }
    EXPECT_NE(pipeline::report_to_json(r.value()).find("\"temp_disk_bytes\""), std::string::npos);
    bytes[spilled] = slurp(job.output);
  }
  ASSERT_FALSE(bytes[0].empty());
  EXPECT_TRUE(bytes[0] == bytes[1]) << "spilling changed the output";
  EXPECT_TRUE(empty_dir(spill)) << "spill files left behind";
}

// A tight budget makes the chunks climb the schedule in waves; the result
// keeps the topology, meets the target and does not depend on the threads.
TEST(Pipeline, ATightBudgetDecimatesInWavesWithTheSameTopology) {
  TempDir dir;
  const std::string in = sphere_file(dir, 7);  // 327,680 triangles
  std::string bytes[2];
  for (int t = 1; t <= 2; ++t) {
    pipeline::DecimateJob job;
    job.input = in;
    job.output = (dir.path / std::string("w").append(std::to_string(t)).append(".ply")).string();
    job.spec.ratio = 8;
    job.memory_bytes = 8u << 20;
    job.temp_dir = dir.path.string();
    job.threads = t;
    auto r = pipeline::run_decimate(job);
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_GE(r.value().chunks, 6u);
    EXPECT_TRUE(r.value().stats.target_met);
    EXPECT_LE(r.value().output_triangles, 327680u / 8);
    bytes[t - 1] = slurp(job.output);
  }
  EXPECT_TRUE(bytes[0] == bytes[1]) << "output bytes differ between 1 and 2 threads";
  auto in_mesh = io::read_mesh(in), out = io::read_mesh((dir.path / "w1.ply").string());
  ASSERT_TRUE(in_mesh && out);
  const auto a = metrics::analyze_topology(in_mesh.value()), b = metrics::analyze_topology(out.value());
  EXPECT_EQ(a.euler, b.euler);
  EXPECT_EQ(b.boundary_edges, 0u);
  EXPECT_EQ(b.non_manifold_edges, 0u);
  EXPECT_EQ(b.non_manifold_vertices, 0u);
}

TEST(Pipeline, CancelStopsBetweenChunksAndLeavesNothing) {
  TempDir dir;
  const std::string in = sphere_file(dir);
  const auto spill = dir.path / "spill";
  std::filesystem::create_directories(spill);
  pipeline::DecimateJob job;
  job.input = in;
  job.output = (dir.path / "never.ply").string();
  job.spec.ratio = 4;
  job.chunk_triangles = 5000;
  job.memory_bytes = 1ull << 30;
  job.temp_dir = spill.string();
  CancelToken cancel;
  auto r = pipeline::run_decimate(
      job,
      [&](std::string_view stage, double) {
        if (stage == "decimate") cancel.cancel();
      },
      &cancel);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().code(), ErrorCode::Cancelled);
  EXPECT_FALSE(std::filesystem::exists(job.output));
  EXPECT_TRUE(empty_dir(spill));
}

// A disk that fills while chunks are spilled (the file-size limit stands in
// for it): exit code 1, the spill file named, no spill files left, and the
// output that was there before untouched.
TEST(Pipeline, AFullDiskDuringSpillFailsCleanly) {
  TempDir dir;
  const std::string in = sphere_file(dir, 7);
  const auto spill = dir.path / "spill";
  std::filesystem::create_directories(spill);
  const auto out = dir.path / "out.ply";
  std::ofstream(out) << "the previous result";
  const auto log = dir.path / "log.txt";
  // ulimit -f counts 1 KiB blocks: 1 MiB, a quarter of the spill.
  const std::string cmd = "bash -c \"trap '' XFSZ; ulimit -f 1024; exec '" + std::string(PARE_BINARY) + "' decimate '" +
                          in + "' -o '" + out.string() +
                          "' --ratio 8 --memory 64M --chunk-triangles 20000 --temp-dir '" + spill.string() + "'\" > '" +
                          log.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 1) << slurp(log);
  const std::string msg = slurp(log);
  EXPECT_NE(msg.find("spill file"), std::string::npos) << msg;
  EXPECT_NE(msg.find("File too large"), std::string::npos) << msg;
  EXPECT_EQ(slurp(out), "the previous result");
  EXPECT_TRUE(empty_dir(spill)) << "spill files left behind";
}

// The first pass hands the seam pass the vertices it removed (docs/pipeline.md);
// the report says how many.
namespace {
pipeline::DecimateJob points_job(const TempDir& dir) {
  pipeline::DecimateJob job;
  job.input = sphere_file(dir, 5);
  job.output = (dir.path / "out.ply").string();
  job.spec.ratio = 6;
  job.chunk_triangles = 2000;
  job.wave_triangles = 0;  // one wave, as without --memory
  return job;
}
}  // namespace

TEST(Pipeline, TheSeamPassGetsTheFirstPassesRemovedVertices) {
  TempDir dir;
  auto r = pipeline::run_decimate(points_job(dir));
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->passes.size(), 2u);
  // Every vertex the first pass removed: most of the input's at 6:1.
  EXPECT_GT(r->passes[1].points_in, r->input_vertices / 2);
  EXPECT_LT(r->passes[1].points_in, r->input_vertices);
  EXPECT_NE(pipeline::report_to_json(*r).find("\"points_in\""), std::string::npos);
}

// ... unless they would take more than an eighth of --memory (16 bytes a
// vertex); the seam pass then carries error bounds. (Spills, so not run under
// TSan: scripts/tsan.sh.)
TEST(Pipeline, UnderMemoryTheSeamPassGetsThePointsOnlyWhileTheyFitAnEighth) {
  TempDir dir;
  pipeline::DecimateJob job = points_job(dir);
  auto whole = pipeline::run_decimate(job);
  ASSERT_TRUE(whole) << whole.status().message();
  const std::string whole_bytes = slurp(job.output);
  job.memory_bytes = 16 * whole->input_vertices * 8 - 1;
  auto tight = pipeline::run_decimate(job);
  ASSERT_TRUE(tight) << tight.status().message();
  ASSERT_EQ(tight->passes.size(), 2u);
  EXPECT_EQ(tight->passes[1].points_in, 0u);
  job.memory_bytes = 16 * whole->input_vertices * 8;
  auto enough = pipeline::run_decimate(job);
  ASSERT_TRUE(enough) << enough.status().message();
  ASSERT_EQ(enough->passes.size(), 2u);
  EXPECT_EQ(enough->passes[1].points_in, whole->passes[1].points_in);
  // In one wave, its vertices spilled with the chunks, the run is the
  // in-memory one byte for byte.
  EXPECT_GT(enough->temp_disk_bytes, 12 * enough->input_triangles);
  EXPECT_TRUE(slurp(job.output) == whole_bytes) << "spilling the vertices changed the output";
}

// The seam pass runs as several chunks too (both cores busy), and the report
// gives each stage's wall and CPU seconds.
TEST(Pipeline, TheSeamPassIsChunkedAndTheReportTimesEachStage) {
  TempDir dir;
  const std::string in = sphere_file(dir);
  pipeline::DecimateJob job;
  job.input = in;
  job.output = (dir.path / "out.ply").string();
  job.spec.ratio = 6;
  job.chunk_triangles = 4000;
  job.threads = 2;
  auto result = pipeline::run_decimate(job);
  ASSERT_TRUE(result) << result.status().message();
  const pipeline::JobReport& r = result.value();
  ASSERT_EQ(r.passes.size(), 2u);
  EXPECT_GT(r.passes[1].chunks, 1u) << "the seam pass ran as one chunk";
  double wall = 0;
  for (const pipeline::StageTime* t : {&r.time_read, &r.time_first_pass, &r.time_seam_pass, &r.time_write}) {
    EXPECT_GT(t->seconds, 0.0);
    EXPECT_GE(t->cpu_seconds, 0.0);
    wall += t->seconds;
  }
  EXPECT_LE(wall, r.seconds);
  EXPECT_GT(r.cpu_seconds, 0.0);
  const std::string json = pipeline::report_to_json(r);
  for (const char* key : {"\"stages\"", "\"first_pass\"", "\"seam_pass\"", "\"cpu_use\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;
}

namespace {

// A mesh as an OBJ whose faces follow the vertices they use (each face right
// after its last vertex), every other face in relative indices, pairs of
// triangles sharing an edge written as one quad where they can.
std::string interleaved_obj(const Mesh& m) {
  std::vector<std::vector<std::size_t>> after(m.vertex_count());
  for (std::size_t t = 0; t < m.triangle_count(); ++t) {
    const VertexIndex* c = &m.triangles[3 * t];
    after[std::max({c[0], c[1], c[2]})].push_back(t);
  }
  std::string s = "# interleaved\r\n";
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    s += 'v';
    for (int k = 0; k < 3; ++k) {
      s += ' ';
      s += std::to_string(m.positions[3 * v + k]);
    }
    s += '\n';
    for (std::size_t t : after[v]) {
      s += 'f';
      for (int k = 0; k < 3; ++k) {
        const std::int64_t i = m.triangles[3 * t + k];
        s += ' ';
        s += std::to_string(t % 2 ? i - std::int64_t(v) - 1 : i + 1);
      }
      s += t % 3 ? "\n" : "\r\n\n";
    }
  }
  return s;
}

}  // namespace

// OBJ and ASCII STL are streamed, not read whole: the decimated bytes are
// those of the same mesh read in core (written out as PLY and decimated).
TEST(Pipeline, StreamedObjAndAsciiStlDecimateAsTheirInCoreMeshes) {
  TempDir dir;
  Mesh m = test::icosphere(5);
  test::jitter_radial(m, 0.004f, 5);
  // Reordered so the interleaving is not simply all vertices then all faces.
  for (std::size_t t = 0; t + 1 < m.triangle_count(); t += 2)
    for (int k = 0; k < 3; ++k) std::swap(m.triangles[3 * t + k], m.triangles[3 * t + 3 + k]);
  const auto obj = dir.path / "in.obj", stl = dir.path / "in.stl";
  std::ofstream(obj, std::ios::binary) << interleaved_obj(m);
  io::WriteOptions ascii;
  ascii.encoding = io::Encoding::Ascii;
  ASSERT_TRUE(io::write_mesh(m, stl.string(), ascii));
  for (const auto& in : {obj, stl}) {
    SCOPED_TRACE(in.string());
    auto whole = io::read_mesh(in.string());
    ASSERT_TRUE(whole) << whole.status().message();
    const auto ply = dir.path / "in_core.ply";
    ASSERT_TRUE(io::write_mesh(whole.value(), ply.string()));
    std::string bytes[2];
    for (int k = 0; k < 2; ++k) {
      pipeline::DecimateJob job;
      job.input = k ? ply.string() : in.string();
      job.output = (dir.path / ("out" + std::to_string(k) + ".ply")).string();
      job.spec.ratio = 6;
      job.chunk_triangles = 5000;
      job.memory_bytes = 1ull << 30;
      job.temp_dir = dir.path.string();
      auto r = pipeline::run_decimate(job);
      ASSERT_TRUE(r) << r.status().message();
      EXPECT_GT(r.value().chunks, 2u);
      bytes[k] = slurp(job.output);
    }
    ASSERT_FALSE(bytes[0].empty());
    EXPECT_TRUE(bytes[0] == bytes[1]) << "the streamed read decimates differently from the in-core one";
  }
}

// A Draco output is quantized on a grid over the input's bounds, which hold
// the output: the job knows it before decimating and the engine keeps its new
// triangles' area on it. A grid over the output's own bounds would differ.
TEST(Pipeline, ADracoOutputIsQuantizedOnTheInputsGrid) {
  TempDir dir;
  Mesh m = test::icosphere(5, 40.0f);
  test::jitter_radial(m, 0.05f, 5);
  const auto in = dir.path / "in.ply";
  ASSERT_TRUE(io::write_mesh(m, in.string()));
  const io::DracoGrid grid = io::make_draco_grid(compute_bounds(m.positions), 12);
  for (const char* ext : {"drc", "glb", "pdrc"}) {
    SCOPED_TRACE(ext);
    pipeline::DecimateJob job;
    job.input = in.string();
    job.output = (dir.path / (std::string("out.") + ext)).string();
    job.spec.ratio = 20;
    job.write.quantization_bits = 12;
    auto r = pipeline::run_decimate(job);
    ASSERT_TRUE(r) << r.status().message();
    auto out = io::read_mesh(job.output);
    ASSERT_TRUE(out) << out.status().message();
    const Bounds own = compute_bounds(out->positions), input = compute_bounds(m.positions);
    const double step = grid.step();
    ASSERT_TRUE(input.min[0] < own.min[0] - step || input.min[1] < own.min[1] - step ||
                input.min[2] < own.min[2] - step)
        << "the output keeps the input's lowest corner: this test cannot tell the grids apart";
    std::size_t off = 0;
    for (std::size_t i = 0; i < out->positions.size(); ++i) {
      const double q = (double(out->positions[i]) - grid.origin[i % 3]) / grid.step();
      off += std::abs(q - std::round(q)) > 0.01;
    }
    EXPECT_EQ(off, 0u) << "coordinates off the input's grid";
  }
}
