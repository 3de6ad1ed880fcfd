// Builds the Marching Cubes table from three rules instead of listing 256
// hand-drawn cases, so consistency between neighbouring cells is a property of
// the construction, not of careful typing:
//
// 1. On each cube face the surface crosses the face in segments that depend
//    only on that face's four corners (and, when the face is ambiguous, on the
//    asymptotic decider of its four values), so the two cells sharing a face
//    draw the same segments there: no cracks.
// 2. The segments are directed as the boundary of the inside region on the
//    cube's surface; chained, they close into loops, one polygon per surface
//    sheet in the cell.
// 3. Each loop is triangulated with diagonals only between edges that share no
//    cube face. Such a diagonal lies in no other cell, so every edge of the
//    result has exactly one triangle on each side: loop edges get one from each
//    of the two cells sharing the face, diagonals two from this cell. Among the
//    allowed triangulations the one with the shortest diagonals (through edge
//    midpoints) is taken.
//    When no such triangulation exists (a sheet that crosses one ambiguous face
//    twice), the loop is fanned from a vertex of its own at the centroid of
//    its crossings: all its spokes are cell-private too.
// Interior ambiguities (the tunnel of MC case 4) are resolved as separate
// sheets; that is a consistent choice, since no other cell sees the interior.
#include "cube_table.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace pare::extract::detail {
namespace {

constexpr int corner_index(int dx, int dy, int dz) { return dx + 2 * dy + 4 * dz; }
constexpr int bit(int c, int axis) { return (c >> axis) & 1; }

int edge_of(int a, int b) {
  const int diff = a ^ b;
  const int axis = diff == 1 ? 0 : diff == 2 ? 1 : 2;
  const int o = a & ~diff;  // the corner at offset 0 along the axis
  switch (axis) {
    case 0: return 0 + bit(o, 1) + 2 * bit(o, 2);
    case 1: return 4 + bit(o, 0) + 2 * bit(o, 2);
    default: return 8 + bit(o, 0) + 2 * bit(o, 1);
  }
}

std::array<int, 2> edge_corners(int e) {
  const int axis = e / 4, o = e % 4;
  int p = 0;
  switch (axis) {
    case 0: p = corner_index(0, o & 1, o >> 1); break;
    case 1: p = corner_index(o & 1, 0, o >> 1); break;
    default: p = corner_index(o & 1, o >> 1, 0); break;
  }
  return {p, p | (1 << axis)};
}

struct Geometry {
  std::array<std::array<std::uint8_t, 4>, 6> canonical{};
  std::array<std::array<int, 4>, 6> ccw{};  // corners counter-clockwise seen from outside the cube
  std::array<int, 12> faces_of_edge{};      // bit mask of the two faces holding the edge
  std::array<std::array<double, 3>, 12> midpoint{};
};

Geometry make_geometry() {
  Geometry g;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = axis == 0 ? 1 : 0, v = axis == 2 ? 1 : 2;
    for (int side = 0; side < 2; ++side) {
      const int f = 2 * axis + side;
      static constexpr int kUV[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int n = 0; n < 4; ++n)
        g.canonical[f][n] = std::uint8_t((side << axis) | (kUV[n][0] << u) | (kUV[n][1] << v));
      // note: the canonical order turns about u x v, which is +x, -y, +z for the three axes.
      const bool uv_is_outward = (axis == 1) ? side == 0 : side == 1;
      for (int n = 0; n < 4; ++n) g.ccw[f][n] = g.canonical[f][uv_is_outward ? n : (4 - n) % 4];
      for (int n = 0; n < 4; ++n) {
        const int e = edge_of(g.canonical[f][n], g.canonical[f][(n + 1) % 4]);
        g.faces_of_edge[e] |= 1 << f;
      }
    }
  }
  for (int e = 0; e < 12; ++e) {
    const auto [a, b] = edge_corners(e);
    for (int d = 0; d < 3; ++d) g.midpoint[e][d] = 0.5 * (bit(a, d) + bit(b, d));
  }
  return g;
}

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

