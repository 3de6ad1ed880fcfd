// Tiny meshes drawn in code for the engine's exact tests.
#pragma once

#include <cmath>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/engine/decimate.h"
#include "pare/metrics/topology.h"

namespace pare::test {

// Vertex 0 at `center`, loop vertices 1..n at `ring`, triangles (0, i, i+1)
// counter-clockwise; closed joins the last back to the first.
inline Mesh make_fan(const std::vector<std::array<float, 3>>& ring, std::array<float, 3> center, bool closed) {
  Mesh m;
  m.positions = {center[0], center[1], center[2]};
  for (const auto& p : ring) m.positions.insert(m.positions.end(), p.begin(), p.end());
  const auto n = VertexIndex(ring.size());
  for (VertexIndex i = 1; i <= n; ++i) {
    if (!closed && i == n) break;
    const VertexIndex j = i == n ? 1 : i + 1;
    m.triangles.insert(m.triangles.end(), {0, i, j});
  }
  return m;
}

inline engine::Input input_of(const Mesh& m, const std::vector<std::uint8_t>* locked = nullptr) {
  engine::Input in;
  in.positions = m.positions;
  in.triangles = m.triangles;
  if (locked) in.locked = *locked;
  return in;
}

inline Mesh mesh_of(const engine::Output& o) {
  Mesh m;
  m.positions = o.positions;
  m.triangles = o.triangles;
  return m;
}

// Parameters that remove anything removable: huge distances, permissive angles.
inline engine::Parameters permissive() {
  engine::Parameters p;
  p.distance_to_plane = p.distance_to_edge = 1e9;
  p.feature_angle = 60;
  p.normal_variation = 180;
  p.aspect_ratio = 1e6;
  p.iterations = 1;
  return p;
}

inline double signed_area_z(const Mesh& m, std::size_t t) {
  const float* a = &m.positions[3 * m.triangles[3 * t]];
  const float* b = &m.positions[3 * m.triangles[3 * t + 1]];
  const float* c = &m.positions[3 * m.triangles[3 * t + 2]];
  return 0.5 * ((double(b[0]) - a[0]) * (double(c[1]) - a[1]) - (double(b[1]) - a[1]) * (double(c[0]) - a[0]));
}

inline double signed_volume(const Mesh& m) {
  double v = 0;
  for (std::size_t t = 0; t < m.triangle_count(); ++t) {
    const float* a = &m.positions[3 * m.triangles[3 * t]];
    const float* b = &m.positions[3 * m.triangles[3 * t + 1]];
    const float* c = &m.positions[3 * m.triangles[3 * t + 2]];
    v += (double(a[0]) * (double(b[1]) * c[2] - double(b[2]) * c[1]) -
          double(a[1]) * (double(b[0]) * c[2] - double(b[2]) * c[0]) +
          double(a[2]) * (double(b[0]) * c[1] - double(b[1]) * c[0])) /
         6.0;
  }
  return v;
}

}  // namespace pare::test
