// The mutable mesh the decimator works on: the caller's positions (never
// copied, never moved: vertex decimation only deletes), a private copy of the
// triangles whose slots are reused by retriangulation, and the rings.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "geometry.h"
#include "pare/core/large_vector.h"
#include "pare/engine/decimate.h"
#include "ring.h"

namespace pare::engine {

struct MeshState {
  const float* positions = nullptr;
  // The caller's locks when they are chunk seams (Input::locks_are_seams), or null.
  const std::uint8_t* locked = nullptr;
  // Four words per slot: the three corners, then the head of the slot's list
  // of attached points (target mode). tris[4s] == kDeadTriangle marks a free slot.
  // note: the head shares the corners' cache line; in an array of its own
  // it was a cache miss for every fan triangle whose points were gathered.
  static constexpr std::size_t kSlotWords = 4;
  LargeVector<VertexIndex> tris;
  TriangleRings rings;
  std::uint64_t live_triangles = 0;
  const OutputGrid* grid = nullptr;  // set when the output is quantized

  Vec3 pos(VertexIndex v) const { return load(positions + 3 * std::size_t(v)); }
  const VertexIndex* corners(TriIndex t) const { return tris.data() + kSlotWords * std::size_t(t); }
  VertexIndex* corners(TriIndex t) { return tris.data() + kSlotWords * std::size_t(t); }
  std::uint32_t& head(TriIndex t) { return tris[kSlotWords * std::size_t(t) + 3]; }
  std::uint32_t head(TriIndex t) const { return tris[kSlotWords * std::size_t(t) + 3]; }
  std::size_t slots() const { return tris.size() / kSlotWords; }

  // The caller's triangles (three indices each) in slots, every list empty.
  void load_triangles(std::span<const VertexIndex> t, std::uint32_t empty_head) {
    tris.resize(t.size() / 3 * kSlotWords);
    for (std::size_t s = 0; s < t.size() / 3; ++s) {
      VertexIndex* c = tris.data() + kSlotWords * s;
      c[0] = t[3 * s];
      c[1] = t[3 * s + 1];
      c[2] = t[3 * s + 2];
      c[3] = empty_head;
    }
  }

  static bool has(const VertexIndex* c, VertexIndex v) { return c[0] == v || c[1] == v || c[2] == v; }

  using GridPoint = std::array<std::int64_t, 3>;

  // The grid point a vertex is written on, computed as Draco's quantizer does (in float).
  GridPoint snapped(VertexIndex v) const {
    const float* p = positions + 3 * std::size_t(v);
    GridPoint q{};
    for (int k = 0; k < 3; ++k) {
      const float s = (p[k] - grid->origin[k]) * grid->inverse_step + 0.5f;
      // floor(s), without a call into libm (the baseline x86-64 has no floor instruction)
      const auto t = std::int64_t(s);
      q[std::size_t(k)] = s < float(t) ? t - 1 : t;
    }
    return q;
  }

  // Would triangle abc have no area once written on the output grid?
  bool flat_on_grid(VertexIndex a, VertexIndex b, VertexIndex c) const {
    return grid && flat(snapped(a), snapped(b), snapped(c));
  }

  static bool flat(const GridPoint& qa, const GridPoint& qb, const GridPoint& qc) {
    const std::int64_t ux = qb[0] - qa[0], uy = qb[1] - qa[1], uz = qb[2] - qa[2];
    const std::int64_t wx = qc[0] - qa[0], wy = qc[1] - qa[1], wz = qc[2] - qa[2];
    // note: grid indices stay below 2^31, so each product fits in 62 bits.
    return uy * wz == uz * wy && uz * wx == ux * wz && ux * wy == uy * wx;
  }

  // note: most edge queries (a split line, a fan's new edges, a swap's other
  // diagonal) ask about an edge that does not exist. A word per vertex with a
  // bit for each neighbour (chosen by a hash of its index) says so for most
  // of them without reading the vertex's triangles, which were a cache miss
  // each (32 bits were as fast as 64 on a 2.1M scalp, for half the memory).
  // The bits are a superset: set from every triangle at the start and
  // recomputed for a vertex whenever its ring changes. Empty: no filter.
  LargeVector<std::uint32_t> neighbour_bits;
  static std::uint32_t bit_of(VertexIndex v) { return std::uint32_t(1) << ((v * 0x9E3779B1u) >> 27); }
  void start_neighbour_bits(std::size_t vertex_count) {
    neighbour_bits.assign(vertex_count, 0);
    for (std::size_t t = 0; t < tris.size(); t += kSlotWords) {
      const VertexIndex* c = tris.data() + t;
      const std::uint32_t all = bit_of(c[0]) | bit_of(c[1]) | bit_of(c[2]);
      for (int j = 0; j < 3; ++j) neighbour_bits[c[j]] |= all;
    }
  }
  void refresh_neighbour_bits(VertexIndex v) {
    std::uint32_t bits = 0;
    for (TriIndex t : rings.ring(v)) {
      const VertexIndex* c = corners(t);
      bits |= bit_of(c[0]) | bit_of(c[1]) | bit_of(c[2]);
    }
    neighbour_bits[v] = bits;
  }

  // Is there a triangle using both p and q? (An edge p-q exists.)
  bool edge_exists(VertexIndex p, VertexIndex q) const {
    if (!neighbour_bits.empty() && !(neighbour_bits[p] & bit_of(q))) return false;
    for (TriIndex t : rings.ring(p))
      if (has(corners(t), q)) return true;
    return false;
  }

  // note: two locked vertices lie on a chunk seam, and the chunk beyond it may
  // join them too; an edge or triangle made only of seam vertices could then
  // exist twice in the stitched mesh, which this chunk cannot see. So a new
  // edge between two locked vertices counts as existing (3.6's rule, applied
  // to the neighbour's half of the mesh).
  bool seam_edge(VertexIndex p, VertexIndex q) const { return locked && locked[p] && locked[q]; }

  bool triangle_exists(VertexIndex a, VertexIndex b, VertexIndex c) const {
    for (TriIndex t : rings.ring(a)) {
      const VertexIndex* k = corners(t);
      if (has(k, b) && has(k, c)) return true;
    }
    return false;
  }

  // Area-weighted normal: the sum of the ring's triangle cross products
  // (each is twice the triangle's area along its unit normal), normalised.
  Vec3 vertex_normal(VertexIndex v) const {
    Vec3 n;
    for (TriIndex t : rings.ring(v)) {
      const VertexIndex* k = corners(t);
      const Vec3 a = pos(k[0]);
      n += cross(pos(k[1]) - a, pos(k[2]) - a);
    }
    return normalized(n);
  }
};

}  // namespace pare::engine
