// Closest point queries over a triangle BVH; see bvh.h for the contract.
//
// The tree: object-median splits on the longest centroid axis, cut at a whole
// number of 4-triangle leaves, so a binary subtree over n triangles has
// exactly ceil(n / 4) - 1 inner nodes and its depth-first layout is fixed
// before the parallel build starts. The binary tree is then collapsed to four
// children a node, so one SIMD box test covers all four (the multi-branching
// BVH of Wald, Benthin, Boulos, "Getting rid of packets", IEEE RT 2008), each
// node's child boxes in one 128-byte record. Leaves keep their triangles' corners in slot order,
// structure of arrays, so a query reads memory in the tree's order and never
// the mesh's, and tests four triangle boxes at once.
//
// Exactness: the triangle distance is computed in double from the stored float
// corners with the same arithmetic as closest_point_on_triangle (one function,
// with the triangle's sliver/degenerate class computed once at build). Only
// pruning is in float, with a margin proven at prune_bound().
#include "pare/metrics/bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "large_vector.h"
#include "pare/core/release.h"
#include "pare/core/triangle_distance.h"

namespace pare::metrics {
namespace {

using namespace ::pare::triangle_distance;

constexpr std::uint32_t kLeafSize = 4;         // triangles a leaf; also the SIMD width of the tests
constexpr std::size_t kParallelBuild = 32768;  // triangles below which a subtree is built serially
constexpr int kStackSize = 128;                // > 3 * depth for any 32-bit triangle count
constexpr std::uint32_t kNone = 0xFFFFFFFFu;

std::size_t leaves_for(std::size_t n) { return (n + kLeafSize - 1) / kLeafSize; }

struct Item {
  float c[3];  // centroid
  std::uint32_t tri;
};

struct Box {
  float lo[3], hi[3];
};

// The binary tree the build makes; collapsed into Node4 afterwards.
struct Node2 {
  Box box[2];
  std::uint32_t child[2];  // inner child: its Node2 index; leaf child: its leaf number
  std::uint32_t count[2];  // 0: inner child; otherwise the leaf's triangle count
};

// A node of the 4-wide tree the queries walk: up to four children's boxes,
// structure of arrays so one loop tests all four.
struct alignas(64) Node4 {
  float lo[3][4];  // [axis][child]
  float hi[3][4];
  std::uint32_t child[4];  // inner child: its Node4 index; leaf child: its leaf number; kNone: no child
  std::uint32_t count[4];  // 0: inner child; otherwise the leaf's triangle count
};
static_assert(sizeof(Node4) == 128);

// Squared distances from pf to four boxes, in float (SSE where there is SSE;
// the same operations either way, so the same results).
inline void box_distance2x4(const float (&lo)[3][4], const float (&hi)[3][4], const float* pf, float (&out)[4]) {
#if defined(__SSE2__)
  __m128 sum = _mm_setzero_ps();
  for (int k = 0; k < 3; ++k) {
    const __m128 p = _mm_set1_ps(pf[k]);
    const __m128 below = _mm_sub_ps(_mm_loadu_ps(lo[k]), p), above = _mm_sub_ps(p, _mm_loadu_ps(hi[k]));
    const __m128 d = _mm_max_ps(_mm_max_ps(below, above), _mm_setzero_ps());
    sum = _mm_add_ps(sum, _mm_mul_ps(d, d));
  }
  _mm_storeu_ps(out, sum);
#else
  for (int c = 0; c < 4; ++c) out[c] = 0.0f;
  for (int k = 0; k < 3; ++k) {
    for (int c = 0; c < 4; ++c) {
      const float below = lo[k][c] - pf[k], above = pf[k] - hi[k][c];
      const float d = std::max(std::max(below, above), 0.0f);
      out[c] += d * d;
    }
  }
#endif
}

// The float bound a box's float distance must exceed to be pruned, for a best
// computed squared distance `best2`. Proof sketch: pf differs from p by at most
// 2^-24 |p| an axis (round to nearest), so the true distance from p to a box
// is at least its distance from pf minus sqrt(3) 2^-24 pmax; the float box
// distance squared is within a factor (1 + 2^-24)^4 of the exact one for pf
// (underflow only lowers it, overflow gives infinity for a box that is truly
// that far). With margin = 2^-20 (max_abs + pmax) and the factor 1 + 2^-18, a
// pruned box is farther from p than sqrt(best2) + 0.8 * 2^-20 (max_abs + pmax),
// which is more than any rounding in the double point-triangle distance
// (about 1e-13 of the coordinates' size). So a pruned triangle can neither
// beat nor tie the best.
inline float prune_bound(double best2, double margin) {
  const double b = std::sqrt(best2) + margin;
  const double b2 = b * b * (1.0 + 0x1p-18);
  return b2 < double(std::numeric_limits<float>::max()) ? static_cast<float>(b2)
                                                        : std::numeric_limits<float>::infinity();
}

}  // namespace

struct TriangleBvh::Data {
  // Leaf i holds slots 4i .. 4i + 3 (every leaf is full but the last). Its
  // corners: leaf_coords[36 i + 12 corner + 4 axis + lane], lane = slot % 4;
  // unused lanes of the last leaf repeat lane 0.
  LargeVector<Node4> nodes;  // depth first; empty when the root is a leaf
  LargeVector<float> leaf_coords;
  LargeVector<std::uint32_t> tri_index;  // slot -> triangle
  LargeVector<std::uint8_t> cls;         // slot -> TriangleClass
  double max_abs = 0;                    // largest |coordinate| of any corner
  int depth = 0;

