// Faults seen from the command line, the way a user or a script meets them:
// a hostile input, an output directory that is missing or vanishes mid-job, a
// full disk during output or spill, a file-size limit, and a SIGTERM mid-job.
// Each must end with exit code 1 (or the signal, for SIGTERM), a message naming
// the file, no output file where there was none, an existing output file
// untouched, and no temporaries (".NAME.tmp-*" beside the output, "pare-spill-*"
// in the --temp-dir) left behind.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_run.h"
#include "common/shapes.h"
#include "pare/core/errno_text.h"
#include "pare/io/mesh_io.h"

namespace fs = std::filesystem;
using namespace pare;
using namespace pare::test;

namespace {

// Leftovers of an interrupted or failed job in `dir`: ".NAME.tmp-*" files and "pare-spill-*" directories.
std::vector<std::string> temporaries(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if ((n[0] == '.' && n.find(".tmp-") != std::string::npos) || n.rfind("pare-spill-", 0) == 0)
      out.push_back(e.path().string());
  }
  return out;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + " ";
  return s;
}

// A binary tetrahedron PLY, optionally cut short or with a hostile header.
std::string tetra_ply(std::string_view vertex_count = "4") {
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::string(vertex_count) +
                  "\nproperty float x\nproperty float y\nproperty float z\nelement face 4\n"
                  "property list uchar int vertex_indices\nend_header\n";
  const float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  s.append(reinterpret_cast<const char*>(p), sizeof p);
  const int t[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  for (int f = 0; f < 4; ++f) {
    s.push_back(char(3));
    s.append(reinterpret_cast<const char*>(t + 3 * f), 12);
  }
  return s;
}

bool names_file_and_place(const std::string& log, const std::string& path) {
  const std::size_t at = log.find(path + ":");
  if (at == std::string::npos) return false;
  const std::string_view rest = std::string_view(log).substr(at + path.size() + 1, 40);
  return rest.find("byte ") != std::string_view::npos || (!rest.empty() && rest[0] >= '0' && rest[0] <= '9');
}

class CliFaults : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(fs::exists(PARE_BINARY)) << "build the `pare` target first: " << PARE_BINARY; }
  Scratch dir_;
};

// ---- hostile input -------------------------------------------------------------

TEST_F(CliFaults, HostileInputsExit1NamingTheFileAndWriteNothing) {
  std::string nan_stl(84 + 50, '\0');
  nan_stl[80] = 1;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan_stl.data() + 84 + 12, &nan, 4);
  std::string billion = tetra_ply("1000000000");
  billion.resize(1024, '\0');
  const std::vector<std::pair<std::string, std::string>> inputs = {
      {"truncated.ply", tetra_ply().substr(0, tetra_ply().size() - 7)},
      {"billion.ply", billion},
      {"nan.stl", nan_stl},
      {"bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"},
      {"garbage.glb", "glTF\x02\0\0\0\xff\xff\xff\x7f"},
      {"garbage.pdrc", "\x89PDRC\r\n\x1a" + std::string(100, '\x01')},
  };
  for (const auto& [name, bytes] : inputs) {
    SCOPED_TRACE(name);
    const fs::path in = dir_ / name, out = dir_ / "out.ply", log = dir_ / "log.txt";
    spit(in, bytes);
    EXPECT_EQ(run_pare({"decimate", in.string(), "-o", out.string(), "--ratio", "2"}, log), 1) << slurp(log);
    EXPECT_TRUE(names_file_and_place(slurp(log), in.string())) << slurp(log);
    EXPECT_FALSE(fs::exists(out));
    // An existing output stays as it was.
    spit(out, "the previous result");
    EXPECT_EQ(run_pare({"decimate", in.string(), "-o", out.string(), "--ratio", "2"}, log), 1) << slurp(log);
    EXPECT_EQ(slurp(out), "the previous result");
    EXPECT_TRUE(temporaries(dir_.path()).empty()) << joined(temporaries(dir_.path()));
    fs::remove(out);
  }
}

