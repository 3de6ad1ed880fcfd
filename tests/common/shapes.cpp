// Generated test meshes. Every closed shape is watertight, manifold, free of
// duplicate or unreferenced vertices, and counter-clockwise seen from outside.
// All construction is deterministic: no std:: distributions (their output is
// implementation-defined), geometry computed in double and stored as float.
#include "common/shapes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <unordered_map>
#include <vector>

namespace pare::test {
namespace {

constexpr double kPi = std::numbers::pi;

void push_vertex(Mesh& m, double x, double y, double z) {
  m.positions.push_back(static_cast<float>(x));
  m.positions.push_back(static_cast<float>(y));
  m.positions.push_back(static_cast<float>(z));
}

void push_tri(Mesh& m, VertexIndex a, VertexIndex b, VertexIndex c) {
  m.triangles.push_back(a);
  m.triangles.push_back(b);
  m.triangles.push_back(c);
}

// A uniform float in [0, 1) from the top 24 bits of one mt19937 draw: the same
// numbers on every standard library.
float unit_float(std::mt19937& gen) { return static_cast<float>(gen() >> 8) * (1.0f / 16777216.0f); }

}  // namespace

Mesh uv_sphere(int rings, int segments, float r) {
  rings = std::max(rings, 2);
  segments = std::max(segments, 3);
  Mesh m;
  const auto ring_vertex = [segments](int i, int j) {  // i in 1..rings-1
    return static_cast<VertexIndex>(1 + (i - 1) * segments + (j % segments));
  };
  push_vertex(m, 0, 0, r);  // north pole: 0
  for (int i = 1; i < rings; ++i) {
    const double theta = kPi * i / rings;
    const double z = r * std::cos(theta), rho = r * std::sin(theta);
    for (int j = 0; j < segments; ++j) {
      const double phi = 2.0 * kPi * j / segments;
      push_vertex(m, rho * std::cos(phi), rho * std::sin(phi), z);
    }
  }
  const auto south = static_cast<VertexIndex>(m.vertex_count());
  push_vertex(m, 0, 0, -r);
  for (int j = 0; j < segments; ++j) push_tri(m, 0, ring_vertex(1, j), ring_vertex(1, j + 1));
  for (int i = 1; i + 1 < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const VertexIndex a = ring_vertex(i, j), b = ring_vertex(i, j + 1);
      const VertexIndex c = ring_vertex(i + 1, j), d = ring_vertex(i + 1, j + 1);
      push_tri(m, a, c, d);
      push_tri(m, a, d, b);
    }
  }
  for (int j = 0; j < segments; ++j) push_tri(m, ring_vertex(rings - 1, j), south, ring_vertex(rings - 1, j + 1));
  return m;
}

Mesh icosphere(int subdivisions, float r) {
  subdivisions = std::max(subdivisions, 0);
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<double> p = {-1, t,  0,  1, t, 0,  -1, -t, 0,  1, -t, 0, 0,  -1, t,  0,  1, t,
                           0,  -1, -t, 0, 1, -t, t,  0,  -1, t, 0,  1, -t, 0,  -1, -t, 0, 1};
  std::vector<VertexIndex> tris = {0, 11, 5,  0, 5,  1, 0, 1, 7, 0, 7,  10, 0, 10, 11, 1, 5, 9, 5, 11,
                                   4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3,  9,  4, 3,  4,  2, 3, 2, 6, 3,
                                   6, 8,  3,  8, 9,  4, 9, 5, 2, 4, 11, 6,  2, 10, 8,  6, 7, 9, 8, 1};
  const auto normalize = [&p](std::size_t v) {
    const double len = std::sqrt(p[3 * v] * p[3 * v] + p[3 * v + 1] * p[3 * v + 1] + p[3 * v + 2] * p[3 * v + 2]);
    for (int k = 0; k < 3; ++k) p[3 * v + k] /= len;
  };
  for (std::size_t v = 0; v < 12; ++v) normalize(v);
  // Make every face point away from the centre (the icosahedron is convex).
  for (std::size_t f = 0; f < tris.size() / 3; ++f) {
    const double* a = &p[3 * tris[3 * f]];
    const double* b = &p[3 * tris[3 * f + 1]];
    const double* c = &p[3 * tris[3 * f + 2]];
    const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    if (n[0] * (a[0] + b[0] + c[0]) + n[1] * (a[1] + b[1] + c[1]) + n[2] * (a[2] + b[2] + c[2]) < 0)
      std::swap(tris[3 * f + 1], tris[3 * f + 2]);
  }
  for (int s = 0; s < subdivisions; ++s) {
    std::unordered_map<std::uint64_t, VertexIndex> midpoint;
    midpoint.reserve(tris.size());
    const auto mid = [&](VertexIndex a, VertexIndex b) {
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      const auto [it, inserted] = midpoint.try_emplace(key, static_cast<VertexIndex>(p.size() / 3));
      if (inserted) {
        for (int k = 0; k < 3; ++k) p.push_back(0.5 * (p[3 * std::size_t{a} + k] + p[3 * std::size_t{b} + k]));
        normalize(p.size() / 3 - 1);
      }
      return it->second;
    };
    std::vector<VertexIndex> next;
    next.reserve(tris.size() * 4);
    for (std::size_t f = 0; f < tris.size() / 3; ++f) {
      const VertexIndex a = tris[3 * f], b = tris[3 * f + 1], c = tris[3 * f + 2];
      const VertexIndex ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      next.insert(next.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    tris = std::move(next);
  }
  Mesh m;
  m.positions.resize(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) m.positions[i] = static_cast<float>(p[i] * r);
  m.triangles = std::move(tris);
  return m;
}

Mesh torus(int major_segments, int minor_segments, float R, float r) {
  major_segments = std::max(major_segments, 3);
  minor_segments = std::max(minor_segments, 3);
  Mesh m;
  for (int i = 0; i < major_segments; ++i) {
    const double u = 2.0 * kPi * i / major_segments;
    for (int j = 0; j < minor_segments; ++j) {
      const double v = 2.0 * kPi * j / minor_segments;
      const double rho = R + r * std::cos(v);
      push_vertex(m, rho * std::cos(u), rho * std::sin(u), r * std::sin(v));
    }
  }
  const auto idx = [&](int i, int j) {
    return static_cast<VertexIndex>((i % major_segments) * minor_segments + (j % minor_segments));
  };
  // d/du x d/dv points outward, so (u, v) order is counter-clockwise from outside.
  for (int i = 0; i < major_segments; ++i) {
    for (int j = 0; j < minor_segments; ++j) {
      const VertexIndex a = idx(i, j), b = idx(i + 1, j), c = idx(i + 1, j + 1), d = idx(i, j + 1);
      push_tri(m, a, b, c);
      push_tri(m, a, c, d);
    }
  }
  return m;
}

Mesh grid(int n, float size) {
  n = std::max(n, 1);
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) push_vertex(m, double(size) * i / n, double(size) * j / n, 0.0);
  const auto idx = [n](int i, int j) { return static_cast<VertexIndex>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const VertexIndex a = idx(i, j), b = idx(i + 1, j), c = idx(i + 1, j + 1), d = idx(i, j + 1);
      push_tri(m, a, b, c);
      push_tri(m, a, c, d);
    }
  }
  return m;
}

