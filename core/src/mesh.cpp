#include "pare/core/mesh.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace pare {

void compact_vertices(Mesh& mesh, std::span<const VertexIndex> new_index, std::size_t new_count) {
  const std::size_t n = mesh.vertex_count();
  // note: new indices are monotone in old order, so moving forward in place is safe.
  for (std::size_t v = 0; v < n; ++v) {
    const VertexIndex to = new_index[v];
    if (to == kInvalidVertex) continue;
    for (int k = 0; k < 3; ++k) mesh.positions[3 * std::size_t{to} + k] = mesh.positions[3 * v + k];
  }
  mesh.positions.resize(3 * new_count);
  for (VertexAttribute& a : mesh.attributes) {
    const std::size_t s = a.stride();
    for (std::size_t v = 0; v < n; ++v) {
      const VertexIndex to = new_index[v];
      if (to == kInvalidVertex || to == v) continue;
      std::memmove(a.data.data() + std::size_t{to} * s, a.data.data() + v * s, s);
    }
    a.data.resize(new_count * s);
  }
}

Mesh sub_mesh(const Mesh& mesh, std::span<const VertexIndex> ids, std::span<const VertexIndex> triangles) {
  Mesh out;
  const std::size_t n = ids.size();
  out.positions.resize(3 * n);
  for (std::size_t k = 0; k < n; ++k)
    std::memcpy(&out.positions[3 * k], &mesh.positions[3 * std::size_t{ids[k]}], 3 * sizeof(float));
  for (const VertexAttribute& a : mesh.attributes) {
    VertexAttribute b;
    b.name = a.name;
    b.semantic = a.semantic;
    b.type = a.type;
    b.components = a.components;
    b.component_names = a.component_names;
    const std::size_t s = a.stride();
    b.data.resize(n * s);
    for (std::size_t k = 0; k < n; ++k) std::memcpy(b.data.data() + k * s, a.data.data() + std::size_t{ids[k]} * s, s);
    out.attributes.push_back(std::move(b));
  }
  out.triangles.resize(triangles.size());
  for (std::size_t i = 0; i < triangles.size(); ++i)
    out.triangles[i] = static_cast<VertexIndex>(std::lower_bound(ids.begin(), ids.end(), triangles[i]) - ids.begin());
  return out;
}

double Bounds::diagonal() const {
  if (empty) return 0.0;
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = double(max[k]) - double(min[k]);
    s += d * d;
  }
  return std::sqrt(s);
}

double Bounds::longest_side() const {
  if (empty) return 0.0;
  double s = 0;
  for (int k = 0; k < 3; ++k) s = std::max(s, double(max[k]) - double(min[k]));
  return s;
}

Bounds compute_bounds(std::span<const float> positions) {
  Bounds b;
  const std::size_t n = positions.size() / 3;
  if (n == 0) return b;
  b.empty = false;
  for (int k = 0; k < 3; ++k) b.min[k] = b.max[k] = positions[k];
  for (std::size_t v = 1; v < n; ++v)
    for (int k = 0; k < 3; ++k) {
      const float x = positions[3 * v + k];
      b.min[k] = std::min(b.min[k], x);
      b.max[k] = std::max(b.max[k], x);
    }
  return b;
}

}  // namespace pare
