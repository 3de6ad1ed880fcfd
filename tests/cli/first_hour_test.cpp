// A new user's first hour (issue 19), from the command line: the README's
// test script, errors that stop a job before any work, values a person would
// not mean refused in words, volumes described with isovalues to start
// from, outputs that say what they are, and the smaller things. Each case
// asserts the exit code and the message.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <numeric>
#include <string>
#include <thread>

#include "cli_run.h"
#include "common/shapes.h"
#include "pare/io/mesh_io.h"

using namespace pare;
using namespace pare::test;
using nlohmann::json;

namespace {

const fs::path kRoot = fs::path(PARE_TEST_DATA_DIR).parent_path().parent_path();
const std::string kHead = "/usr/share/mricron/templates/ch2.nii.gz";  // Debian's mricron-data
const std::string kWuson = "/usr/share/assimp/models/PLY/Wuson.ply";  // Debian's assimp-testmodels
constexpr auto npos = std::string::npos;

class FirstHour : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(fs::exists(PARE_BINARY)) << "build the `pare` target first: " << PARE_BINARY; }
  int pare(std::initializer_list<std::string> args) { return run_pare(args, dir_ / "log.txt"); }
  int pare(const std::vector<std::string>& args) { return run_pare(args, dir_ / "log.txt"); }
  int bash(const std::string& script) { return run_bash(script, dir_ / "log.txt"); }
  std::string log() const { return slurp(dir_ / "log.txt"); }
  std::string path(const std::string& leaf) const { return (dir_ / leaf).string(); }
  std::string sphere(const std::string& leaf, int subdivisions) { return write_sphere(dir_ / leaf, subdivisions); }
  Scratch dir_;
};

// Every triangle of `m` with its own three corners, as some exporters write.
Mesh soup(const Mesh& m) {
  Mesh s;
  for (VertexIndex v : m.triangles) {
    s.positions.insert(s.positions.end(), m.positions.begin() + 3 * v, m.positions.begin() + 3 * v + 3);
    s.triangles.push_back(VertexIndex(s.triangles.size()));
  }
  return s;
}

}  // namespace

// ---- 1. the test script -------------------------------------------------------------

TEST_F(FirstHour, TheTestScriptFailsAPhaseThatRanNoTestAndCountsTheOthers) {
  fs::create_directories(dir_ / "none");
  fs::create_directories(dir_ / "two");
  spit(dir_ / "none" / "CTestTestfile.cmake", "# a build configured without its tests\n");
  spit(dir_ / "two" / "CTestTestfile.cmake", "add_test(a \"/bin/true\")\nadd_test(b \"/bin/true\")\n");
  const std::string pre =
      "source '" + (kRoot / "scripts" / "common.sh").string() + "' && PARE_TEST_SUMMARY='" + path("summary") + "' && ";
  EXPECT_NE(bash(pre + "pare_ctest Empty '" + path("l0") + "' --test-dir '" + path("none") + "'"), 0) << log();
  EXPECT_NE(log().find("Empty: FAILED, no test ran"), npos) << log();
  EXPECT_EQ(bash(pre + "pare_ctest Two '" + path("l1") + "' --test-dir '" + path("two") + "'"), 0) << log();
  EXPECT_EQ(slurp(dir_ / "summary"), "Two: 2 tests passed\n");
}

TEST_F(FirstHour, TheDemoAndTestScriptsSetTheTestsOptionAndInstallOnlyWhatTheyNeed) {
  for (const char* script : {"demo.sh", "test.sh"})
    EXPECT_NE(slurp(kRoot / "scripts" / script).find("-DPARE_BUILD_TESTS="), npos) << script;
  ASSERT_EQ(bash("source '" + (kRoot / "scripts" / "common.sh").string() +
                 "' && echo \"demo: ${PARE_DEMO_PACKAGES[*]}\" && echo \"test: ${PARE_TEST_PACKAGES[*]}\""),
            0)
      << log();
  const std::string out = log();
  const std::string demo = out.substr(0, out.find("\ntest: "));
  for (const char* heavy : {"chromium", "nodejs", "openmpi", "gtest"})
    EXPECT_EQ(demo.find(heavy), npos) << heavy << " is installed by the demo: " << out;
  EXPECT_NE(out.find("mricron-data"), npos) << out;
  EXPECT_NE(out.substr(demo.size()).find("chromium"), npos) << out;
}

// ---- 2 and 7. -o decides the daemon's format; the daemon's start line -------------------

