// The error map: each vertex's distance to the reference surface, the colour
// ramp, and `pare compare A B --error-map out.ply` writing both into a PLY.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/shapes.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/error_map.h"

namespace pare {
namespace {

namespace fs = std::filesystem;

// A 10 mm grid in z = 0 with its centre vertex (5, 5) raised by `lift` mm:
// that vertex is `lift` from the flat grid, every other vertex is on it.
constexpr int kN = 10;
constexpr VertexIndex kCentre = 5 * (kN + 1) + 5;

Mesh lifted_grid(float lift) {
  Mesh m = test::grid(kN, 10.0f);
  m.positions[3 * kCentre + 2] = lift;
  return m;
}

const VertexAttribute* find_attribute(const Mesh& m, const std::string& name) {
  for (const VertexAttribute& a : m.attributes)
    if (a.name == name || (a.component_names.size() == 1 && a.component_names[0] == name)) return &a;
  return nullptr;
}

float distance_of(const Mesh& m, VertexIndex v) {
  const VertexAttribute* a = find_attribute(m, "distance");
  float d = -1;
  if (a && a->type == ScalarType::Float32) std::memcpy(&d, a->data.data() + v * sizeof(float), sizeof d);
  return d;
}

TEST(ErrorMap, RaisedVertexIsItsLiftAwayAndTheRestOnTheSurface) {
  const Mesh flat = test::grid(kN, 10.0f);
  Result<std::vector<float>> d = metrics::vertex_distances(lifted_grid(0.3f), flat);
  ASSERT_TRUE(d) << d.status().message();
  ASSERT_EQ(d->size(), flat.vertex_count());
  for (std::size_t v = 0; v < d->size(); ++v) EXPECT_FLOAT_EQ((*d)[v], v == kCentre ? 0.3f : 0.0f) << "vertex " << v;
}

// The decimation case: a result that keeps only vertices of the input (here
// the flat grid, every vertex on the input) still shows the error where an
// input vertex (the raised centre) is off it.
TEST(ErrorMap, DeletedVertexErrorShowsOnTheResultAndTheRampRunsBlueToRed) {
  const auto blue = metrics::error_colour(0, 1), red = metrics::error_colour(1, 1), past = metrics::error_colour(5, 1);
  EXPECT_GT(blue[2], blue[0]);
  EXPECT_GT(red[0], red[2]);
  EXPECT_EQ(past, red);

  const Result<metrics::ErrorMap> map = metrics::error_map(test::grid(kN, 10.0f), lifted_grid(0.3f));
  ASSERT_TRUE(map) << map.status().message();
  EXPECT_FLOAT_EQ(float(map->max_mm), 0.3f);
  EXPECT_FLOAT_EQ(float(map->scale_mm), 0.3f);
  EXPECT_FLOAT_EQ(distance_of(map->mesh, kCentre), 0.3f);
  EXPECT_FLOAT_EQ(distance_of(map->mesh, 0), 0.0f) << "a corner far from the raised vertex";
  const VertexAttribute* colour = nullptr;
  for (const VertexAttribute& a : map->mesh.attributes)
    if (a.semantic == AttributeSemantic::Color) colour = &a;
  ASSERT_NE(colour, nullptr);
  EXPECT_EQ(std::uint8_t(colour->data[3 * kCentre]), red[0]);
  EXPECT_EQ(std::uint8_t(colour->data[0 + 2]), blue[2]);

  // Same meshes, same values, whatever the order of the work.
  Result<std::vector<float>> again = metrics::vertex_errors(test::grid(kN, 10.0f), lifted_grid(0.3f));
  ASSERT_TRUE(again);
  for (std::size_t v = 0; v < again->size(); ++v) EXPECT_EQ((*again)[v], distance_of(map->mesh, VertexIndex(v)));
}

TEST(ErrorMap, ReferenceWithoutTrianglesAndBadIndicesAreErrors) {
  EXPECT_FALSE(metrics::vertex_distances(lifted_grid(1), Mesh{}));
  Mesh bad = lifted_grid(1);
  bad.triangles[4] = 100000;
  const auto r = metrics::vertex_distances(bad, test::grid(kN, 10.0f));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidInput);
}

TEST(ErrorMap, CompareWritesThePlyMeshLabReads) {
  ASSERT_TRUE(fs::exists(PARE_BINARY)) << "build the `pare` target first: " << PARE_BINARY;
  const fs::path dir = fs::temp_directory_path() / ("pare_error_map_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string a = (dir / "a.ply").string(), b = (dir / "b.ply").string(), out = (dir / "map.ply").string();
  // A: the input with a raised vertex; B: a result that left it out (here: kept flat).
  ASSERT_TRUE(io::write_mesh(lifted_grid(0.25f), a));
  ASSERT_TRUE(io::write_mesh(test::grid(kN, 10.0f), b));
  const std::string cmd = std::string("'") + PARE_BINARY + "' compare '" + a + "' '" + b + "' --json --error-map '" +
                          out + "' >/dev/null 2>'" + (dir / "err.txt").string() + "'";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);

  std::ifstream in(out, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string header = text.substr(0, text.find("end_header"));
  EXPECT_NE(header.find("property float distance"), std::string::npos) << header;
  EXPECT_NE(header.find("property uchar red"), std::string::npos) << header;
  const Result<Mesh> back = io::read_mesh(out);
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->triangle_count(), test::grid(kN, 10.0f).triangle_count());
  EXPECT_FLOAT_EQ(distance_of(back.value(), kCentre), 0.25f);
  EXPECT_FLOAT_EQ(distance_of(back.value(), 0), 0.0f);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace pare
