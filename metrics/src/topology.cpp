// Topology counts in O(V + F) time and memory, single-threaded.
//
// Rules (the header's one-line comments, made precise):
// - A triangle with an index >= vertex_count() is counted in `triangles` and
//   `degenerate_triangles` and otherwise ignored.
// - A triangle with a repeated index ("collapsed") is counted in `triangles`
//   and `degenerate_triangles`, references its vertices and joins them into one
//   component, and takes part in the duplicate test; it has no edges, so it is
//   left out of edges, manifoldness, orientation, boundary loops and the F of
//   the Euler characteristic (Euler = referenced V - E + non-collapsed F).
// - A triangle with three distinct indices is also degenerate when its area is
//   zero in double precision: |(b-a) x (c-a)| <= 1e-12 * (longest edge)^2
//   (this includes three coincident points; non-finite coordinates count as
//   degenerate). It otherwise takes part in everything.
// - Duplicates: triangles with the same multiset of indices, in any order or
//   orientation; k identical triangles count k - 1.
// - Inconsistent orientation: an edge with exactly two triangles that both
//   traverse it in the same direction. Edges with three or more triangles are
//   counted as non-manifold only.
// - Non-manifold vertex: a vertex on no non-manifold edge whose triangles form
//   more than one fan, a fan being a set of its triangles connected through
//   edges at the vertex (a "bowtie"). Vertices on a non-manifold edge are
//   already reported through that edge.
// - Boundary loops: boundary edges (one triangle) are chained through the fans
//   at their end points: two boundary edges belong to the same loop when they
//   meet at a vertex within the same fan. This counts the loops of the surface
//   with every non-manifold vertex split into one vertex per fan: a bowtie of
//   two triangles has two loops, two holes touching at a corner inside a sheet
//   make one loop. For a manifold mesh it is exactly the number of loops.
#include "pare/metrics/topology.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "large_vector.h"
#include "pare/core/release.h"

namespace pare::metrics {
namespace {

// Union-find over dense indices; the smaller root wins, so results never
// depend on the order of unions beyond their set.
class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n) {
    for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<std::uint32_t>(i);
  }
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) std::swap(a, b);
    parent_[a] = b;
  }

 private:
  LargeVector<std::uint32_t> parent_;
};

// Sorts a small bucket in place: insertion sort for the usual handful of
// entries, std::sort for the rare high-valence vertex.
template <typename T>
void sort_bucket(T* first, T* last) {
  if (last - first > 24) {
    std::sort(first, last);
    return;
  }
  for (T* i = first + 1; i < last; ++i) {
    T v = *i;
    T* j = i;
    while (j > first && v < *(j - 1)) {
      *j = *(j - 1);
      --j;
    }
    *j = v;
  }
}

bool zero_area(const float* pa, const float* pb, const float* pc) {
  const double e1[3] = {double(pb[0]) - pa[0], double(pb[1]) - pa[1], double(pb[2]) - pa[2]};
  const double e2[3] = {double(pc[0]) - pa[0], double(pc[1]) - pa[1], double(pc[2]) - pa[2]};
  const double e3[3] = {double(pc[0]) - pb[0], double(pc[1]) - pb[1], double(pc[2]) - pb[2]};
  const double cx = e1[1] * e2[2] - e1[2] * e2[1];
  const double cy = e1[2] * e2[0] - e1[0] * e2[2];
  const double cz = e1[0] * e2[1] - e1[1] * e2[0];
  const double cross2 = cx * cx + cy * cy + cz * cz;
  const double l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2];
  const double l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
  const double l3 = e3[0] * e3[0] + e3[1] * e3[1] + e3[2] * e3[2];
  const double longest2 = std::max({l1, l2, l3});
  // |cross| <= 1e-12 * longest^2, squared on both sides; written so NaN is degenerate.
  return !(cross2 > 1e-24 * longest2 * longest2);
}

struct HalfEdgeRef {
  std::uint32_t other;  // the larger end point
  std::uint32_t he;     // 3 * triangle + slot: goes from tri[slot] to tri[slot + 1]
  bool operator<(const HalfEdgeRef& o) const { return other != o.other ? other < o.other : he < o.he; }
};

}  // namespace