TEST_F(FirstHour, SubmitTakesTheFormatFromTheOutputsExtensionOrRefusesAMismatch) {
  const std::string in = sphere("in.ply", 3), spool = path("spool");
  EXPECT_EQ(
      pare({"submit", in, "--ratio", "2", "--wait", "-o", path("small.drc"), "--format", "ply", "--spool", spool}), 2);
  EXPECT_NE(log().find("--format ply does not match -o " + path("small.drc")), npos) << log();
  EXPECT_EQ(pare({"submit", in, "--wait", "-o", path("small.xyz"), "--spool", spool}), 2);
  EXPECT_NE(log().find("cannot tell the format from the extension"), npos) << log();
  EXPECT_EQ(pare({"submit", in, "--wait", "-o", path("missing/small.ply"), "--spool", spool}), 2);
  EXPECT_NE(log().find("does not exist"), npos) << log();
  EXPECT_EQ(pare({"submit", "--help"}), 0);
  EXPECT_NE(log().find("ply, stl, obj, drc, pdrc, glb"), npos) << log();

  Child daemon(pare_args({"serve", "--spool", spool, "--port", "0", "--jobs", "1"}), dir_ / "daemon.txt");
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(dir_ / "spool" / "daemon.json") && !daemon.finished() &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(dir_ / "spool" / "daemon.json")) << slurp(dir_ / "daemon.txt");
  EXPECT_EQ(pare({"submit", in, "--ratio", "2", "--wait", "-o", path("small.drc"), "--spool", spool}), 0) << log();
  io::ReadInfo info;
  Result<Mesh> out = io::read_mesh(path("small.drc"), &info);
  ASSERT_TRUE(out) << out.status().message();
  EXPECT_EQ(info.format, io::Format::Drc);
  daemon.signal(SIGTERM);
  daemon.wait();
  EXPECT_NE(slurp(dir_ / "daemon.txt").find("results kept 7 days"), npos) << slurp(dir_ / "daemon.txt");
}

// ---- 3 and 8. mistakes stop the job before the input is read ----------------------------

TEST_F(FirstHour, OutputAndOptionMistakesStopTheJobBeforeTheInputIsRead) {
  // note: the input does not exist: had pare read it first, the error would be about it, with exit 1.
  const std::string mesh = path("not_there.ply"), volume = path("not_there.nii.gz");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"decimate", mesh, "-o", path("missing_dir/x.ply"), "--ratio", "2"},
       "the directory '" + path("missing_dir") + "' does not exist"},
      {{"decimate", mesh, "-o", path("x.xyz"), "--ratio", "2"}, "x.xyz: cannot tell the format from the extension"},
      {{"decimate", mesh, "-o", path("x.ply"), "--ratio", "8.5", "--target-triangles", "1000"},
       "--ratio and --target-triangles are two targets; give one"},
      {{"decimate", mesh, "-o", path("x.ply"), "--iso", "100"}, "--iso applies to a volume input"},
      {{"decimate", mesh, "-o", path("x.stl"), "--big-endian"}, "--big-endian applies to PLY outputs"},
      {{"decimate", mesh, "-o", path("x.ply"), "--quantization", "12"}, "--quantization applies to Draco outputs"},
      {{"decimate", mesh, "-o", path("x.drc"), "--ascii"}, "--ascii applies to PLY and STL outputs"},
      {{"decimate", volume, "-o", path("x.ply"), "--ratio", "2"}, "a volume needs --iso"},
      {{"extract", volume, "-o", path("x.ply")}, "--iso is required"},
      {{"extract", volume, "--iso", "100", "-o", path("missing_dir/x.ply")}, "does not exist"},
      {{"partition", mesh, "--out", path("chunks"), "--ratio", "2", "--target-triangles", "9"}, "two targets"},
  };
  for (const auto& [args, message] : cases) {
    EXPECT_EQ(pare(args), 2) << args[0] << " " << args[3] << ": " << log();
    EXPECT_NE(log().find(message), npos) << log();
    EXPECT_EQ(log().find("not_there.ply:"), npos) << "the input was read first: " << log();
  }
}

// ---- 4. nonsense, in words a person would write -----------------------------------------