TEST_F(CliFaults, HostileVolumesExit1NamingTheFileAndWriteNothing) {
  std::string nii(352, '\0');
  const std::int32_t sizeof_hdr = 348;
  std::memcpy(nii.data(), &sizeof_hdr, 4);
  const std::int16_t dim[4] = {3, 1000, 1000, 1000};
  std::memcpy(nii.data() + 40, dim, sizeof dim);
  const std::int16_t type[2] = {2, 8};
  std::memcpy(nii.data() + 70, type, sizeof type);
  const float vox = 352;
  std::memcpy(nii.data() + 108, &vox, 4);
  std::memcpy(nii.data() + 344, "n+1\0", 4);
  nii.resize(1024, '\0');
  for (const auto& [name, bytes] : std::vector<std::pair<std::string, std::string>>{
           {"billion.nii", nii},
           {"truncated.nii", nii.substr(0, 200)},
           {"huge.nrrd",
            "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1000 1000 1000\nencoding: raw\n\n" + std::string(64, '\1')}}) {
    SCOPED_TRACE(name);
    const fs::path in = dir_ / name, out = dir_ / "out.ply", log = dir_ / "log.txt";
    spit(in, bytes);
    EXPECT_EQ(run_pare({"extract", in.string(), "--iso", "1", "-o", out.string()}, log), 1) << slurp(log);
    EXPECT_TRUE(names_file_and_place(slurp(log), in.string())) << slurp(log);
    EXPECT_FALSE(fs::exists(out));
  }
}

// ---- the output directory -----------------------------------------------------------

TEST_F(CliFaults, AnOutputDirectoryThatDoesNotExistIsAnErrorNamingThePath) {
  const std::string in = write_sphere(dir_ / "in.ply", 3);
  const fs::path out = dir_ / "missing" / "out.ply", log = dir_ / "log.txt";
  // note: bad usage (exit 2), told before the input is read (issue 19).
  EXPECT_EQ(run_pare({"decimate", in, "-o", out.string(), "--ratio", "2"}, log), 2) << slurp(log);
  EXPECT_NE(slurp(log).find(out.string()), std::string::npos) << slurp(log);
  EXPECT_FALSE(fs::exists(dir_ / "missing")) << "pare created the output directory";
}

