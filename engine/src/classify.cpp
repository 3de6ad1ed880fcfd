// Keeve et al., "Adaptive Surface Data Compression", 3.3 Classification:
// topology first (COMPLEX / BOUNDARY / closed fan), then, for closed fans,
// geometry by the number of feature edges (0 SIMPLE, 2 INTERIOR_EDGE,
// otherwise CORNER).
#include "classify.h"

#include <cmath>

namespace pare::engine {

VertexClass classify(const MeshState& m, VertexIndex v, double cos_feature, Fan& fan, ClassifyScratch& s) {
  fan.clear();
  fan.centre = v;
  const auto ring = m.rings.ring(v);
  const std::size_t n = ring.size();
  if (n < 2) return fan.cls = VertexClass::Complex;  // a lone triangle's corner: nothing to retriangulate

  // Each triangle (v, a, b) in counter-clockwise order contributes the directed
  // loop edge a -> b.
  s.a.resize(n);
  s.b.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const VertexIndex* c = m.corners(ring[i]);
    VertexIndex a, b;
    if (c[0] == v) {
      a = c[1];
      b = c[2];
    } else if (c[1] == v) {
      a = c[2];
      b = c[0];
    } else {
      a = c[0];
      b = c[1];
    }
    // A corner repeated within the triangle is degenerate: leave the vertex alone.
    if (a == v || b == v || a == b) return fan.cls = VertexClass::Complex;
    s.a[i] = a;
    s.b[i] = b;
  }

  // Link each loop edge a -> b to the one starting at b. Two-manifold at v
  // means the links form one chain: no value may start (or end) two loop
  // edges (an edge shared by more than two triangles, or two triangles
  // facing opposite ways), and at most one edge may lack a predecessor.
  s.next.resize(n);
  s.has_prev.resize(n);
  int* next = s.next.data();
  std::uint8_t* has_prev = s.has_prev.data();
  const VertexIndex* sa = s.a.data();
  const VertexIndex* sb = s.b.data();
  for (std::size_t i = 0; i < n; ++i) {
    next[i] = -1;
    has_prev[i] = 0;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const VertexIndex bi = sb[i];
    int found = -1, matches = 0;
    for (std::size_t j = 0; j < n; ++j)
      if (sa[j] == bi) {
        found = int(j);
        ++matches;
      }
    if (matches > 1) return fan.cls = VertexClass::Complex;
    if (found >= 0) {
      if (has_prev[found]) return fan.cls = VertexClass::Complex;
      has_prev[found] = 1;
      next[i] = found;
    }
  }

  int start = -1, starts = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (!has_prev[i]) {
      start = int(i);
      ++starts;
    }
  if (starts > 1) return fan.cls = VertexClass::Complex;  // several open fans meet at v
  fan.closed = starts == 0;
  if (fan.closed) start = 0;

  fan.tris.resize(n);
  fan.loop.resize(n + 1);
  std::size_t count = 0;
  int k = start;
  do {
    fan.tris[count] = ring[std::size_t(k)];
    fan.loop[count] = sa[std::size_t(k)];
    ++count;
    const int nk = next[std::size_t(k)];
    if (nk < 0) {
      fan.loop[count] = sb[std::size_t(k)];
      break;
    }
    k = nk;
  } while (k != start && count < n);
  // note: a walk that ends early found one fan of several (a bowtie of closed fans).
  if (count != n || (fan.closed && k != start)) return fan.cls = VertexClass::Complex;
  fan.tris.resize(n);
  fan.loop.resize(fan.closed ? n : n + 1);

  // Geometry: area-weighted average plane. note: a zero-area triangle (two
  // coincident corners, as Marching Cubes makes where a voxel equals the iso
  // value) weighs nothing in the plane and makes no feature edge, so it does
  // not hold the vertex back: removing the vertex is how such triangles go.
  // Only a fan with no area at all is COMPLEX, as in Schroeder's vtkDecimate.
  const Vec3 p = m.pos(v);
  const std::size_t nl_loop = fan.loop.size();
  fan.pts.resize(nl_loop);
  for (std::size_t i = 0; i < nl_loop; ++i) fan.pts[i] = m.pos(fan.loop[i]);
  Vec3 nsum, csum;
  double wsum = 0;
  fan.tri_cross.resize(n);
  fan.tri_len.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 a = fan.pts[i];
    const Vec3 b = fan.pts[i + 1 == nl_loop ? 0 : i + 1];
    const Vec3 c = cross(a - p, b - p);
    const double w = length(c);
    if (!std::isfinite(w)) return fan.cls = VertexClass::Complex;
    fan.tri_cross[i] = c;
    fan.tri_len[i] = w;
    nsum += c;
    csum += (p + a + b) * w;
    wsum += w;
  }
  const double nl = length(nsum);
  // The fan has no area, or folds onto itself.
  if (!(wsum > 0) || !(nl > 1e-30 * wsum)) return fan.cls = VertexClass::Complex;
  fan.normal = nsum * (1.0 / nl);
  fan.centroid = csum * (1.0 / (3.0 * wsum));

  if (!fan.closed) return fan.cls = VertexClass::Boundary;  // 3.3: boundary skips the geometric step

  // Edge v-loop[i] is shared by fan triangles i-1 and i.
  int features = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t h = i == 0 ? n - 1 : i - 1;
    // cos(angle between the normals) < cos_feature, without the division; an
    // edge of a zero-area triangle has length 0 on the right and never counts.
    if (dot(fan.tri_cross[h], fan.tri_cross[i]) < cos_feature * fan.tri_len[h] * fan.tri_len[i]) {
      if (features < 2) fan.feature[features] = int(i);
      ++features;
    }
  }
  if (features == 0) return fan.cls = VertexClass::Simple;
  if (features == 2) return fan.cls = VertexClass::InteriorEdge;
  return fan.cls = VertexClass::Corner;
}

}  // namespace pare::engine
