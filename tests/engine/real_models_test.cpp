// Invariants on real meshes (3.6: decimation never changes topology): every
// PLY, STL and OBJ from Debian's assimp-testmodels that reads and has at least
// 100 triangles is decimated to a quarter of its triangles, with the normal
// criterion on and off, and must keep its Euler characteristic, boundary loops
// and components, gain no non-manifold edges or vertices, no duplicate and no
// degenerate triangles, and give the same bytes on a rerun. Skipped when the
// package is not installed (CI installs it).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "engine_fixtures.h"
#include "pare/io/mesh_io.h"

using namespace pare;
namespace fs = std::filesystem;

namespace {

const fs::path kModels = "/usr/share/assimp/models";

struct Model {
  std::string name;  // relative to kModels
  Mesh mesh;
};

// Every model there that reads and is big enough to be worth decimating, in name order.
std::vector<Model> real_models() {
  std::vector<Model> out;
  for (const char* sub : {"PLY", "STL", "OBJ"}) {
    if (!fs::is_directory(kModels / sub)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(kModels / sub))
      if (e.is_regular_file() && io::format_from_path(e.path().string()) != io::Format::Unknown)
        files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& p : files) {
      auto r = io::read_mesh(p.string());
      if (!r || r->triangle_count() < 100) continue;
      out.push_back({fs::relative(p, kModels).string(), std::move(r.value())});
    }
  }
  return out;
}

engine::Parameters quarter_of(const Mesh& m, bool normal) {
  engine::Parameters p;
  p.target_triangles = m.triangle_count() / 4;
  p.normal_criterion = normal;
  return p;
}

std::string describe(const std::string& model, bool normal) {
  return model + " (target " + "tris/4, normal criterion " + (normal ? "on" : "off") + ")";
}

// The invariants, as failures naming the model. Returns the output's triangle count.
std::size_t expect_invariants(const Mesh& in, const engine::Parameters& p, const std::string& what) {
  const engine::Output o = engine::decimate(test::input_of(in), p);
  const Mesh out = test::mesh_of(o);
  const auto a = metrics::analyze_topology(in);
  const auto b = metrics::analyze_topology(out);
  EXPECT_EQ(b.euler, a.euler) << what;
  EXPECT_EQ(b.boundary_loops, a.boundary_loops) << what;
  EXPECT_EQ(b.components, a.components) << what;
  EXPECT_LE(b.non_manifold_edges, a.non_manifold_edges) << what;
  EXPECT_LE(b.non_manifold_vertices, a.non_manifold_vertices) << what;
  EXPECT_LE(b.duplicate_triangles, a.duplicate_triangles) << what;
  EXPECT_LE(b.degenerate_triangles, a.degenerate_triangles) << what;
  EXPECT_LE(out.triangle_count(), in.triangle_count()) << what;

  const engine::Output again = engine::decimate(test::input_of(in), p);
  EXPECT_TRUE(again.triangles == o.triangles) << what << ": triangles differ on a rerun";
  EXPECT_TRUE(again.positions == o.positions) << what << ": positions differ on a rerun";
  EXPECT_TRUE(again.vertex_map == o.vertex_map) << what << ": vertex map differs on a rerun";
  return out.triangle_count();
}

}  // namespace

class RealModels : public ::testing::TestWithParam<bool> {};

TEST_P(RealModels, DecimatingToAQuarterKeepsTopologyAndIsDeterministic) {
  if (!fs::is_directory(kModels)) GTEST_SKIP() << kModels << " is missing (apt-get install assimp-testmodels)";
  const bool normal = GetParam();
  const std::vector<Model> models = real_models();
  // The package holds about ten such models; none found means the reader broke.
  ASSERT_GE(models.size(), 8u);
  std::size_t in = 0, out = 0;
  for (const Model& m : models) {
    in += m.mesh.triangle_count();
    out += expect_invariants(m.mesh, quarter_of(m.mesh, normal), describe(m.name, normal));
  }
  // Some models cannot lose much (unwelded triangle soups, thin parts), but
  // overall the engine must have had work to do, or the invariants prove nothing.
  EXPECT_LT(out, in * 4 / 5) << out << " of " << in << " triangles left";
}

INSTANTIATE_TEST_SUITE_P(NormalCriterion, RealModels, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "On" : "Off"; });
