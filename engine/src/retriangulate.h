// Section 3.5 and 3.6: fill the hole a removed vertex leaves by recursive loop
// splitting, never creating an edge or triangle that already exists.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "classify.h"

namespace pare::engine {

enum class Retri : std::uint8_t {
  Ok,
  NoSplit,   // no split line keeps both halves on their sides within the aspect ratio
  Topology,  // the only fills would duplicate an edge or a triangle (3.6)
  Blocked,   // every fill would: the boundary's closing edge, a crease's line
             // or a tetrahedron's last triangle already exists (3.6)
  Fold,      // a new triangle would face against its average plane
};

class Retriangulator {
 public:
  // On Ok, triangles() holds the new triangles as vertex triples, oriented as
  // the fan was. min_ratio = 1 / TRIANGLE ASPECT RATIO.
  Retri run(const MeshState& m, const Fan& fan, double min_ratio);
  // Would every fill of this fan make an edge or triangle that exists already
  // (run's Blocked): the boundary's closing edge, a crease's line, a
  // tetrahedron's last triangle? Fills other than run's ask it too.
  static bool blocked(const MeshState& m, const Fan& fan);
  // A closed fan of three whose one fill is a triangle already there (a
  // tetrahedron), or may be across a chunk seam.
  static bool tetrahedron(const MeshState& m, const Fan& fan);
  const std::vector<VertexIndex>& triangles() const { return out_; }
  std::vector<VertexIndex>& mutable_triangles() { return out_; }
  // On Ok, the smallest ratio (distance / split length) among the splits
  // taken: how far the aspect ratio must allow for this fill.
  double worst_ratio() const { return worst_ratio_; }

 private:
  struct Corner {
    Vec3 p;
    VertexIndex v;
    MeshState::GridPoint q;  // on the output grid, when there is one
  };
  Retri fill(const MeshState& m, const VertexIndex* verts, const Vec3* pts, std::size_t k, Vec3 normal);
  Retri split(const MeshState& m, std::size_t offset, std::size_t count, Vec3 normal);

  double min_ratio_ = 0;
  double worst_ratio_ = 0;
  std::vector<VertexIndex> out_;
  const Fan* fan_ = nullptr;
  int flat_left_ = -1;    // new triangles that may still be flat on the output grid; -1: not counted yet
  Scratch<Corner> pool_;  // sub-polygons, stacked
  Scratch<VertexIndex> half_;
  Scratch<Vec3> half_pts_;
  bool topology_hit_ = false;
  // Splits of the current polygon refused because their line is already an edge.
  std::vector<std::pair<std::size_t, std::size_t>> excluded_;
  bool is_excluded(std::size_t i, std::size_t j) const {
    for (const auto& e : excluded_)
      if (e.first == i && e.second == j) return true;
    return false;
  }
};

}  // namespace pare::engine
