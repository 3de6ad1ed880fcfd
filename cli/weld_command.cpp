#include "weld_command.h"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <cstring>
#include <string>
#include <unordered_map>
#include <vector>

#include "command_impl.h"
#include "pare/io/mesh_io.h"
#include "pare/pipeline/options.h"

namespace pare::cli {
namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

struct WeldStats {
  std::size_t vertices_before = 0, vertices_after = 0, triangles_dropped = 0;
};

// The bytes that decide whether two vertices are one: the position (with -0
// read as 0) and, when `exact`, every attribute's value too.
std::string vertex_key(const Mesh& m, std::size_t v, bool exact) {
  std::string key(12, '\0');
  for (std::size_t a = 0; a < 3; ++a) {
    const float x = m.positions[3 * v + a] + 0.0f;
    std::memcpy(key.data() + 4 * a, &x, 4);
  }
  if (exact)
    for (const VertexAttribute& at : m.attributes)
      key.append(reinterpret_cast<const char*>(at.data.data() + v * at.stride()), at.stride());
  return key;
}

// Every vertex goes to the first vertex with its key; a triangle two of whose
// corners become one vertex has no area left and is dropped. Deterministic:
// vertices are visited in index order and keep that order.
WeldStats weld(Mesh& m, bool exact) {
  WeldStats s;
  const std::size_t n = m.vertex_count();
  s.vertices_before = n;
  std::unordered_map<std::string, VertexIndex> first;
  first.reserve(n);
  std::vector<VertexIndex> dense(n, kInvalidVertex), to(n);
  VertexIndex kept = 0;
  for (std::size_t v = 0; v < n; ++v) {
    const auto [it, added] = first.try_emplace(vertex_key(m, v, exact), VertexIndex(v));
    if (added) dense[v] = kept++;
    to[v] = dense[it->second];
  }
  std::vector<VertexIndex> tris;
  tris.reserve(m.triangles.size());
  for (std::size_t t = 0; t + 2 < m.triangles.size(); t += 3) {
    const VertexIndex a = to[m.triangles[t]], b = to[m.triangles[t + 1]], c = to[m.triangles[t + 2]];
    if (a == b || b == c || a == c) {
      ++s.triangles_dropped;
      continue;
    }
    tris.insert(tris.end(), {a, b, c});
  }
  compact_vertices(m, dense, kept);
  m.triangles = std::move(tris);
  s.vertices_after = kept;
  return s;
}

}  // namespace

struct WeldArgs {
  explicit WeldArgs(CLI::App& app);
  bool parsed() const { return sub->parsed(); }
  int run();

  CLI::App* sub = nullptr;
  std::string input, output;
  bool exact = false, ascii = false;
};

WeldArgs::WeldArgs(CLI::App& app) {
  sub = app.add_subcommand("weld", "Merge vertices at the same position (a triangle soup into a surface)");
  sub->add_option("input", input, "Input mesh (.ply, .stl, .obj, .drc, .pdrc, .glb)")->required();
  sub->add_option("-o,--output", output, "Output mesh; format by extension")->required();
  sub->add_flag("--exact", exact,
                "Merge only vertices whose attributes (normals, texture coordinates, colours) are equal too; "
                "by default a merged vertex keeps the attributes of the first of its copies");
  sub->add_flag("--ascii", ascii, "Write ASCII PLY/STL instead of binary");
}

int WeldArgs::run() {
  if (Status s = pipeline::check_output_path(output); !s) {
    spdlog::error("{}", s.message());
    return kExitUsage;
  }
  Result<Mesh> m = io::read_mesh(input);
  if (!m) {
    spdlog::error("{}", m.status().message());
    return kExitFailure;
  }
  Mesh mesh = std::move(m).value();
  const WeldStats s = weld(mesh, exact);
  io::WriteOptions w;
  if (ascii) w.encoding = io::Encoding::Ascii;
  if (Status st = io::write_mesh(mesh, output, w); !st) {
    spdlog::error("{}", st.message());
    return kExitFailure;
  }
  spdlog::info("{}: {} -> {} vertices, {} triangles ({} dropped: their corners became one vertex)", output,
               s.vertices_before, s.vertices_after, mesh.triangle_count(), s.triangles_dropped);
  return 0;
}

template class Command<WeldArgs>;

}  // namespace pare::cli