// Triangulates the polygon `loop` (cube edges, in order) with cell-private
// diagonals; appends triangles in the loop's winding. False if impossible.
bool triangulate(const Geometry& g, const std::vector<int>& loop, std::vector<std::array<int, 3>>& out) {
  const int m = int(loop.size());
  if (m == 3) {
    out.push_back({loop[0], loop[1], loop[2]});
    return true;
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  auto chord = [&](int i, int j) -> double {
    if (j == i + 1 || (i == 0 && j == m - 1)) return 0.0;  // a side of the polygon
    if (g.faces_of_edge[loop[i]] & g.faces_of_edge[loop[j]]) return kInf;
    return distance(g.midpoint[loop[i]], g.midpoint[loop[j]]);
  };
  std::vector<double> cost(m * m, kInf);
  std::vector<int> split(m * m, -1);
  for (int i = 0; i + 1 < m; ++i) cost[i * m + i + 1] = 0;
  for (int len = 2; len < m; ++len)
    for (int i = 0; i + len < m; ++i) {
      const int j = i + len;
      for (int k = i + 1; k < j; ++k) {
        const double c = cost[i * m + k] + cost[k * m + j] + chord(i, k) + chord(k, j);
        if (c < cost[i * m + j]) cost[i * m + j] = c, split[i * m + j] = k;
      }
    }
  if (!(cost[m - 1] < kInf)) return false;
  std::vector<std::pair<int, int>> stack{{0, m - 1}};
  while (!stack.empty()) {
    const auto [i, j] = stack.back();
    stack.pop_back();
    if (j - i < 2) continue;
    const int k = split[i * m + j];
    out.push_back({loop[i], loop[k], loop[j]});
    stack.push_back({i, k});
    stack.push_back({k, j});
  }
  return true;
}

CubeTable build() {
  const Geometry g = make_geometry();
  CubeTable t;
  t.face_corners = g.canonical;
  for (int e = 0; e < 12; ++e) {
    const auto [a, b] = edge_corners(e);
    t.edge_corners[std::size_t(e)] = {std::uint8_t(a), std::uint8_t(b)};
  }
  for (int c = 0; c < 256; ++c) {
    std::uint8_t amb = 0;
    for (int f = 0; f < 6; ++f) {
      const auto& q = g.canonical[f];
      const int s0 = bit(c, q[0]), s1 = bit(c, q[1]), s2 = bit(c, q[2]), s3 = bit(c, q[3]);
      if (s0 == s2 && s1 == s3 && s0 != s1) amb |= std::uint8_t(1 << f);
    }
    t.ambiguous_faces[c] = amb;
  }
  for (int index = 0; index < 256 * 64; ++index) {
    const int c = index & 255, joined = index >> 8;
    if (joined & ~t.ambiguous_faces[c]) continue;  // never looked up
    auto inside = [&](int corner) { return bit(c, corner) == 1; };
    // next[e]: the crossing that the inside region's boundary reaches from crossing e.
    std::array<int, 12> next;
    next.fill(-1);
    for (int f = 0; f < 6; ++f) {
      int cross[4], n = 0;
      bool exit[4];
      for (int s = 0; s < 4; ++s) {
        const int a = g.ccw[f][s], b = g.ccw[f][(s + 1) % 4];
        if (inside(a) != inside(b)) cross[n] = edge_of(a, b), exit[n] = inside(a), ++n;
      }
      if (n == 2) {
        if (exit[0])
          next[cross[0]] = cross[1];
        else
          next[cross[1]] = cross[0];
      } else if (n == 4) {
        // note: joined inside corners: an exit runs to the following entry (cutting
        // off the outside corner between them); separated: to the preceding one.
        const bool join = (joined >> f) & 1;
        for (int p = 0; p < 4; ++p)
          if (exit[p]) next[cross[p]] = cross[join ? (p + 1) % 4 : (p + 3) % 4];
      }
    }
    std::vector<std::array<int, 3>> tris;
    int centers = 0;
    std::array<bool, 12> seen{};
    for (int e = 0; e < 12; ++e) {
      if (next[e] < 0 || seen[e]) continue;
      std::vector<int> loop;
      for (int x = e; x >= 0 && !seen[x]; x = next[x]) {
        seen[x] = true;
        loop.push_back(x);
      }
      if (loop.size() < 3 || next[loop.back()] != e) {
        t.all_manifold = false;  // an open chain: the face rules would be inconsistent
        continue;
      }
      // The boundary runs counter-clockwise around the inside region seen from
      // outside the cube, which turns the loop's normal toward the inside:
      // reversed, it points outward (toward lower values).
      std::reverse(loop.begin(), loop.end());
      if (!triangulate(g, loop, tris)) {
        if (centers == kMaxCellCenters) {
          t.all_manifold = false;
          continue;
        }
        std::uint16_t mask = 0;
        for (std::size_t n = 0; n < loop.size(); ++n) {
          mask = std::uint16_t(mask | (1u << loop[n]));
          tris.push_back({loop[n], loop[(n + 1) % loop.size()], 12 + centers});
        }
        t.cases[index].center_edges[std::size_t(centers++)] = mask;
      }
    }
    CellCase& cc = t.cases[index];
    cc.centers = std::uint8_t(centers);
    if (centers) ++t.centered_cases;
    cc.triangles = std::uint8_t(std::min<std::size_t>(tris.size(), kMaxCellTriangles));
    for (std::size_t i = 0; i < cc.triangles; ++i)
      for (int k = 0; k < 3; ++k) cc.edges[3 * i + k] = std::uint8_t(tris[i][k]);
    if (tris.size() > kMaxCellTriangles) t.all_manifold = false;
  }
  return t;
}

}  // namespace

const CubeTable& cube_table() {
  static const CubeTable table = build();
  return table;
}

}  // namespace pare::extract::detail