TEST_F(CliFaults, TheOutputDirectoryVanishingMidJobIsAnErrorNamingThePath) {
  const std::string in = write_sphere(dir_ / "in.ply", 7);
  const fs::path outdir = dir_ / "results", out = outdir / "out.ply", log = dir_ / "log.txt";
  fs::create_directories(outdir);
  Child c(pare_args({"decimate", in, "-o", out.string(), "--ratio", "8", "--threads", "1"}), log);
  // Once the input has been read, the output directory goes away.
  const auto t0 = std::chrono::steady_clock::now();
  while (slurp(log).find("read 100%") == std::string::npos && !c.finished() &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (c.finished()) GTEST_SKIP() << "the job ended before the directory could be removed";
  fs::remove_all(outdir);
  const int st = c.wait();
  ASSERT_TRUE(WIFEXITED(st)) << slurp(log);
  EXPECT_EQ(WEXITSTATUS(st), 1) << slurp(log);
  EXPECT_NE(slurp(log).find(out.string()), std::string::npos) << slurp(log);
  EXPECT_FALSE(fs::exists(outdir)) << "pare recreated the output directory";
}

// ---- a full disk and a file-size limit --------------------------------------------------

// A tmpfs of `bytes` at `at`, unmounted on destruction; ok() is false when mounting is refused.
class SmallDisk {
 public:
  SmallDisk(const fs::path& at, std::size_t bytes) : at_(at) {
    fs::create_directories(at);
    const std::string opts = "size=" + std::to_string(bytes) + ",mode=0755";
    mounted_ = ::mount("tmpfs", at.c_str(), "tmpfs", 0, opts.c_str()) == 0;
    if (!mounted_) why_ = pare::errno_text(errno);
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(at_.c_str(), MNT_DETACH);
  }
  bool ok() const { return mounted_; }
  const std::string& why() const { return why_; }

 private:
  fs::path at_;
  bool mounted_ = false;
  std::string why_;
};

class FullDiskOutput : public CliFaults, public ::testing::WithParamInterface<std::string> {};

TEST_P(FullDiskOutput, OnASmallTmpfsFailsCleanlyAndKeepsThePreviousFile) {
  const std::string in = write_sphere(dir_ / "in.ply", 6);  // 82k triangles
  const fs::path disk = dir_ / "disk", log = dir_ / "log.txt";
  SmallDisk small(disk, 16 << 10);  // the old file takes one page of the four
  if (!small.ok()) GTEST_SKIP() << "cannot mount a tmpfs here: " << small.why();
  const fs::path out = disk / ("out." + GetParam());
  spit(out, "the previous result");
  EXPECT_EQ(run_pare({"decimate", in, "-o", out.string(), "--ratio", "1.5"}, log), 1) << slurp(log);
  const std::string msg = slurp(log);
  EXPECT_NE(msg.find(out.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("No space left on device"), std::string::npos) << msg;
  EXPECT_EQ(slurp(out), "the previous result");
  EXPECT_TRUE(temporaries(disk).empty()) << joined(temporaries(disk));
}

TEST_P(FullDiskOutput, PastTheFileSizeLimitFailsCleanlyAndKeepsThePreviousFile) {
  const std::string in = write_sphere(dir_ / "in.ply", 6);
  const fs::path out = dir_ / ("out." + GetParam()), log = dir_ / "log.txt";
  spit(out, "the previous result");
  // ulimit -f counts 1 KiB blocks; pare ignores SIGXFSZ, so the write fails with EFBIG.
  const std::string script = "trap '' XFSZ; ulimit -f 8; exec '" + std::string(PARE_BINARY) + "' decimate '" + in +
                             "' -o '" + out.string() + "' --ratio 1.5";
  EXPECT_EQ(run_bash(script, log), 1) << slurp(log);
  const std::string msg = slurp(log);
  EXPECT_NE(msg.find(out.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("File too large"), std::string::npos) << msg;
  EXPECT_EQ(slurp(out), "the previous result");
  EXPECT_TRUE(temporaries(dir_.path()).empty()) << joined(temporaries(dir_.path()));
}

// Every writer: PLY, STL and OBJ through one buffer, the chunked Draco stream record by record, .drc and .glb.
INSTANTIATE_TEST_SUITE_P(EveryFormat, FullDiskOutput, ::testing::Values("ply", "stl", "obj", "pdrc", "drc", "glb"));

TEST_F(CliFaults, AFullTmpfsDuringSpillFailsCleanly) {
  const std::string in = write_sphere(dir_ / "in.ply", 7);  // 328k triangles, 3.9 MB of spill
  const fs::path disk = dir_ / "spill", out = dir_ / "out.ply", log = dir_ / "log.txt";
  SmallDisk small(disk, 1 << 20);
  if (!small.ok()) GTEST_SKIP() << "cannot mount a tmpfs here: " << small.why();
  spit(out, "the previous result");
  EXPECT_EQ(run_pare({"decimate", in, "-o", out.string(), "--ratio", "8", "--memory", "64M", "--chunk-triangles",
                      "20000", "--temp-dir", disk.string()},
                     log),
            1)
      << slurp(log);
  EXPECT_NE(slurp(log).find("No space left on device"), std::string::npos) << slurp(log);
  EXPECT_EQ(slurp(out), "the previous result");
  EXPECT_TRUE(temporaries(disk).empty()) << joined(temporaries(disk));
  EXPECT_TRUE(temporaries(dir_.path()).empty()) << joined(temporaries(dir_.path()));
}

// ---- SIGTERM ----------------------------------------------------------------------

// Waits until `ready` holds or the child ends; false if it ended first.
template <typename Ready>
bool wait_for(Child& c, Ready ready, double seconds = 120) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!ready()) {
    if (c.finished()) return false;
    if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(seconds)) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

bool has_entry_starting(const fs::path& dir, std::string_view prefix, std::string_view contains = "") {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) == 0 && n.find(contains) != std::string::npos) return true;
  }
  return false;
}