  double distance2(std::uint32_t slot, const double* p) const {
    const float* c = &leaf_coords[36 * std::size_t{slot / 4} + slot % 4];
    const double a[3] = {c[0], c[4], c[8]}, b[3] = {c[12], c[16], c[20]}, d[3] = {c[24], c[28], c[32]};
    double ab[3], ad[3], out[3];
    sub(b, a, ab);
    sub(d, a, ad);
    return distance2_by_class(static_cast<TriangleClass>(cls[slot]), p, a, b, d, ab, ad, out);
  }

  // The float distances from pf to the bounding boxes of a leaf's four
  // triangles: a cheap test before the exact one.
  void leaf_box_distance2(std::uint32_t leaf, const float* pf, float (&out)[4]) const {
    const float* c = &leaf_coords[36 * std::size_t{leaf}];
    alignas(16) float lo[3][4], hi[3][4];
#if defined(__SSE2__)
    for (int k = 0; k < 3; ++k) {
      const __m128 x = _mm_loadu_ps(c + 4 * k), y = _mm_loadu_ps(c + 12 + 4 * k), z = _mm_loadu_ps(c + 24 + 4 * k);
      _mm_store_ps(lo[k], _mm_min_ps(_mm_min_ps(x, y), z));
      _mm_store_ps(hi[k], _mm_max_ps(_mm_max_ps(x, y), z));
    }
#else
    for (int k = 0; k < 3; ++k) {
      for (int l = 0; l < 4; ++l) {
        const float x = c[4 * k + l], y = c[12 + 4 * k + l], z = c[24 + 4 * k + l];
        lo[k][l] = std::min(std::min(x, y), z);
        hi[k][l] = std::max(std::max(x, y), z);
      }
    }
#endif
    box_distance2x4(lo, hi, pf, out);
  }
};

TriangleBvh::~TriangleBvh() = default;
TriangleBvh::TriangleBvh(TriangleBvh&&) noexcept = default;
TriangleBvh& TriangleBvh::operator=(TriangleBvh&&) noexcept = default;

std::size_t TriangleBvh::triangle_count() const { return d_ ? d_->tri_index.size() : 0; }
std::size_t TriangleBvh::node_count() const { return d_ ? d_->nodes.size() : 0; }
int TriangleBvh::depth() const { return d_ ? d_->depth : 0; }

TriangleBvh::TriangleBvh(const Mesh& mesh) : d_(std::make_unique<Data>()) {
  Data& d = *d_;
  const std::size_t nf = mesh.triangle_count();
  const float* pos = mesh.positions.data();
  const VertexIndex* tri = mesh.triangles.data();
  if (nf == 0) return;

  LargeVector<Item> items(nf);
  // The largest |coordinate| is a max, exact in any order of reduction.
  const float max_abs = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, nf, 16384), 0.0f,
      [&](const tbb::blocked_range<std::size_t>& r, float m) {
        for (std::size_t f = r.begin(); f != r.end(); ++f) {
          Item& it = items[f];
          it.tri = static_cast<std::uint32_t>(f);
          for (int k = 0; k < 3; ++k) {
            const float x = pos[3 * std::size_t{tri[3 * f]} + k], y = pos[3 * std::size_t{tri[3 * f + 1]} + k],
                        z = pos[3 * std::size_t{tri[3 * f + 2]} + k];
            it.c[k] = static_cast<float>((double(x) + y + z) / 3.0);
            m = std::max({m, std::fabs(x), std::fabs(y), std::fabs(z)});
          }
        }
        return m;
      },
      [](float x, float y) { return std::max(x, y); });
  d.max_abs = max_abs;
  const std::size_t leaves = leaves_for(nf);
  d.leaf_coords.resize(36 * leaves);
  d.tri_index.resize(nf);
  d.cls.resize(nf);
  LargeVector<Node2> bin(leaves - 1);

  const auto make_leaf = [&](std::size_t begin, std::size_t end, Box& box) {
    for (int k = 0; k < 3; ++k) {
      box.lo[k] = std::numeric_limits<float>::infinity();
      box.hi[k] = -std::numeric_limits<float>::infinity();
    }
    float* out = &d.leaf_coords[36 * (begin / kLeafSize)];
    for (std::size_t lane = 0; lane < kLeafSize; ++lane) {
      const std::size_t s = begin + (begin + lane < end ? lane : 0);
      const std::uint32_t f = items[s].tri;
      double v[3][3];
      for (int i = 0; i < 3; ++i) {
        for (int k = 0; k < 3; ++k) {
          const float x = pos[3 * std::size_t{tri[3 * std::size_t{f} + i]} + k];
          out[12 * i + 4 * k + lane] = x;
          v[i][k] = x;
          box.lo[k] = std::min(box.lo[k], x);
          box.hi[k] = std::max(box.hi[k], x);
        }
      }
      if (begin + lane >= end) continue;
      d.tri_index[s] = f;
      double ab[3], ac[3], bc[3];
      sub(v[1], v[0], ab);
      sub(v[2], v[0], ac);
      sub(v[2], v[1], bc);
      d.cls[s] = classify(ab, ac, bc);
    }
  };

  // Builds the binary subtree over items [begin, end) (more than one leaf) at
  // `node`; returns its depth and writes its box. Splitting at a whole number
  // of leaves makes every leaf but the last full, so a subtree with L leaves
  // has L - 1 inner nodes and the layout is fixed before the parallel build.
  const auto build = [&](auto&& self, std::size_t node, std::size_t begin, std::size_t end, Box& box) -> int {
    const std::size_t n = end - begin;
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
    const std::size_t left_leaves = (leaves_for(n) + 1) / 2;
    const std::size_t mid = begin + kLeafSize * left_leaves;
    // note: the triangle index breaks ties, so the split (and the layout) is
    // one fixed function of the input.
    std::nth_element(items.begin() + static_cast<std::ptrdiff_t>(begin),
                     items.begin() + static_cast<std::ptrdiff_t>(mid), items.begin() + static_cast<std::ptrdiff_t>(end),
                     [axis](const Item& x, const Item& y) {
                       return x.c[axis] != y.c[axis] ? x.c[axis] < y.c[axis] : x.tri < y.tri;
                     });
    Node2& nd = bin[node];
    int child_depth[2] = {1, 1};
    const std::size_t range[2][2] = {{begin, mid}, {mid, end}};
    const std::size_t child_node[2] = {node + 1, node + left_leaves};
    const auto do_child = [&](int c) {
      const std::size_t cn = range[c][1] - range[c][0];
      if (cn <= kLeafSize) {
        make_leaf(range[c][0], range[c][1], nd.box[c]);
        nd.child[c] = static_cast<std::uint32_t>(range[c][0] / kLeafSize);
        nd.count[c] = static_cast<std::uint32_t>(cn);
      } else {
        child_depth[c] = self(self, child_node[c], range[c][0], range[c][1], nd.box[c]);
        nd.child[c] = static_cast<std::uint32_t>(child_node[c]);
        nd.count[c] = 0;
      }
    };
    if (n > kParallelBuild)
      tbb::parallel_invoke([&] { do_child(0); }, [&] { do_child(1); });
    else {
      do_child(0);
      do_child(1);
    }
    for (int k = 0; k < 3; ++k) {
      box.lo[k] = std::min(nd.box[0].lo[k], nd.box[1].lo[k]);
      box.hi[k] = std::max(nd.box[0].hi[k], nd.box[1].hi[k]);
    }
    return 1 + std::max(child_depth[0], child_depth[1]);
  };
  Box root;
  if (nf <= kLeafSize) {
    make_leaf(0, nf, root);
    d.depth = 1;
    return;
  }
  build(build, 0, 0, nf, root);
  release(items);

  // Collapse to four children a node: a Node2 takes its children, and an inner
  // child is replaced by its own two children while there is room (the one
  // with the largest box surface first; ties to the earlier child).
  d.nodes.reserve(bin.size() / 2 + 1);
  struct Ref {
    Box box;
    std::uint32_t child, count;
  };
  const auto area = [](const Box& b) {
    const double x = double(b.hi[0]) - b.lo[0], y = double(b.hi[1]) - b.lo[1], z = double(b.hi[2]) - b.lo[2];
    return x * y + y * z + z * x;
  };
  const auto collapse = [&](auto&& self, std::uint32_t n2) -> std::pair<std::uint32_t, int> {
    Ref refs[4];
    int nref = 0;
    for (int c = 0; c < 2; ++c) refs[nref++] = {bin[n2].box[c], bin[n2].child[c], bin[n2].count[c]};
    while (nref < 4) {
      int pick = -1;
      for (int i = 0; i < nref; ++i)
        if (refs[i].count == 0 && (pick < 0 || area(refs[i].box) > area(refs[pick].box))) pick = i;
      if (pick < 0) break;
      const Node2& inner = bin[refs[pick].child];
      for (int i = nref; i > pick + 1; --i) refs[i] = refs[i - 1];
      refs[pick] = {inner.box[0], inner.child[0], inner.count[0]};
      refs[pick + 1] = {inner.box[1], inner.child[1], inner.count[1]};
      ++nref;
    }
    const auto index = static_cast<std::uint32_t>(d.nodes.size());
    d.nodes.emplace_back();
    int depth = 1;
    std::uint32_t child[4];
    for (int i = 0; i < nref; ++i) {
      if (refs[i].count > 0) {
        child[i] = refs[i].child;
      } else {
        const auto [sub_index, sub_depth] = self(self, refs[i].child);
        child[i] = sub_index;
        depth = std::max(depth, sub_depth);
      }
    }
    Node4& nd = d.nodes[index];  // note: taken after the recursion, which may reallocate
    for (int i = 0; i < 4; ++i) {
      const bool used = i < nref;
      for (int k = 0; k < 3; ++k) {
        nd.lo[k][i] = used ? refs[i].box.lo[k] : 0.0f;
        nd.hi[k][i] = used ? refs[i].box.hi[k] : 0.0f;
      }
      nd.child[i] = used ? child[i] : kNone;
      nd.count[i] = used ? refs[i].count : 0;
    }
    return {index, depth + 1};
  };
  d.depth = collapse(collapse, 0).second;
}