TopologyStats analyze_topology(const Mesh& mesh) {
  TopologyStats s;
  const std::size_t nv = mesh.vertex_count();
  const std::size_t nf = mesh.triangle_count();
  const VertexIndex* tri = mesh.triangles.data();
  const float* pos = mesh.positions.data();
  s.triangles = nf;

  // 1. Classify triangles: out of range, collapsed, or proper (with edges).
  enum : std::uint8_t { kOutOfRange = 0, kCollapsed = 1, kProper = 2 };
  LargeVector<std::uint8_t> kind(nf, kOutOfRange);
  LargeVector<std::uint8_t> referenced(nv, 0);
  std::uint64_t proper_count = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    const VertexIndex a = tri[3 * f], b = tri[3 * f + 1], c = tri[3 * f + 2];
    if (a >= nv || b >= nv || c >= nv) {
      ++s.degenerate_triangles;
      continue;
    }
    referenced[a] = referenced[b] = referenced[c] = 1;
    if (a == b || b == c || a == c) {
      kind[f] = kCollapsed;
      ++s.degenerate_triangles;
      continue;
    }
    kind[f] = kProper;
    ++proper_count;
    if (zero_area(pos + 3 * std::size_t{a}, pos + 3 * std::size_t{b}, pos + 3 * std::size_t{c}))
      ++s.degenerate_triangles;
  }
  for (std::size_t v = 0; v < nv; ++v) s.vertices += referenced[v];
  s.unreferenced_vertices = nv - s.vertices;

  // 2. Components through shared vertices.
  {
    UnionFind uf(nv);
    for (std::size_t f = 0; f < nf; ++f) {
      if (kind[f] == kOutOfRange) continue;
      uf.unite(tri[3 * f], tri[3 * f + 1]);
      uf.unite(tri[3 * f], tri[3 * f + 2]);
    }
    for (std::size_t v = 0; v < nv; ++v)
      if (referenced[v] && uf.find(static_cast<std::uint32_t>(v)) == v) ++s.components;
  }

  // 3. Undirected edges: bucket the half-edges of proper triangles by their
  // smaller end point (a counting sort on the high half of the 64-bit key
  // min << 32 | max), then sort each small bucket by the larger end point.
  LargeVector<std::uint64_t> offset(nv + 1, 0);
  for (std::size_t f = 0; f < nf; ++f) {
    if (kind[f] != kProper) continue;
    for (int k = 0; k < 3; ++k) ++offset[std::min(tri[3 * f + k], tri[3 * f + (k + 1) % 3]) + 1];
  }
  for (std::size_t v = 0; v < nv; ++v) offset[v + 1] += offset[v];
  LargeVector<HalfEdgeRef> half(offset[nv]);
  {
    LargeVector<std::uint64_t> cursor(offset.begin(), offset.end() - 1);
    for (std::size_t f = 0; f < nf; ++f) {
      if (kind[f] != kProper) continue;
      for (int k = 0; k < 3; ++k) {
        const VertexIndex a = tri[3 * f + k], b = tri[3 * f + (k + 1) % 3];
        half[cursor[std::min(a, b)]++] = {std::max(a, b), static_cast<std::uint32_t>(3 * f + k)};
      }
    }
  }

  // Corners (3 * triangle + slot) are joined into fans across shared edges.
  UnionFind corners(3 * nf);
  LargeVector<std::uint8_t> on_nm_edge(nv, 0);
  const auto corner_at = [tri](std::uint32_t he, VertexIndex x) {
    return tri[he] == x ? he : 3 * (he / 3) + (he % 3 + 1) % 3;
  };
  LargeVector<std::pair<std::uint32_t, std::uint32_t>> boundary;  // the corners at both ends
  for (std::size_t u = 0; u < nv; ++u) {
    HalfEdgeRef* const first = half.data() + offset[u];
    HalfEdgeRef* const last = half.data() + offset[u + 1];
    sort_bucket(first, last);
    const auto vu = static_cast<VertexIndex>(u);
    for (HalfEdgeRef* run = first; run < last;) {
      HalfEdgeRef* end = run + 1;
      while (end < last && end->other == run->other) ++end;
      const VertexIndex w = run->other;
      const auto k = static_cast<std::size_t>(end - run);
      ++s.edges;
      if (k == 1) {
        ++s.boundary_edges;
        boundary.emplace_back(corner_at(run->he, vu), corner_at(run->he, w));
      } else {
        if (k == 2) {
          if (tri[run[0].he] == tri[run[1].he]) ++s.inconsistently_oriented_edges;  // same source
        } else {
          ++s.non_manifold_edges;
          on_nm_edge[u] = on_nm_edge[w] = 1;
        }
        for (HalfEdgeRef* h = run + 1; h < end; ++h) {
          corners.unite(corner_at(run->he, vu), corner_at(h->he, vu));
          corners.unite(corner_at(run->he, w), corner_at(h->he, w));
        }
      }
      run = end;
    }
  }
  release(half);
  s.euler = static_cast<std::int64_t>(s.vertices) - static_cast<std::int64_t>(s.edges) +
            static_cast<std::int64_t>(proper_count);

  // 4. Non-manifold vertices: more than one fan (root corner) at the vertex.
  {
    LargeVector<std::uint8_t> fans(nv, 0);
    for (std::size_t f = 0; f < nf; ++f) {
      if (kind[f] != kProper) continue;
      for (int k = 0; k < 3; ++k) {
        const auto c = static_cast<std::uint32_t>(3 * f + k);
        if (corners.find(c) == c) {
          std::uint8_t& n = fans[tri[c]];
          if (n < 2) ++n;
        }
      }
    }
    for (std::size_t v = 0; v < nv; ++v)
      if (fans[v] > 1 && !on_nm_edge[v]) ++s.non_manifold_vertices;
  }

  // 5. Boundary loops: boundary edges meeting in the same fan are one loop.
  {
    LargeVector<std::pair<std::uint32_t, std::uint32_t>> at_fan;  // (fan root, boundary edge)
    at_fan.reserve(2 * boundary.size());
    for (std::size_t e = 0; e < boundary.size(); ++e) {
      at_fan.emplace_back(corners.find(boundary[e].first), static_cast<std::uint32_t>(e));
      at_fan.emplace_back(corners.find(boundary[e].second), static_cast<std::uint32_t>(e));
    }
    std::sort(at_fan.begin(), at_fan.end());
    UnionFind loops(boundary.size());
    for (std::size_t i = 1; i < at_fan.size(); ++i)
      if (at_fan[i].first == at_fan[i - 1].first) loops.unite(at_fan[i].second, at_fan[i - 1].second);
    for (std::size_t e = 0; e < boundary.size(); ++e)
      if (loops.find(static_cast<std::uint32_t>(e)) == e) ++s.boundary_loops;
  }

  // 6. Duplicates: bucket triangles by smallest index, sort each bucket on the
  // 64-bit key (middle << 32 | largest).
  {
    std::fill(offset.begin(), offset.end(), 0);
    const auto sorted3 = [tri](std::size_t f) {
      VertexIndex a = tri[3 * f], b = tri[3 * f + 1], c = tri[3 * f + 2];
      if (a > b) std::swap(a, b);
      if (b > c) std::swap(b, c);
      if (a > b) std::swap(a, b);
      return std::array<VertexIndex, 3>{a, b, c};
    };
    for (std::size_t f = 0; f < nf; ++f)
      if (kind[f] != kOutOfRange) ++offset[sorted3(f)[0] + 1];
    for (std::size_t v = 0; v < nv; ++v) offset[v + 1] += offset[v];
    LargeVector<std::uint64_t> keys(offset[nv]);
    {
      LargeVector<std::uint64_t> cursor(offset.begin(), offset.end() - 1);
      for (std::size_t f = 0; f < nf; ++f) {
        if (kind[f] == kOutOfRange) continue;
        const auto t = sorted3(f);
        keys[cursor[t[0]]++] = (static_cast<std::uint64_t>(t[1]) << 32) | t[2];
      }
    }
    for (std::size_t v = 0; v < nv; ++v) {
      std::uint64_t* first = keys.data() + offset[v];
      std::uint64_t* last = keys.data() + offset[v + 1];
      if (last - first < 2) continue;
      sort_bucket(first, last);
      for (std::uint64_t* k = first + 1; k < last; ++k)
        if (*k == *(k - 1)) ++s.duplicate_triangles;
    }
  }
  return s;
}

}  // namespace pare::metrics
