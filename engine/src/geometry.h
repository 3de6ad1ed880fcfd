// Small double-precision vector helpers. Positions are stored as float; every
// decision (normals, distances, split planes) is computed in double so that
// near-coplanar fans classify the same way on every machine.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace pare::engine {

struct Vec3 {
  double x = 0, y = 0, z = 0;
};

inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline Vec3& operator+=(Vec3& a, Vec3 b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double length2(Vec3 a) { return dot(a, a); }
inline double length(Vec3 a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalized(Vec3 a) {
  const double l = length(a);
  return l > 0 ? a * (1.0 / l) : Vec3{};
}

inline bool same_point(Vec3 a, Vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// A new triangle abc of a hole's fill may have no area where an edge of the
// hole has length 0 (bc always lies on the hole, ab and ca where the flags
// say so): every fill has a triangle on that edge, and the fan's triangle it
// replaces there had no area either.
// note: without it, three coincident vertices (a voxel equal to the iso
// value, where Marching Cubes puts up to six) held each other and every
// vertex around them: a 34M-triangle scalp (a cubic resample to 0.125 mm,
// 2.0M zero-area triangles) stopped at 6.9:1 of 8.5 with 1.8M of them left.
inline bool on_zero_hole_edge(Vec3 a, Vec3 b, Vec3 c, bool ab_on_hole, bool ca_on_hole) {
  return same_point(b, c) || (ab_on_hole && same_point(a, b)) || (ca_on_hole && same_point(c, a));
}

inline Vec3 load(const float* p) { return {double(p[0]), double(p[1]), double(p[2])}; }

// Distance from p to the infinite line through a and b (a != b).
inline double distance_to_line(Vec3 p, Vec3 a, Vec3 b) {
  const Vec3 d = b - a;
  const double l2 = length2(d);
  if (l2 <= 0) return length(p - a);
  return length(cross(p - a, d)) / std::sqrt(l2);
}

// Squared distance from p to the segment ab.
inline double distance2_to_segment(Vec3 p, Vec3 a, Vec3 b) {
  const Vec3 ab = b - a, ap = p - a;
  const double l2 = length2(ab);
  const double t = l2 > 0 ? std::clamp(dot(ap, ab) / l2, 0.0, 1.0) : 0.0;
  return length2(ap - ab * t);
}

// A sliver: a triangle whose normal is rounding (its area against its sides'
// lengths), including one of zero area.
inline bool is_sliver(double nn, double d00, double d11) { return !(nn > 1e-12 * d00 * d11); }

// Squared distance from p to triangle abc: closest-point by Voronoi regions
// (Ericson, Real-Time Collision Detection, 5.1.5); a sliver by its edges.
// note: Ericson's regions assume a triangle with an area: for three
// distinct corners in a line (Marching Cubes makes such triangles) they
// gave too large a distance for 13% of random triangles (8 random points
// each), up to 240 times the true squared distance; two coincident corners
// came out right.
inline double distance2_to_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  if (is_sliver(length2(cross(ab, ac)), length2(ab), length2(ac)))
    return std::min({distance2_to_segment(p, a, b), distance2_to_segment(p, a, c), distance2_to_segment(p, b, c)});
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return length2(ap);
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return length2(bp);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return length2(p - (a + ab * v));
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return length2(cp);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return length2(p - (a + ac * w));
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return length2(p - (b + (c - b) * w));
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return length2(p - (a + ab * v + ac * w));
}

// A triangle set up for many distance queries: the plane distance is a lower
// bound that is cheap to test first, and a point whose projection falls
// inside the triangle (the usual case for its nearest one) needs nothing
// more; the rest take distance2_to_triangle's regions.
struct PreparedTriangle {
  Vec3 a, b, c, e0, e1, n;
  double d00 = 0, d01 = 0, d11 = 0, det = 0, inv_nn = 0;
  double inv_l0 = 0, inv_l1 = 0, inv_l2 = 0;  // 1 / squared length of ab, ac, bc (0 for none)
  double d22 = 0, d02 = 0;                    // bc.bc and ab.bc

  PreparedTriangle() = default;
  PreparedTriangle(Vec3 pa, Vec3 pb, Vec3 pc) : a(pa), b(pb), c(pc), e0(pb - pa), e1(pc - pa) {
    n = cross(e0, e1);
    d00 = dot(e0, e0);
    d01 = dot(e0, e1);
    d11 = dot(e1, e1);
    det = d00 * d11 - d01 * d01;
    const double nn = length2(n);
    // note: a sliver's plane is no bound (its normal is rounding), so it bounds nothing.
    inv_nn = !is_sliver(nn, d00, d11) && det > 0 ? 1.0 / nn : 0.0;
    const Vec3 e2 = pc - pb;
    d22 = dot(e2, e2);
    d02 = dot(e0, e2);
    inv_l0 = d00 > 0 ? 1.0 / d00 : 0.0;
    inv_l1 = d11 > 0 ? 1.0 / d11 : 0.0;
    inv_l2 = d22 > 0 ? 1.0 / d22 : 0.0;
  }
  // For each of `count` points (coordinates xs, ys, zs): if the point is
  // nearer to this triangle than best[j], best[j] becomes its squared
  // distance and nearest[j] `index`. The distance is the least of the
  // plane's, where the point projects inside, and the three edges' (each a
  // clamped segment): nothing in the loop branches on the point's region,
  // so it vectorises, where distance2() takes Ericson's regions one point
  // at a time.
  // note: a sliver (inv_nn 0) is measured by its edges alone, which is
  // exact for a zero-area triangle.
  void closer(std::uint64_t index, const double* xs, const double* ys, const double* zs, std::size_t count,
              double* best, std::uint64_t* nearest) const;
  // The squared distance to the plane, or 0 for a sliver: never above distance2().
  double plane2(Vec3 q) const {
    const double h = dot(q - a, n);
    return h * h * inv_nn;
  }
  double distance2(Vec3 q) const {
    if (inv_nn > 0) {
      const Vec3 w = q - a;
      const double p0 = dot(w, e0), p1 = dot(w, e1);
      const double s = d11 * p0 - d01 * p1, t = d00 * p1 - d01 * p0;
      if (s >= 0 && t >= 0 && s + t <= det) {
        const double h = dot(w, n);
        return h * h * inv_nn;
      }
    }
    return distance2_to_triangle(q, a, b, c);
  }
};

}  // namespace pare::engine
