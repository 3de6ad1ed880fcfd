// Exact point-to-surface distance: the closest point on a triangle (Ericson,
// Real-Time Collision Detection 5.1.5, in double) and a bounding volume
// hierarchy over a mesh's triangles that finds the closest triangle to a point.
//
// The BVH query returns exactly what a brute-force scan over every triangle
// returns: the smallest computed squared distance, ties broken by the smaller
// triangle index. Box pruning keeps a small safety margin so rounding in the
// point-to-triangle computation can never hide the true minimum.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "pare/core/mesh.h"

namespace pare::metrics {

// The closest point to p on triangle (a, b, c); returns the squared distance and
// writes the point to `closest` (may be null). Degenerate triangles (zero area,
// coincident vertices) are handled as the segments or point they collapse to.
double closest_point_on_triangle(const double p[3], const double a[3], const double b[3], const double c[3],
                                 double closest[3]);

struct ClosestHit {
  double distance_squared = 0;
  std::uint32_t triangle = 0xFFFFFFFFu;  // index into the mesh's triangles
  std::uint32_t slot = 0xFFFFFFFFu;      // the BVH's own position of the triangle (a query hint)
};

class TriangleBvh {
 public:
  static constexpr std::uint32_t kNoHint = 0xFFFFFFFFu;

  // Builds over every triangle of `mesh` (object-median split on the longest
  // centroid axis, four triangles a leaf; the two halves are built in parallel
  // with oneTBB). The layout is the same for any thread count. Every index must
  // be < mesh.vertex_count() and every coordinate finite (checked by callers).
  explicit TriangleBvh(const Mesh& mesh);

  // The closest triangle to p. `hint` is a slot from an earlier hit (nearby
  // queries get a tight first bound); it changes speed, never the answer.
  // Requires at least one triangle.
  ClosestHit closest(const double p[3], std::uint32_t hint = kNoHint) const;

  std::size_t triangle_count() const { return tri_index_.size(); }
  std::size_t node_count() const { return nodes_.size(); }
  int depth() const { return depth_; }

 private:
  struct Node {
    float lo[3], hi[3];
    std::uint32_t index;  // leaf: first slot; inner: the right child (left is this + 1)
    std::uint32_t count;  // leaf: number of triangles (> 0); inner: 0
  };
  double triangle_distance2(std::uint32_t slot, const double p[3]) const;

  std::vector<Node> nodes_;
  std::vector<float> coords_;  // 9 floats a slot: the triangle's three corners
  std::vector<std::uint32_t> tri_index_;  // slot -> triangle
  double slack_ = 0;  // absolute pruning margin, from the coordinate magnitude
  int depth_ = 0;
};

// The same answer as TriangleBvh::closest by scanning every triangle.
ClosestHit closest_brute_force(const Mesh& mesh, const double p[3]);

}  // namespace pare::metrics
