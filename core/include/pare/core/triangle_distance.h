// The distance from a point to a triangle, in double from the caller's
// corners: Ericson's Voronoi-region test (Real-Time Collision Detection,
// 5.1.5), made safe for the triangles Marching Cubes and decimation leave
// (slivers and zero-area ones), whose region test can be fooled by rounding.
// One copy for every module that measures (metrics' BVH and comparison;
// engine/src/geometry.h still has its own, without the sliver guard).
#pragma once

#include <algorithm>
#include <cstdint>

namespace pare::triangle_distance {

inline double dot(const double* u, const double* v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; }

inline void sub(const double* u, const double* v, double* out) {
  out[0] = u[0] - v[0];
  out[1] = u[1] - v[1];
  out[2] = u[2] - v[2];
}

inline double dist2(const double* u, const double* v) {
  const double d[3] = {u[0] - v[0], u[1] - v[1], u[2] - v[2]};
  return dot(d, d);
}

// Point p onto segment a-b (a point when a == b).
inline double closest_on_segment(const double* p, const double* a, const double* b, double* out) {
  double ab[3], ap[3];
  sub(b, a, ab);
  sub(p, a, ap);
  const double len2 = dot(ab, ab);
  double t = len2 > 0 ? dot(ap, ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  for (int k = 0; k < 3; ++k) out[k] = a[k] + t * ab[k];
  return dist2(p, out);
}

inline double closest_on_edges(const double* p, const double* a, const double* b, const double* c, double* out) {
  double q[3];
  double best = closest_on_segment(p, a, b, out);
  const double d_bc = closest_on_segment(p, b, c, q);
  if (d_bc < best) {
    best = d_bc;
    std::copy(q, q + 3, out);
  }
  const double d_ca = closest_on_segment(p, c, a, q);
  if (d_ca < best) {
    best = d_ca;
    std::copy(q, q + 3, out);
  }
  return best;
}

inline void set(double* out, const double* a) { std::copy(a, a + 3, out); }

// Ericson's region test. Every output is a convex combination of a, b, c.
inline double ericson(const double* p, const double* a, const double* b, const double* c, const double* ab,
                      const double* ac, double* out) {
  double ap[3], bp[3], cp[3];
  sub(p, a, ap);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    set(out, a);
    return dist2(p, out);
  }
  sub(p, b, bp);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) {
    set(out, b);
    return dist2(p, out);
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double den = d1 - d3;
    const double v = den > 0 ? std::min(d1 / den, 1.0) : 0.0;
    for (int k = 0; k < 3; ++k) out[k] = a[k] + v * ab[k];
    return dist2(p, out);
  }
  sub(p, c, cp);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) {
    set(out, c);
    return dist2(p, out);
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double den = d2 - d6;
    const double w = den > 0 ? std::min(d2 / den, 1.0) : 0.0;
    for (int k = 0; k < 3; ++k) out[k] = a[k] + w * ac[k];
    return dist2(p, out);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double den = (d4 - d3) + (d5 - d6);
    const double w = den > 0 ? std::min((d4 - d3) / den, 1.0) : 0.0;
    for (int k = 0; k < 3; ++k) out[k] = b[k] + w * (c[k] - b[k]);
    return dist2(p, out);
  }
  const double den = va + vb + vc;
  if (!(den > 0)) return closest_on_edges(p, a, b, c, out);
  const double v = vb / den, w = vc / den;
  for (int k = 0; k < 3; ++k) out[k] = a[k] + v * ab[k] + w * ac[k];
  return dist2(p, out);
}

enum TriangleClass : std::uint8_t { kRegular, kSliver, kDegenerate };

// ab = b - a, ac = c - a, bc = c - b.
inline TriangleClass classify(const double* ab, const double* ac, const double* bc) {
  const double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
  const double n2 = dot(n, n);
  const double longest2 = std::max({dot(ab, ab), dot(ac, ac), dot(bc, bc)});
  if (!(n2 > 0)) return kDegenerate;
  // A sliver (an angle below ~1e-6 rad) can fool the region test by rounding;
  // its edges then give the closest point just as well, so take the best.
  if (n2 <= 1e-12 * longest2 * longest2) return kSliver;
  return kRegular;
}

inline double distance2_by_class(TriangleClass cls, const double* p, const double* a, const double* b, const double* c,
                                 const double* ab, const double* ac, double* out) {
  if (cls == kDegenerate) return closest_on_edges(p, a, b, c, out);
  double d = ericson(p, a, b, c, ab, ac, out);
  if (cls == kSliver) {
    double q[3];
    const double e = closest_on_edges(p, a, b, c, q);
    if (e < d) {
      d = e;
      set(out, q);
    }
  }
  return d;
}

}  // namespace pare::triangle_distance

namespace pare {

// The closest point to p on triangle (a, b, c); returns the squared distance and
// writes the point to `closest` (may be null). Degenerate triangles (zero area,
// coincident vertices) are handled as the segments or point they collapse to.
inline double closest_point_on_triangle(const double p[3], const double a[3], const double b[3], const double c[3],
                                        double closest[3]) {
  using namespace triangle_distance;
  double scratch[3];
  double ab[3], ac[3], bc[3];
  sub(b, a, ab);
  sub(c, a, ac);
  sub(c, b, bc);
  return distance2_by_class(classify(ab, ac, bc), p, a, b, c, ab, ac, closest ? closest : scratch);
}

}  // namespace pare
