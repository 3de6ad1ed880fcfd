// `pare extract` end to end: a sphere volume written as NIfTI here becomes a
// closed PLY in mm; a broken volume is a clear error with exit code 1.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"

namespace pare {
namespace {

namespace fs = std::filesystem;

// A float32 NIfTI-1 of f = R - |x - c| with 1.5 mm voxels and an offset sform.
std::string sphere_nifti(int n, double r) {
  std::string h(352, '\0');
  auto put = [&](std::size_t off, auto v) { std::memcpy(h.data() + off, &v, sizeof v); };
  put(0, std::int32_t(348));
  put(40, std::int16_t(3));
  for (int d = 1; d <= 3; ++d) put(40 + 2 * std::size_t(d), std::int16_t(n));
  put(70, std::int16_t(16));
  put(72, std::int16_t(32));
  for (int d = 1; d <= 3; ++d) put(76 + 4 * std::size_t(d), 1.5f);
  put(108, 352.0f);
  put(254, std::int16_t(1));
  const float srow[12] = {1.5f, 0, 0, 100, 0, 1.5f, 0, 0, 0, 0, 1.5f, -50};
  for (int i = 0; i < 12; ++i) put(280 + 4 * std::size_t(i), srow[i]);
  std::memcpy(h.data() + 344, "n+1\0", 4);
  const double c = (n - 1) / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const float f = float(r - 1.5 * std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c)));
        h.append(reinterpret_cast<const char*>(&f), 4);
      }
  return h;
}

class ExtractCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(PARE_BINARY)) << "build the `pare` target first: " << PARE_BINARY;
    dir_ = fs::temp_directory_path() / ("pare_extract_cli_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // The path in single quotes, for the shell.
  std::string q(const std::string& name) const {
    std::string r = "'";
    r += path(name);
    r += "'";
    return r;
  }
  void write(const std::string& name, const std::string& bytes) const {
    std::ofstream(path(name), std::ios::binary) << bytes;
  }
  int run(const std::string& args, std::string* err = nullptr) const {
    const std::string e = path("stderr.txt");
    std::string cmd = "'";
    cmd += PARE_BINARY;
    cmd += "' extract " + args + " 2>" + q("stderr.txt") + " >/dev/null";
    const int status = std::system(cmd.c_str());
    if (err) {
      std::ifstream in(e);
      *err = std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  fs::path dir_;
};

TEST_F(ExtractCli, SphereVolumeBecomesAClosedMeshInMillimetres) {
  write("ball.nii", sphere_nifti(24, 12.0));
  ASSERT_EQ(run(q("ball.nii") + " --iso 0 -o " + q("ball.ply") + " --largest --threads 2"), 0);
  auto m = io::read_mesh(path("ball.ply"));
  ASSERT_TRUE(m.is_ok()) << m.status().message();
  const auto t = metrics::analyze_topology(m.value());
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_TRUE(t.is_manifold());
  EXPECT_EQ(t.euler, 2);
  const Bounds b = compute_bounds(m->positions);
  // Centre at voxel 11.5 -> 100 + 17.25 mm; radius 12 mm.
  EXPECT_NEAR(0.5 * (b.min[0] + b.max[0]), 117.25, 0.05);
  EXPECT_NEAR(b.max[0] - b.min[0], 24.0, 0.2);
  EXPECT_NEAR(0.5 * (b.min[2] + b.max[2]), -50 + 17.25, 0.05);
}

TEST_F(ExtractCli, BrokenVolumeIsAClearError) {
  std::string bytes = sphere_nifti(8, 3.0);
  bytes.resize(1000);
  write("cut.nii", bytes);
  std::string err;
  EXPECT_EQ(run(q("cut.nii") + " --iso 0 -o " + q("x.ply"), &err), 1);
  EXPECT_NE(err.find("cut.nii: byte "), std::string::npos) << err;
  EXPECT_NE(err.find("truncated"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(path("x.ply")));
  EXPECT_EQ(run(q("cut.nii") + " -o " + q("x.ply"), &err), 2) << "--iso is required";
}

}  // namespace
}  // namespace pare
