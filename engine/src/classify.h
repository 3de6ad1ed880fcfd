// Section 3.3: topological and geometric classification of one vertex, and
// the local loop (the polygon left when the vertex and its triangles go).
#pragma once

#include <cstdint>
#include <vector>

#include "pare/engine/decimate.h"
#include "scratch.h"
#include "state.h"

namespace pare::engine {

struct Fan {
  VertexClass cls = VertexClass::Complex;
  VertexIndex centre = 0;  // the vertex the fan surrounds
  bool closed = false;
  // Walk order around the vertex v, counter-clockwise seen along the normal:
  // tris[k] = (v, loop[k], loop[k+1]) with loop[n] = loop[0] when closed; a
  // boundary fan has one more loop vertex than triangles.
  Scratch<VertexIndex> loop;
  Scratch<TriIndex> tris;
  Scratch<Vec3> pts;          // positions of the loop vertices
  Scratch<Vec3> tri_cross;    // cross product of each fan triangle (2 x area x normal)
  Scratch<double> tri_len;    // |tri_cross|
  int feature[2] = {-1, -1};  // loop positions of the two feature edges (INTERIOR_EDGE)
  Vec3 normal;                // unit, area-weighted: the average plane's normal
  Vec3 centroid;              // area-weighted centroid: a point of the average plane

  void clear() {
    loop.clear();
    tris.clear();
    pts.clear();
    tri_cross.clear();
    tri_len.clear();
    feature[0] = feature[1] = -1;
    cls = VertexClass::Complex;
    closed = false;
  }
};

// Scratch buffers for classify(), reused between calls so the hot loop does
// not allocate.
struct ClassifyScratch {
  Scratch<VertexIndex> a, b;
  Scratch<int> next;
  Scratch<std::uint8_t> has_prev;
};

// Fills `fan` and returns its class. cos_feature = cos(FEATURE EDGE ANGLE).
VertexClass classify(const MeshState& m, VertexIndex v, double cos_feature, Fan& fan, ClassifyScratch& s);

// How many of a fill's triangles may have no area on the output grid: fewer
// than the fan has. note: Marching Cubes crowds vertices where the surface
// passes near a voxel corner, and those on one grid point make flat triangles
// whatever fill replaces their neighbour; a fill with fewer of them lets the
// crowd thin out instead of freezing it. Asked only when a fill has one.
inline int flat_allowance(const MeshState& m, const Fan& fan) {
  int flat = 0;
  for (TriIndex t : fan.tris) {
    const VertexIndex* c = m.corners(t);
    flat += m.flat_on_grid(c[0], c[1], c[2]) ? 1 : 0;
  }
  return flat > 0 ? flat - 1 : 0;
}

}  // namespace pare::engine