ClosestHit TriangleBvh::closest(const double p[3], std::uint32_t hint) const {
  ClosestHit best;
  best.distance_squared = std::numeric_limits<double>::infinity();
  if (!d_ || d_->tri_index.empty()) return best;
  const Data& d = *d_;
  const auto nt = static_cast<std::uint32_t>(d.tri_index.size());
  const auto offer = [&](std::uint32_t slot) {
    const double d2 = d.distance2(slot, p);
    const std::uint32_t t = d.tri_index[slot];
    if (d2 < best.distance_squared || (d2 == best.distance_squared && t < best.triangle)) {
      best.distance_squared = d2;
      best.triangle = t;
      best.slot = slot;
      return true;
    }
    return false;
  };

  const double pmax = std::max({std::fabs(p[0]), std::fabs(p[1]), std::fabs(p[2])});
  if (!(pmax <= 1e30)) {  // outside float range (or NaN): no float pruning, scan everything
    for (std::uint32_t s = 0; s < nt; ++s) offer(s);
    return best;
  }
  const float pf[3] = {static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])};
  const double margin = 0x1p-20 * (d.max_abs + pmax);
  float bound2 = std::numeric_limits<float>::infinity();
  const auto leaf = [&](std::uint32_t index, std::uint32_t count) {
    float dist[4];
    d.leaf_box_distance2(index, pf, dist);
    for (std::uint32_t l = 0; l < count; ++l)
      if (dist[l] <= bound2 && offer(4 * index + l)) bound2 = prune_bound(best.distance_squared, margin);
  };
  if (hint < nt && offer(hint)) bound2 = prune_bound(best.distance_squared, margin);
  if (d.nodes.empty()) {
    leaf(0, nt);
    return best;
  }

  struct Entry {
    std::uint32_t node;
    float d2;
  };
  Entry stack[kStackSize];
  int sp = 0;
  std::uint32_t node = 0;
  for (;;) {
    const Node4& nd = d.nodes[node];
    float dist[4];
    box_distance2x4(nd.lo, nd.hi, pf, dist);
    // The children within reach, nearest first (insertion sort of at most four).
    int order[4], n = 0;
    for (int c = 0; c < 4; ++c) {
      if (nd.child[c] == kNone || !(dist[c] <= bound2)) continue;
      int i = n++;
      while (i > 0 && dist[order[i - 1]] > dist[c]) {
        order[i] = order[i - 1];
        --i;
      }
      order[i] = c;
    }
    // Leaves now, nearest first (each may tighten the bound); inner children
    // pushed farthest first, and the nearest one is walked next.
    for (int i = 0; i < n; ++i) {
      const int c = order[i];
      if (nd.count[c] > 0 && dist[c] <= bound2) leaf(nd.child[c], nd.count[c]);
    }
    std::uint32_t next = kNone;
    float next_d2 = 0;
    for (int i = n; i-- > 0;) {
      const int c = order[i];
      if (nd.count[c] > 0 || !(dist[c] <= bound2)) continue;
      if (next != kNone) stack[sp++] = {next, next_d2};
      next = nd.child[c];
      next_d2 = dist[c];
    }
    if (next != kNone) {
      node = next;
      continue;
    }
    for (;;) {  // pop the next box still within reach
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