TEST_F(FirstHour, NonsenseValuesAreRefusedInWordsAPersonWouldWrite) {
  const std::string in = sphere("in.ply", 2), out = path("out.ply");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"decimate", in, "-o", out, "--ratio", "0.5"}, "--ratio: '0.5' is not a number above 1"},
      {{"decimate", in, "-o", out, "--ratio", "1"}, "--ratio: '1' is not a number above 1"},
      {{"decimate", in, "-o", out, "--threads", "-1"}, "--threads: '-1' is not a whole number from 0 to 1024"},
      {{"extract", in, "--iso", "1", "-o", out, "--threads", "-1"},
       "--threads: '-1' is not a whole number from 0 to 1024"},
      {{"extract", in, "--iso", "1", "-o", out, "--smooth", "abc"}, "--smooth: 'abc' is not a number of at least 0"},
      {{"compare", in, in, "--threads", "abc"}, "--threads: 'abc' is not a whole number from 0 to 1024"},
      {{"demo", "--threads", "-1"}, "--threads: '-1' is not a whole number from 0 to 1024"},
      {{"serve", "--port", "70000"}, "--port: '70000' is not a whole number from 0 to 65535"},
  };
  for (const auto& [args, message] : cases) {
    EXPECT_EQ(pare(args), 2) << log();
    EXPECT_NE(log().find(message), npos) << log();
    EXPECT_EQ(log().find("179769"), npos) << "a 300-digit bound: " << log();
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(FirstHour, ATargetAtOrAboveTheInputSaysNothingWasRemoved) {
  const std::string in = sphere("in.ply", 2);  // 320 triangles
  EXPECT_EQ(pare({"decimate", in, "-o", path("out.ply"), "--target-triangles", "5000000"}), 0) << log();
  EXPECT_NE(log().find("--target-triangles 5000000 is not below the input's 320 triangles: nothing was removed"), npos)
      << log();
}

// ---- 5. help to choose an isovalue ----------------------------------------------------

TEST_F(FirstHour, InfoOnAVolumeDescribesItsValuesAndSuggestsIsovalues) {
  if (!fs::exists(kHead)) GTEST_SKIP() << kHead << " (Debian's mricron-data) is not installed";
  ASSERT_EQ(pare({"info", kHead}), 0) << log();
  for (const char* line : {"orientation           RAS", "histogram", "suggested --iso", "otsu: Otsu"})
    EXPECT_NE(log().find(line), npos) << line << " in\n" << log();
  ASSERT_EQ(pare({"info", kHead, "--json"}), 0) << log();
  const json j = json::parse(log());
  const auto counts = j.at("histogram").at("counts").get<std::vector<std::uint64_t>>();
  EXPECT_EQ(std::accumulate(counts.begin(), counts.end(), std::uint64_t{0}), 181ull * 217 * 181);
  EXPECT_EQ(j.at("orientation"), "RAS");
  ASSERT_GE(j.at("suggested_iso").size(), 1u) << j.dump();
  const json& otsu = j.at("suggested_iso").at(0);
  EXPECT_EQ(otsu.at("name"), "otsu");
  // The head's skin lies between the background (0) and the brightest tissue (254).
  EXPECT_GT(otsu.at("value").get<double>(), 5);
  EXPECT_LT(otsu.at("value").get<double>(), 120);
}

TEST_F(FirstHour, AnIsovalueOutsideTheVolumeIsAnErrorGivingItsValues) {
  if (!fs::exists(kHead)) GTEST_SKIP() << kHead << " (Debian's mricron-data) is not installed";
  const std::string message = "no voxel is on both sides of iso 100000: the values run from 0 to 254";
  EXPECT_EQ(pare({"extract", kHead, "--iso", "100000", "-o", path("empty.ply")}), 1) << log();
  EXPECT_NE(log().find(message), npos) << log();
  EXPECT_FALSE(fs::exists(path("empty.ply")));
  EXPECT_EQ(pare({"decimate", kHead, "--iso", "100000", "--ratio", "2", "-o", path("empty.ply")}), 1) << log();
  EXPECT_NE(log().find(message), npos) << log();
  EXPECT_FALSE(fs::exists(path("empty.ply")));
}

// ---- 6. outputs that say what they are ------------------------------------------------

TEST_F(FirstHour, MeasureDecodesTheWrittenDracoFileAndGivesItsQuantization) {
  const std::string in = sphere("in.ply", 4), report = path("report.json");
  ASSERT_EQ(pare({"decimate", in, "-o", path("out.drc"), "--ratio", "2", "--measure", "--quantization", "10",
                  "--report", report}),
            0)
      << log();
  EXPECT_NE(log().find("quantized to 10 bits"), npos) << log();
  json m = json::parse(slurp(report)).at("measure");
  EXPECT_EQ(m.at("measured"), "the output decoded from its file");
  EXPECT_EQ(m.at("quantization_bits"), 10);
  // sqrt(3)/2 of a step of the longest side (2, the sphere's) over 2^10 - 1 steps
  EXPECT_NEAR(m.at("quantization_error_mm").get<double>(), std::sqrt(3.0) / 2 * 2.0 / 1023, 2e-4);
  EXPECT_GT(m.at("hausdorff").at("symmetric").get<double>(), 0);
  EXPECT_EQ(m.at("files").at("b"), path("out.drc"));
  EXPECT_GE(m.at("zero_area_triangles").get<int>(), m.at("zero_area_before_encoding").get<int>());

  ASSERT_EQ(pare({"decimate", in, "-o", path("out.ply"), "--ratio", "2", "--measure", "--report", report}), 0) << log();
  m = json::parse(slurp(report)).at("measure");
  EXPECT_EQ(m.at("measured"), "the output before encoding");
  EXPECT_FALSE(m.contains("quantization_bits"));
}

TEST_F(FirstHour, InfoSaysWhyADracoFileHasZeroAreaTriangles) {
  // A large triangle and a tiny one: 8-bit quantization puts the tiny one's corners on one grid point.
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0.5f, 0.5f, 0.5f, 0.5001f, 0.5f, 0.5f, 0.5f, 0.5001f, 0.5f};
  m.triangles = {0, 1, 2, 3, 4, 5};
  io::WriteOptions w;
  w.quantization_bits = 8;
  ASSERT_TRUE(io::write_mesh(m, path("tiny.drc"), w));
  ASSERT_EQ(pare({"info", path("tiny.drc"), "--json"}), 0) << log();
  ASSERT_GE(json::parse(log()).at("degenerate_triangles").get<int>(), 1) << log();
  ASSERT_EQ(pare({"info", path("tiny.drc")}), 0) << log();
  EXPECT_NE(log().find("have no area (in a Draco file mostly quantization's doing: two corners on one grid point"), npos) << log();
}