// A scheduler's SIGTERM mid-job: the handler removes the registered spill
// file and directory, and the process still dies of SIGTERM so the parent
// sees why.
TEST_F(CliFaults, SigtermWhileSpillingRemovesTheSpillAndKeepsThePreviousOutput) {
  const std::string in = write_sphere(dir_ / "in.ply", 8);  // 1.3M triangles
  const fs::path spill = dir_ / "spill", out = dir_ / "out.ply", log = dir_ / "log.txt";
  fs::create_directories(spill);
  spit(out, "the previous result");
  Child c(pare_args({"decimate", in, "-o", out.string(), "--ratio", "8", "--memory", "64M", "--chunk-triangles",
                     "50000", "--temp-dir", spill.string()}),
          log);
  if (!wait_for(c, [&] { return has_entry_starting(spill, "pare-spill-"); }))
    GTEST_SKIP() << "the job ended before it spilled: " << slurp(log);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  c.signal(SIGTERM);
  const int st = c.wait();
  EXPECT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGTERM) << "wait status " << st;
  EXPECT_NE(slurp(log).find("terminated (SIGTERM)"), std::string::npos) << slurp(log);
  EXPECT_NE(slurp(log).find("removed temporary"), std::string::npos) << slurp(log);
  EXPECT_EQ(slurp(out), "the previous result");
  EXPECT_TRUE(temporaries(spill).empty()) << "left after SIGTERM: " << joined(temporaries(spill));
  EXPECT_TRUE(temporaries(dir_.path()).empty()) << "left after SIGTERM: " << joined(temporaries(dir_.path()));
}

TEST_F(CliFaults, SigtermWhileWritingTheOutputRemovesTheTemporary) {
  const std::string in = write_sphere(dir_ / "in.ply", 8);
  const fs::path outdir = dir_ / "results", out = outdir / "out.obj", log = dir_ / "log.txt";
  fs::create_directories(outdir);
  spit(out, "the previous result");
  // A large text output: --ratio 1.1 keeps most of the 1.3M triangles.
  Child c(pare_args({"decimate", in, "-o", out.string(), "--ratio", "1.1"}), log);
  if (!wait_for(c, [&] { return has_entry_starting(outdir, ".out.obj.tmp-"); }))
    GTEST_SKIP() << "the output write was too short to interrupt: " << slurp(log);
  c.signal(SIGTERM);
  const int st = c.wait();
  EXPECT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGTERM) << "wait status " << st;
  EXPECT_NE(slurp(log).find("terminated (SIGTERM)"), std::string::npos) << slurp(log);
  EXPECT_NE(slurp(log).find("removed temporary"), std::string::npos) << slurp(log);
  EXPECT_EQ(slurp(out), "the previous result");
  EXPECT_TRUE(temporaries(outdir).empty()) << "left after SIGTERM: " << joined(temporaries(outdir));
}

// ---- regressions ------------------------------------------------------------------

// Found by fuzz_ply_stream: faces before vertices in a PLY came out of
// `pare decimate` as an empty mesh, with exit code 0.
TEST_F(CliFaults, PlyWithFacesBeforeVerticesKeepsItsTrianglesThroughDecimate) {
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement face 4\nproperty list uchar int vertex_indices\n"
      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  const int t[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  for (int f = 0; f < 4; ++f) {
    ply.push_back(char(3));
    ply.append(reinterpret_cast<const char*>(t + 3 * f), 12);
  }
  const float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  ply.append(reinterpret_cast<const char*>(p), sizeof p);
  const fs::path in = dir_ / "faces_first.ply", out = dir_ / "out.ply", log = dir_ / "log.txt";
  spit(in, ply);
  ASSERT_EQ(run_pare({"decimate", in.string(), "-o", out.string(), "--ratio", "2"}, log), 0) << slurp(log);
  Result<Mesh> m = io::read_mesh(out.string());
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->triangle_count(), 4u) << "a tetrahedron has nothing to remove";
}

}  // namespace
