// `pare compare` end to end: the binary on files written here, its JSON, its
// table, and its exit codes (0 ok, 1 unreadable or unusable input, 2 bad usage).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/shapes.h"
#include "pare/io/mesh_io.h"

namespace pare {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

class CompareCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(PARE_BINARY)) << "build the `pare` target first: " << PARE_BINARY;
    dir_ = fs::temp_directory_path() / ("pare_compare_cli_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string write(const std::string& name, const Mesh& m) {
    const std::string path = (dir_ / name).string();
    const Status s = io::write_mesh(m, path);
    EXPECT_TRUE(s.is_ok()) << s.message();
    return path;
  }

  Outcome run(const std::string& args) {
    const std::string out = (dir_ / "stdout.txt").string(), err = (dir_ / "stderr.txt").string();
    const std::string cmd = std::string("'") + PARE_BINARY + "' compare " + args + " >'" + out + "' 2>'" + err + "'";
    const int status = std::system(cmd.c_str());
    Outcome r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  static std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

  fs::path dir_;
};

Mesh shifted_grid(float dz) {
  Mesh m = test::grid(10);
  for (std::size_t v = 0; v < m.vertex_count(); ++v) m.positions[3 * v + 2] += dz;
  return m;
}

TEST_F(CompareCli, JsonOfShiftedPlanes) {
  const std::string a = write("a.ply", test::grid(10));
  const std::string b = write("b.obj", shifted_grid(0.25f));
  const Outcome r = run("'" + a + "' '" + b + "' --json --threads 2");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"hausdorff", "mean_distance", "rms_distance"}) {
    EXPECT_NEAR(j[key]["a_to_b"].get<double>(), 0.25, 1e-12) << key;
    EXPECT_NEAR(j[key]["b_to_a"].get<double>(), 0.25, 1e-12) << key;
    EXPECT_NEAR(j[key]["symmetric"].get<double>(), 0.25, 1e-12) << key;
  }
  EXPECT_NEAR(j["normal_deviation_mean_deg"]["symmetric"].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(j["normal_deviation_p95_deg"]["symmetric"].get<double>(), 0.0, 1e-9);
  EXPECT_EQ(j["a"]["boundary_loops"].get<int>(), 1);
  EXPECT_EQ(j["b"]["components"].get<int>(), 1);
  EXPECT_EQ(j["b"]["euler"].get<int>(), 1);
  EXPECT_EQ(j["a"]["non_manifold_edges"].get<int>(), 0);
}

TEST_F(CompareCli, ThreadsDoNotChangeOutput) {
  Mesh s = test::uv_sphere(40, 60);
  test::jitter_radial(s, 0.01f, 4);
  const std::string a = write("a.ply", s);
  const std::string b = write("b.stl", test::icosphere(3));
  const Outcome one = run("'" + a + "' '" + b + "' --json --threads 1 --seed 9");
  const Outcome two = run("'" + a + "' '" + b + "' --json --threads 2 --seed 9");
  ASSERT_EQ(one.code, 0) << one.err;
  EXPECT_EQ(one.out, two.out);
  const Outcome other_seed = run("'" + a + "' '" + b + "' --json --threads 2 --seed 10");
  EXPECT_NE(one.out, other_seed.out);
}

TEST_F(CompareCli, TextTable) {
  const std::string a = write("a.ply", test::icosphere(2));
  const std::string b = write("b.ply", test::torus(20, 10));
  const Outcome r = run("'" + a + "' '" + b + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* row : {"Hausdorff", "Mean", "RMS", "% of diagonal", "Normal deviation mean", "Normal deviation p95",
                          "Components", "Boundary loops", "Euler characteristic", "Non-manifold edges"})
    EXPECT_NE(r.out.find(row), std::string::npos) << row << "\n" << r.out;
  EXPECT_NE(r.out.find(a), std::string::npos);
}

TEST_F(CompareCli, OptionsChangeTheSampling) {
  const std::string a = write("a.ply", test::icosphere(2));
  const std::string b = write("b.ply", test::icosphere(1));
  const Outcome r = run("'" + a + "' '" + b + "' --json --samples 5000 --no-vertices");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["samples"]["a_to_b"].get<int>(), 5000);
  EXPECT_EQ(j["samples"]["b_to_a"].get<int>(), 5000);
  const Outcome spt = run("'" + a + "' '" + b + "' --json --samples-per-triangle 1 --min-samples 10");
  ASSERT_EQ(spt.code, 0) << spt.err;
  EXPECT_EQ(nlohmann::json::parse(spt.out)["samples"]["a_to_b"].get<int>(), 320 + 162);  // triangles + vertices
}

TEST_F(CompareCli, MissingFileIsExit1NamingIt) {
  const std::string a = write("a.ply", test::icosphere(1));
  const std::string missing = (dir_ / "no_such_mesh.ply").string();
  const Outcome r = run("'" + a + "' '" + missing + "'");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no_such_mesh.ply"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST_F(CompareCli, MeshWithoutTrianglesIsExit1NamingIt) {
  const std::string a = write("a.ply", test::icosphere(1));
  const std::string empty = (dir_ / "empty.ply").string();
  std::ofstream(empty) << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                          "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
                          "0 0 0\n1 0 0\n0 1 0\n";
  const Outcome r = run("'" + empty + "' '" + a + "' --json");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("empty.ply"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no triangles"), std::string::npos) << r.err;
}

TEST_F(CompareCli, GarbageFileIsExit1) {
  const std::string a = write("a.ply", test::icosphere(1));
  const std::string junk = (dir_ / "junk.ply").string();
  std::ofstream(junk) << "this is not a mesh";
  const Outcome r = run("'" + a + "' '" + junk + "'");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("junk.ply"), std::string::npos) << r.err;
}

TEST_F(CompareCli, BadUsageIsExit2) {
  const std::string a = write("a.ply", test::icosphere(1));
  EXPECT_EQ(run("").code, 2);                                                   // no files
  EXPECT_EQ(run("'" + a + "'").code, 2);                                        // one file
  EXPECT_EQ(run("'" + a + "' '" + a + "' --samples-per-triangle -1").code, 2);  // negative
  EXPECT_EQ(run("'" + a + "' '" + a + "' --threads -3").code, 2);
  EXPECT_EQ(run("'" + a + "' '" + a + "' --no-such-option").code, 2);
  EXPECT_EQ(run("'" + a + "' '" + a + "' --seed banana").code, 2);
  const Outcome help = run("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--samples-per-triangle"), std::string::npos);
}

}  // namespace
}  // namespace pare
