// Keeve et al., "Adaptive Surface Data Compression", 3.3 Classification:
// topology first (COMPLEX / BOUNDARY / closed fan), then, for closed fans,
// geometry by the number of feature edges (0 SIMPLE, 2 INTERIOR_EDGE,
// otherwise CORNER).
#include "classify.h"

namespace pare::engine {

VertexClass classify(const MeshState& m, VertexIndex v, double cos_feature, Fan& fan, ClassifyScratch& s) {
  fan.clear();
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

  // A neighbour that starts (or ends) two loop edges means an edge shared by
  // more than two triangles, or two triangles facing opposite ways: not
  // two-manifold, so COMPLEX.
  s.next.assign(n, -1);
  s.has_prev.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if (s.a[i] == s.a[j] || s.b[i] == s.b[j]) return fan.cls = VertexClass::Complex;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      if (s.a[j] == s.b[i]) {
        s.next[i] = int(j);
        s.has_prev[j] = 1;
        break;
      }

  int start = -1, starts = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (!s.has_prev[i]) {
      start = int(i);
      ++starts;
    }
  if (starts > 1) return fan.cls = VertexClass::Complex;  // several open fans meet at v
  fan.closed = starts == 0;
  if (fan.closed) start = 0;

  int k = start;
  do {
    fan.tris.push_back(ring[std::size_t(k)]);
    fan.loop.push_back(s.a[std::size_t(k)]);
    const int nk = s.next[std::size_t(k)];
    if (nk < 0) {
      fan.loop.push_back(s.b[std::size_t(k)]);
      break;
    }
    k = nk;
  } while (k != start && fan.tris.size() <= n);
  // note: a closed walk that returns early found one fan of several (a bowtie of closed fans).
  if (fan.tris.size() != n) return fan.cls = VertexClass::Complex;

  // Geometry: area-weighted average plane. A zero-area triangle has no normal,
  // so its feature edges cannot be judged: such a vertex is treated as COMPLEX.
  const Vec3 p = m.pos(v);
  Vec3 nsum, csum;
  double wsum = 0;
  fan.tri_cross.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 a = m.pos(fan.loop[i]);
    const Vec3 b = m.pos(fan.loop[(i + 1) % fan.loop.size()]);
    const Vec3 c = cross(a - p, b - p);
    const double w = length(c);
    if (!(w > 0)) return fan.cls = VertexClass::Complex;
    fan.tri_cross[i] = c;
    nsum += c;
    csum += (p + a + b) * (w / 3.0);
    wsum += w;
  }
  const double nl = length(nsum);
  if (!(nl > 1e-30 * wsum)) return fan.cls = VertexClass::Complex;  // the fan folds onto itself
  fan.normal = nsum * (1.0 / nl);
  fan.centroid = csum * (1.0 / wsum);

  if (!fan.closed) return fan.cls = VertexClass::Boundary;  // 3.3: boundary skips the geometric step

  // Edge v-loop[i] is shared by fan triangles i-1 and i.
  int features = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& n0 = fan.tri_cross[(i + n - 1) % n];
    const Vec3& n1 = fan.tri_cross[i];
    const double c = dot(n0, n1) / (length(n0) * length(n1));
    if (c < cos_feature) {
      if (features < 2) fan.feature[features] = int(i);
      ++features;
    }
  }
  if (features == 0) return fan.cls = VertexClass::Simple;
  if (features == 2) return fan.cls = VertexClass::InteriorEdge;
  return fan.cls = VertexClass::Corner;
}

}  // namespace pare::engine
