#include <numeric>
#include <vector>

#include "pare/extract/extract.h"

namespace pare::extract {
namespace {

VertexIndex find(std::vector<VertexIndex>& parent, VertexIndex v) {
  while (parent[v] != v) v = parent[v] = parent[parent[v]];
  return v;
}

}  // namespace

std::uint64_t keep_largest_component(Mesh& mesh) {
  const std::size_t nv = mesh.vertex_count(), nt = mesh.triangle_count();
  if (nt == 0) return 0;
  std::vector<VertexIndex> parent(nv);
  std::iota(parent.begin(), parent.end(), VertexIndex{0});
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 1; k < 3; ++k) {
      const VertexIndex a = find(parent, mesh.triangles[3 * t]);
      const VertexIndex b = find(parent, mesh.triangles[3 * t + k]);
      // note: the smaller root wins, so the result does not depend on triangle order.
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  std::vector<std::uint64_t> count(nv, 0);
  for (std::size_t t = 0; t < nt; ++t) ++count[find(parent, mesh.triangles[3 * t])];
  std::uint64_t components = 0;
  VertexIndex best = 0;
  for (VertexIndex v = 0; v < nv; ++v) {
    if (count[v] == 0) continue;
    ++components;
    if (count[v] > count[best]) best = v;
  }
  std::size_t out = 0;
  for (std::size_t t = 0; t < nt; ++t)
    if (find(parent, mesh.triangles[3 * t]) == best)
      for (int k = 0; k < 3; ++k) mesh.triangles[out++] = mesh.triangles[3 * t + k];
  mesh.triangles.resize(out);
  std::vector<VertexIndex> remap(nv, kInvalidVertex);
  for (VertexIndex v : mesh.triangles) remap[v] = 0;
  std::size_t next = 0;
  for (auto& r : remap)
    if (r != kInvalidVertex) r = VertexIndex(next++);
  compact_vertices(mesh, remap, next);
  for (VertexIndex& v : mesh.triangles) v = remap[v];
  return components;
}

}  // namespace pare::extract