TEST_F(FirstHour, CompareJsonNamesItsTwoFiles) {
  const std::string a = sphere("a.ply", 2), b = sphere("b.ply", 3);
  ASSERT_EQ(run_pare({"compare", a, b, "--json"}, dir_ / "out.json"), 0) << slurp(dir_ / "out.json");
  const json j = json::parse(slurp(dir_ / "out.json"));
  EXPECT_EQ(j.at("files").at("a"), a);
  EXPECT_EQ(j.at("files").at("b"), b);
}

// ---- 7. the report's resolved values ---------------------------------------------------

TEST_F(FirstHour, TargetModeReportsTheErrorScheduleItResolvedInMm) {
  const std::string in = sphere("in.ply", 3), report = path("report.json");
  ASSERT_EQ(pare({"decimate", in, "-o", path("out.ply"), "--ratio", "4", "--report", report}), 0) << log();
  const json r = json::parse(slurp(report));
  const json& p = r.at("parameters");
  const double diagonal = r.at("bounding_box_diagonal_mm").get<double>();
  EXPECT_DOUBLE_EQ(p.at("initial_error_mm").get<double>(), 0.0005 * diagonal);
  EXPECT_DOUBLE_EQ(p.at("error_increment_mm").get<double>(), 0.0005 * diagonal);
  EXPECT_DOUBLE_EQ(p.at("max_error_mm").get<double>(), diagonal);
}

// ---- 8. smaller things -----------------------------------------------------------------

TEST_F(FirstHour, AnUnknownCommandIsNamedWithTheCommands) {
  EXPECT_EQ(pare({"frobnicate"}), 2);
  EXPECT_NE(log().find("'frobnicate' is not a command; the commands are: decimate, partition"), npos) << log();
}

TEST_F(FirstHour, ATriangleSoupIsCalledOneAndWeldMakesItDecimable) {
  const Mesh sphere_mesh = icosphere(3);
  ASSERT_TRUE(io::write_mesh(soup(sphere_mesh), path("soup.ply")));
  EXPECT_EQ(pare({"decimate", path("soup.ply"), "-o", path("out.ply"), "--ratio", "4"}), 0) << log();
  EXPECT_NE(log().find("(a triangle soup)"), npos) << log();
  EXPECT_NE(log().find("`pare weld " + path("soup.ply") + " -o welded.ply`"), npos) << log();

  ASSERT_EQ(pare({"weld", path("soup.ply"), "-o", path("welded.ply")}), 0) << log();
  Result<Mesh> welded = io::read_mesh(path("welded.ply"));
  ASSERT_TRUE(welded) << welded.status().message();
  EXPECT_EQ(welded->vertex_count(), sphere_mesh.vertex_count());
  EXPECT_EQ(welded->triangle_count(), sphere_mesh.triangle_count());
  ASSERT_EQ(pare({"decimate", path("welded.ply"), "-o", path("out.ply"), "--ratio", "4"}), 0) << log();
  EXPECT_EQ(log().find("triangle soup"), npos) << log();
  Result<Mesh> out = io::read_mesh(path("out.ply"));
  ASSERT_TRUE(out);
  EXPECT_LE(out->triangle_count(), sphere_mesh.triangle_count() / 2);

  if (!fs::exists(kWuson)) GTEST_SKIP() << kWuson << " (Debian's assimp-testmodels) is not installed";
  EXPECT_EQ(pare({"info", kWuson}), 0) << log();
  EXPECT_NE(log().find("11184 vertices for 3732 triangles"), npos) << log();
}
