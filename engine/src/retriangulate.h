// Section 3.5 and 3.6: fill the hole a removed vertex leaves by recursive loop
// splitting, never creating an edge or triangle that already exists.
#pragma once

#include <cstdint>
#include <vector>

#include "classify.h"

namespace pare::engine {

enum class Retri : std::uint8_t {
  Ok,
  NoSplit,   // no split line keeps both halves on their sides within the aspect ratio
  Topology,  // the only fills would duplicate an edge or a triangle (3.6)
  Fold,      // a new triangle would face against its average plane
};

class Retriangulator {
 public:
  // On Ok, triangles() holds the new triangles as vertex triples, oriented as
  // the fan was. min_ratio = 1 / TRIANGLE ASPECT RATIO.
  Retri run(const MeshState& m, const Fan& fan, double min_ratio);
  const std::vector<VertexIndex>& triangles() const { return out_; }

 private:
  Retri fill(const MeshState& m, const std::vector<VertexIndex>& poly, Vec3 normal);
  Retri split(const MeshState& m, std::size_t offset, std::size_t count, Vec3 normal);

  double min_ratio_ = 0;
  std::vector<VertexIndex> out_;
  std::vector<VertexIndex> verts_;  // the polygon being filled
  std::vector<Vec3> pts_;           // its positions
  std::vector<int> pool_;           // sub-polygons as positions into verts_, stacked
  std::vector<VertexIndex> half_;
  bool topology_hit_ = false;
};

}  // namespace pare::engine
