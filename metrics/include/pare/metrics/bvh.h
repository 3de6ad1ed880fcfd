// Exact point-to-surface distance: the closest point on a triangle (Ericson,
// Real-Time Collision Detection 5.1.5, in double) and a bounding volume
// hierarchy over a mesh's triangles that finds the closest triangle to a point.
//
// The BVH query returns exactly what a brute-force scan over every triangle
// returns: the smallest computed squared distance, ties broken by the smaller
// triangle index. Boxes are tested in float with a margin that covers every
// rounding, so pruning never hides the true minimum (or a tie).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "pare/core/mesh.h"
#include "pare/core/triangle_distance.h"

namespace pare::metrics {

// The point-to-triangle distance is core's (pare/core/triangle_distance.h).
using ::pare::closest_point_on_triangle;

struct ClosestHit {
  double distance_squared = 0;
  std::uint32_t triangle = 0xFFFFFFFFu;  // index into the mesh's triangles
  std::uint32_t slot = 0xFFFFFFFFu;      // the BVH's own position of the triangle (a query hint)
};

class TriangleBvh {
 public:
  static constexpr std::uint32_t kNoHint = 0xFFFFFFFFu;

  // Builds over every triangle of `mesh` (object-median split on the longest
  // centroid axis, at most four triangles a leaf, then collapsed to four
  // children a node; subtrees are built in parallel with oneTBB). The layout
  // is the same for any thread count. Every index must be < vertex_count() and
  // every coordinate finite (checked by callers). Memory: about 50 bytes a
  // triangle (80 while building). `mesh` is not referenced afterwards.
  explicit TriangleBvh(const Mesh& mesh);
  ~TriangleBvh();
  TriangleBvh(TriangleBvh&&) noexcept;
  TriangleBvh& operator=(TriangleBvh&&) noexcept;

  // The closest triangle to p. `hint` is a slot from an earlier hit (nearby
  // queries get a tight first bound); it changes speed, never the answer.
  // With no triangles: distance_squared is infinity and triangle is 0xFFFFFFFF.
  ClosestHit closest(const double p[3], std::uint32_t hint = kNoHint) const;

  std::size_t triangle_count() const;
  std::size_t node_count() const;  // inner nodes (leaves live in their parents)
  int depth() const;               // levels, leaves included

 private:
  struct Data;
  std::unique_ptr<Data> d_;
};

// The same answer as TriangleBvh::closest by scanning every triangle.
ClosestHit closest_brute_force(const Mesh& mesh, const double p[3]);

}  // namespace pare::metrics
