#include "pare/metrics/bvh.h"

#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pare::metrics {
namespace {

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
double closest_on_segment(const double* p, const double* a, const double* b, double* out) {
  double ab[3], ap[3];
  sub(b, a, ab);
  sub(p, a, ap);
  const double len2 = dot(ab, ab);
  double t = len2 > 0 ? dot(ap, ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  for (int k = 0; k < 3; ++k) out[k] = a[k] + t * ab[k];
  return dist2(p, out);
}

double closest_on_edges(const double* p, const double* a, const double* b, const double* c, double* out) {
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
double ericson(const double* p, const double* a, const double* b, const double* c, const double* ab,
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

constexpr std::uint32_t kLeafSize = 4;

struct Item {
  float c[3];  // centroid
  std::uint32_t tri;
};

std::size_t leaves_for(std::size_t n) { return (n + kLeafSize - 1) / kLeafSize; }

}  // namespace

double closest_point_on_triangle(const double p[3], const double a[3], const double b[3], const double c[3],
                                 double closest[3]) {
  double scratch[3];
  double* out = closest ? closest : scratch;
  double ab[3], ac[3], bc[3];
  sub(b, a, ab);
  sub(c, a, ac);
  sub(c, b, bc);
  const double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
  const double n2 = dot(n, n);
  const double longest2 = std::max({dot(ab, ab), dot(ac, ac), dot(bc, bc)});
  if (!(n2 > 0)) return closest_on_edges(p, a, b, c, out);
  double d = ericson(p, a, b, c, ab, ac, out);
  // A sliver (an angle below ~1e-6 rad) can fool the region test by rounding;
  // its edges then give the closest point just as well, so take the best.
  if (n2 <= 1e-12 * longest2 * longest2) {
    double q[3];
    const double e = closest_on_edges(p, a, b, c, q);
    if (e < d) {
      d = e;
      set(out, q);
    }
  }
  return d;
}

TriangleBvh::TriangleBvh(const Mesh& mesh) {
  const std::size_t nf = mesh.triangle_count();
  const float* pos = mesh.positions.data();
  const VertexIndex* tri = mesh.triangles.data();
  if (nf == 0) return;

  std::vector<Item> items(nf);
  float max_abs = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    Item& it = items[f];
    it.tri = static_cast<std::uint32_t>(f);
    for (int k = 0; k < 3; ++k) {
      const float x = pos[3 * std::size_t{tri[3 * f]} + k], y = pos[3 * std::size_t{tri[3 * f + 1]} + k],
                  z = pos[3 * std::size_t{tri[3 * f + 2]} + k];
      it.c[k] = static_cast<float>((double(x) + y + z) / 3.0);
      max_abs = std::max({max_abs, std::fabs(x), std::fabs(y), std::fabs(z)});
    }
  }
  slack_ = 1e-9 * double(max_abs);
  nodes_.resize(2 * leaves_for(nf) - 1);
  coords_.resize(9 * nf);
  tri_index_.resize(nf);

  // Splitting at a whole number of leaves makes every leaf but the last full,
  // so a subtree over n triangles has exactly 2 * ceil(n / 4) - 1 nodes and the
  // depth-first layout is fixed before the parallel build starts.
  auto build = [&](auto&& self, std::size_t node, std::size_t begin, std::size_t end) -> int {
    const std::size_t n = end - begin;
    Node& nd = nodes_[node];
    if (n <= kLeafSize) {
      nd.index = static_cast<std::uint32_t>(begin);
      nd.count = static_cast<std::uint32_t>(n);
      for (int k = 0; k < 3; ++k) {
        nd.lo[k] = std::numeric_limits<float>::infinity();
        nd.hi[k] = -std::numeric_limits<float>::infinity();
      }
      for (std::size_t s = begin; s < end; ++s) {
        const std::uint32_t f = items[s].tri;
        tri_index_[s] = f;
        for (int v = 0; v < 3; ++v) {
          for (int k = 0; k < 3; ++k) {
            const float x = pos[3 * std::size_t{tri[3 * std::size_t{f} + v]} + k];
            coords_[9 * s + 3 * v + k] = x;
            nd.lo[k] = std::min(nd.lo[k], x);
            nd.hi[k] = std::max(nd.hi[k], x);
          }
        }
      }
      return 1;
    }
    float clo[3], chi[3];
    for (int k = 0; k < 3; ++k) clo[k] = chi[k] = items[begin].c[k];
    for (std::size_t s = begin + 1; s < end; ++s) {
      for (int k = 0; k < 3; ++k) {
        clo[k] = std::min(clo[k], items[s].c[k]);
        chi[k] = std::max(chi[k], items[s].c[k]);
      }
    }
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (chi[k] - clo[k] > chi[axis] - clo[axis]) axis = k;
    const std::size_t left_n = kLeafSize * ((leaves_for(n) + 1) / 2);
    std::nth_element(items.begin() + begin, items.begin() + begin + left_n, items.begin() + end,
                     [axis](const Item& x, const Item& y) {
                       return x.c[axis] != y.c[axis] ? x.c[axis] < y.c[axis] : x.tri < y.tri;
                     });
    const std::size_t left = node + 1, right = node + 2 * leaves_for(left_n);
    nd.index = static_cast<std::uint32_t>(right);
    nd.count = 0;
    int dl = 0, dr = 0;
    if (n > 32768) {
      tbb::parallel_invoke([&] { dl = self(self, left, begin, begin + left_n); },
                           [&] { dr = self(self, right, begin + left_n, end); });
    } else {
      dl = self(self, left, begin, begin + left_n);
      dr = self(self, right, begin + left_n, end);
    }
    for (int k = 0; k < 3; ++k) {
      nd.lo[k] = std::min(nodes_[left].lo[k], nodes_[right].lo[k]);
      nd.hi[k] = std::max(nodes_[left].hi[k], nodes_[right].hi[k]);
    }
    return 1 + std::max(dl, dr);
  };
  depth_ = build(build, 0, 0, nf);
}

double TriangleBvh::triangle_distance2(std::uint32_t slot, const double p[3]) const {
  const float* c = &coords_[9 * std::size_t{slot}];
  const double a[3] = {c[0], c[1], c[2]}, b[3] = {c[3], c[4], c[5]}, d[3] = {c[6], c[7], c[8]};
  return closest_point_on_triangle(p, a, b, d, nullptr);
}

namespace {
inline double box_distance2(const float* lo, const float* hi, const double* p) {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double below = double(lo[k]) - p[k], above = p[k] - double(hi[k]);
    const double d = std::max({below, above, 0.0});
    d2 += d * d;
  }
  return d2;
}
}  // namespace

ClosestHit TriangleBvh::closest(const double p[3], std::uint32_t hint) const {
  ClosestHit best;
  best.distance_squared = std::numeric_limits<double>::infinity();
  if (nodes_.empty()) return best;
  double bound2 = std::numeric_limits<double>::infinity();
  const auto offer = [&](std::uint32_t slot) {
    const double d2 = triangle_distance2(slot, p);
    const std::uint32_t t = tri_index_[slot];
    if (d2 < best.distance_squared || (d2 == best.distance_squared && t < best.triangle)) {
      best.distance_squared = d2;
      best.triangle = t;
      best.slot = slot;
      // Prune a box only when it is farther than the best by more than any rounding.
      const double bound = std::sqrt(d2) * (1.0 + 1e-9) + slack_;
      bound2 = bound * bound;
    }
  };
  if (hint < tri_index_.size()) offer(hint);

  struct Entry {
    std::uint32_t node;
    double d2;
  };
  Entry stack[96];
  int sp = 0;
  std::uint32_t node = 0;
  for (;;) {
    const Node& nd = nodes_[node];
    if (nd.count > 0) {
      for (std::uint32_t s = nd.index; s < nd.index + nd.count; ++s) offer(s);
    } else {
      const std::uint32_t l = node + 1, r = nd.index;
      const double dl = box_distance2(nodes_[l].lo, nodes_[l].hi, p);
      const double dr = box_distance2(nodes_[r].lo, nodes_[r].hi, p);
      const bool left_first = dl <= dr;
      const std::uint32_t near = left_first ? l : r, far = left_first ? r : l;
      const double dn = left_first ? dl : dr, df = left_first ? dr : dl;
      if (dn <= bound2) {
        if (df <= bound2) stack[sp++] = {far, df};
        node = near;
        continue;
      }
    }
    // Pop the next box still within reach.
    for (;;) {
      if (sp == 0) return best;
      const Entry e = stack[--sp];
      if (e.d2 <= bound2) {
        node = e.node;
        break;
      }
    }
  }
}

ClosestHit closest_brute_force(const Mesh& mesh, const double p[3]) {
  ClosestHit best;
  best.distance_squared = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < mesh.triangle_count(); ++f) {
    double v[3][3];
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) v[i][k] = mesh.positions[3 * std::size_t{mesh.triangles[3 * f + i]} + k];
    const double d2 = closest_point_on_triangle(p, v[0], v[1], v[2], nullptr);
    if (d2 < best.distance_squared) {  // strict: the first (smallest) index wins ties
      best.distance_squared = d2;
      best.triangle = static_cast<std::uint32_t>(f);
    }
  }
  return best;
}

}  // namespace pare::metrics
