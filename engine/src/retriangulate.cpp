// Keeve et al. 3.5 (after Schroeder et al. 1992): each remaining polygon is
// split in two along a SPLIT LINE between non-neighbouring loop vertices; the
// SPLIT PLANE holds the line and is orthogonal to the AVERAGE PLANE. A split
// counts only if every vertex of each half lies strictly on its own side (but
// an end's neighbour at the end's very point, see split()); its
// quality is (smallest distance of a vertex to the plane) / (split length),
// and the best quality wins, if it reaches 1 / TRIANGLE ASPECT RATIO.
// 3.6: a split line that is already an edge of the mesh, or a final triangle
// that already exists, would change the topology and is refused; so is a new
// edge between two locked (chunk seam) vertices, which the neighbouring chunk
// may make as well.
#include "retriangulate.h"

#include <cmath>
#include <limits>

namespace pare::engine {

bool Retriangulator::tetrahedron(const MeshState& m, const Fan& fan) {
  return m.triangle_exists(fan.loop[0], fan.loop[1], fan.loop[2]) ||
         (m.seam_edge(fan.loop[0], fan.loop[1]) && m.seam_edge(fan.loop[1], fan.loop[2]));
}

bool Retriangulator::blocked(const MeshState& m, const Fan& fan) {
  const std::size_t n = fan.tris.size();
  switch (fan.cls) {
    case VertexClass::Simple: return n == 3 && tetrahedron(m, fan);
    case VertexClass::Boundary:
      // note: the new boundary edge closes the polygon; if it exists already the
      // removal would collapse a hole (3.6).
      return m.edge_exists(fan.loop.back(), fan.loop.front()) || m.seam_edge(fan.loop.back(), fan.loop.front());
    case VertexClass::InteriorEdge: {
      const int f0 = fan.feature[0], f1 = fan.feature[1];
      if (f1 - f0 < 2 || int(n) - (f1 - f0) < 2) return false;  // the line is a loop edge: no split, no block
      const VertexIndex a = fan.loop[std::size_t(f0)], b = fan.loop[std::size_t(f1)];
      return m.edge_exists(a, b) || m.seam_edge(a, b);
    }
    default: return false;
  }
}

Retri Retriangulator::run(const MeshState& m, const Fan& fan, double min_ratio) {
  min_ratio_ = min_ratio;
  out_.clear();
  topology_hit_ = false;
  fan_ = &fan;
  flat_left_ = -1;
  worst_ratio_ = std::numeric_limits<double>::infinity();
  const std::size_t n = fan.tris.size();
  if (blocked(m, fan)) return Retri::Blocked;

  if (fan.cls == VertexClass::Simple) return fill(m, fan.loop.data(), fan.pts.data(), n, fan.normal);
  if (fan.cls == VertexClass::Boundary) return fill(m, fan.loop.data(), fan.pts.data(), fan.loop.size(), fan.normal);

  if (fan.cls == VertexClass::InteriorEdge) {
    // Split along the feature edge first: two polygons, one each side of the
    // crease, each with the average plane of its own side's triangles.
    const int f0 = fan.feature[0], f1 = fan.feature[1];
    if (f1 - f0 < 2 || int(n) - (f1 - f0) < 2) return Retri::NoSplit;  // one side is a single triangle
    for (int side = 0; side < 2; ++side) {
      half_.clear();
      half_pts_.clear();
      Vec3 nsum;
      const int from = side == 0 ? f0 : f1;
      const int to = side == 0 ? f1 : f0 + int(n);
      for (int k = from; k <= to; ++k) {
        half_.push_back(fan.loop[std::size_t(k) % n]);
        half_pts_.push_back(fan.pts[std::size_t(k) % n]);
        if (k < to) nsum += fan.tri_cross[std::size_t(k) % n];
      }
      const Retri r = fill(m, half_.data(), half_pts_.data(), half_.size(), normalized(nsum));
      if (r != Retri::Ok) return r;
    }
    return Retri::Ok;
  }
  return Retri::NoSplit;
}

Retri Retriangulator::fill(const MeshState& m, const VertexIndex* verts, const Vec3* pts, std::size_t k, Vec3 normal) {
  pool_.clear();
  for (std::size_t i = 0; i < k; ++i)
    pool_.push_back({pts[i], verts[i], m.grid ? m.snapped(verts[i]) : MeshState::GridPoint{}});
  const Retri r = split(m, 0, k, normal);
  if (r == Retri::NoSplit && topology_hit_) return Retri::Topology;
  return r;
}

// The polygon is pool_[offset, offset + count); its halves are pushed after it,
// so every sub-polygon is contiguous and the hot loops read no indirection.
Retri Retriangulator::split(const MeshState& m, std::size_t offset, std::size_t count, Vec3 normal) {
  if (count == 3) {
    const Corner* c = pool_.data() + offset;
    const Vec3 cr = cross(c[1].p - c[0].p, c[2].p - c[0].p);
    // note: strictly positive against the average plane, so no new triangle is
    // degenerate or flipped relative to the surface it replaces; on a
    // quantized output's grid, a fill has fewer flat triangles than the fan.
    // A split line has a length, so a coincident pair here is a hole edge.
    if (!(dot(cr, normal) > 0) && !on_zero_hole_edge(c[0].p, c[1].p, c[2].p, true, true)) return Retri::Fold;
    if (m.grid && MeshState::flat(c[0].q, c[1].q, c[2].q)) {
      if (flat_left_ < 0) flat_left_ = flat_allowance(m, *fan_);
      if (flat_left_ == 0) return Retri::Fold;
      --flat_left_;
    }
    for (int j = 0; j < 3; ++j) out_.push_back(c[j].v);
    return Retri::Ok;
  }

  // note: the existing-edge test reads the mesh and is the costly part, so it
  // runs only on the winner; a refused winner is excluded and the search redone.
  double best = -1;
  std::size_t bi = 0, bj = 0;
  excluded_.clear();
  bool twins = false;  // a hole edge of length 0
  for (std::size_t q = 0; q < count; ++q)
    twins |= same_point(pool_[offset + q].p, pool_[offset + (q + 1 == count ? 0 : q + 1)].p);
  for (;;) {
    const Corner* c = pool_.data() + offset;
    best = -1;
    for (std::size_t i = 0; i + 2 < count; ++i) {
      const Vec3 a = c[i].p;
      for (std::size_t j = i + 2; j < count; ++j) {
        if (i == 0 && j == count - 1) continue;  // neighbours across the wrap
        const Vec3 dir = c[j].p - a;
        const double len2 = dot(dir, dir);
        const Vec3 sn = cross(dir, normal);
        const double sl2 = dot(sn, sn);
        if (!(len2 > 0) || !(sl2 > 0)) continue;
        // Vertices strictly between i and j (loop order) lie on the positive
        // side of the split plane, the rest on the negative side. Distances
        // stay scaled by |sn| until the ratio is formed.
        // note: one vertex closer than the best ratio so far (or the aspect
        // limit) already rules the split out, so most candidates stop after a
        // vertex or two. The test is on squares, to spare a square root per
        // candidate; its margin keeps it strictly conservative, and the ratio
        // of a survivor is computed exactly as without it.
        const double r = std::max(best, min_ratio_);
        const double prune2 = r * r * (sl2 * len2) * (1.0 - 1e-9);
        double mind = std::numeric_limits<double>::infinity();
        std::size_t q = i + 1;
        // note: an end's neighbour at the same point as the end (a
        // zero-length hole edge, where Marching Cubes made coincident
        // vertices) lies on the line, and is not measured: its triangle will
        // have no area, as the one it replaces had none.
        const Vec3 b = c[j].p;
        for (; q < j; ++q) {
          const double d = dot(sn, c[q].p - a);
          if (!(d > 0) || d * d < prune2) {
            if (twins && ((q == i + 1 && same_point(c[q].p, a)) || (q + 1 == j && same_point(c[q].p, b)))) continue;
            break;
          }
          mind = std::min(mind, d);
        }
        if (q < j) continue;
        // The other side, walking on from j so the likeliest nearest come first.
        bool ok = true;
        for (std::size_t k = j + 1; k < count + i; ++k) {
          const Vec3 pk = c[k < count ? k : k - count].p;
          const double d = -dot(sn, pk - a);
          if (!(d > 0) || d * d < prune2) {
            if (twins && ((k == j + 1 && same_point(pk, b)) || (k + 1 == count + i && same_point(pk, a)))) continue;
            ok = false;
            break;
          }
          mind = std::min(mind, d);
        }
        if (!ok) continue;
        const double ratio = mind / std::sqrt(sl2 * len2);
        if (ratio < min_ratio_ || ratio <= best) continue;
        if (is_excluded(i, j)) continue;
        best = ratio;
        bi = i;
        bj = j;
      }
    }
    if (best < 0) return Retri::NoSplit;
    if (!m.edge_exists(c[bi].v, c[bj].v) && !m.seam_edge(c[bi].v, c[bj].v)) break;
    topology_hit_ = true;
    excluded_.push_back({bi, bj});
  }

  worst_ratio_ = std::min(worst_ratio_, best);
  // Stack both halves after the current polygon, then fill each.
  const std::size_t left = pool_.size();
  for (std::size_t q = bi; q <= bj; ++q) pool_.push_back(pool_[offset + q]);
  const std::size_t right = pool_.size();
  for (std::size_t q = bj; q < count; ++q) pool_.push_back(pool_[offset + q]);
  for (std::size_t q = 0; q <= bi; ++q) pool_.push_back(pool_[offset + q]);
  const std::size_t left_count = bj - bi + 1, right_count = count - (bj - bi) + 1;
  Retri r = split(m, left, left_count, normal);
  if (r == Retri::Ok) r = split(m, right, right_count, normal);
  pool_.resize(left);
  return r;
}

}  // namespace pare::engine
