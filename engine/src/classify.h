// Section 3.3: topological and geometric classification of one vertex, and
// the local loop (the polygon left when the vertex and its triangles go).
#pragma once

#include <cstdint>
#include <vector>

#include "pare/engine/decimate.h"
#include "state.h"

namespace pare::engine {

struct Fan {
  VertexClass cls = VertexClass::Complex;
  bool closed = false;
  // Walk order around the vertex v, counter-clockwise seen along the normal:
  // tris[k] = (v, loop[k], loop[k+1]) with loop[n] = loop[0] when closed; a
  // boundary fan has one more loop vertex than triangles.
  std::vector<VertexIndex> loop;
  std::vector<TriIndex> tris;
  std::vector<Vec3> tri_cross;  // cross product of each fan triangle (2 x area x normal)
  int feature[2] = {-1, -1};    // loop positions of the two feature edges (INTERIOR_EDGE)
  Vec3 normal;                  // unit, area-weighted: the average plane's normal
  Vec3 centroid;                // area-weighted centroid: a point of the average plane

  void clear() {
    loop.clear();
    tris.clear();
    tri_cross.clear();
    feature[0] = feature[1] = -1;
    cls = VertexClass::Complex;
    closed = false;
  }
};

// Scratch buffers for classify(), reused between calls so the hot loop does
// not allocate.
struct ClassifyScratch {
  std::vector<VertexIndex> a, b;
  std::vector<int> next;
  std::vector<std::uint8_t> has_prev;
};

// Fills `fan` and returns its class. cos_feature = cos(FEATURE EDGE ANGLE).
VertexClass classify(const MeshState& m, VertexIndex v, double cos_feature, Fan& fan, ClassifyScratch& s);

}  // namespace pare::engine