Mesh grid_with_hole(int n, int hole) {
  n = std::max(n, 3);
  hole = std::clamp(hole, 1, n - 2);
  const int start = (n - hole) / 2;  // >= 1: at least one cell of border all round
  const auto in_hole = [&](int i, int j) { return i >= start && i < start + hole && j >= start && j < start + hole; };
  // Number only vertices that some kept cell uses: no unreferenced vertices.
  std::vector<VertexIndex> id(static_cast<std::size_t>(n + 1) * (n + 1), kInvalidVertex);
  Mesh m;
  const auto vertex = [&](int i, int j) {
    VertexIndex& v = id[static_cast<std::size_t>(j) * (n + 1) + i];
    if (v == kInvalidVertex) {
      v = static_cast<VertexIndex>(m.vertex_count());
      push_vertex(m, double(i) / n, double(j) / n, 0.0);
    }
    return v;
  };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      if (in_hole(i, j)) continue;
      const VertexIndex a = vertex(i, j), b = vertex(i + 1, j), c = vertex(i + 1, j + 1), d = vertex(i, j + 1);
      push_tri(m, a, b, c);
      push_tri(m, a, c, d);
    }
  }
  return m;
}

Mesh cube(int n, float size) {
  n = std::max(n, 1);
  Mesh m;
  // Lattice points (i, j, k) in [0, n]^3 on the surface, shared between faces.
  std::unordered_map<std::uint64_t, VertexIndex> ids;
  const auto n1 = static_cast<std::uint64_t>(n) + 1;
  const auto vertex = [&](const std::array<int, 3>& l) {
    const std::uint64_t key = (static_cast<std::uint64_t>(l[0]) * n1 + l[1]) * n1 + l[2];
    const auto [it, inserted] = ids.try_emplace(key, static_cast<VertexIndex>(m.vertex_count()));
    if (inserted) {
      const double h = 0.5 * size;
      push_vertex(m, -h + double(size) * l[0] / n, -h + double(size) * l[1] / n, -h + double(size) * l[2] / n);
    }
    return it->second;
  };
  // Each face: normal axis and side, and tangent axes u, v with u x v = outward normal.
  struct Face {
    int axis, side, u, v;
  };
  const Face faces[6] = {{0, 1, 1, 2}, {0, 0, 2, 1}, {1, 1, 2, 0}, {1, 0, 0, 2}, {2, 1, 0, 1}, {2, 0, 1, 0}};
  for (const Face& f : faces) {
    const auto at = [&](int a, int b) {
      std::array<int, 3> l{};
      l[f.axis] = f.side ? n : 0;
      l[f.u] = a;
      l[f.v] = b;
      return vertex(l);
    };
    for (int b = 0; b < n; ++b) {
      for (int a = 0; a < n; ++a) {
        const VertexIndex p = at(a, b), q = at(a + 1, b), s = at(a + 1, b + 1), t = at(a, b + 1);
        push_tri(m, p, q, s);
        push_tri(m, p, s, t);
      }
    }
  }
  return m;
}

void jitter_radial(Mesh& m, float amp, std::uint32_t seed) {
  const std::size_t nv = m.vertex_count();
  if (nv == 0) return;
  double c[3] = {0, 0, 0};
  for (std::size_t v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k) c[k] += m.positions[3 * v + k];
  for (double& x : c) x /= static_cast<double>(nv);
  std::mt19937 gen(seed);
  for (std::size_t v = 0; v < nv; ++v) {
    const double t = 2.0 * static_cast<double>(unit_float(gen)) - 1.0;  // [-1, 1)
    double d[3];
    for (int k = 0; k < 3; ++k) d[k] = m.positions[3 * v + k] - c[k];
    const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (len == 0.0) continue;
    for (int k = 0; k < 3; ++k)
      m.positions[3 * v + k] = static_cast<float>(m.positions[3 * v + k] + amp * t * d[k] / len);
  }
}

}  // namespace pare::test
