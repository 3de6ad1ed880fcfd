// Keeve et al. 3.5 (after Schroeder et al. 1992): each remaining polygon is
// split in two along a SPLIT LINE between non-neighbouring loop vertices; the
// SPLIT PLANE holds the line and is orthogonal to the AVERAGE PLANE. A split
// counts only if every vertex of each half lies strictly on its own side; its
// quality is (smallest distance of a vertex to the plane) / (split length),
// and the best quality wins, if it reaches 1 / TRIANGLE ASPECT RATIO.
// 3.6: a split line that is already an edge of the mesh, or a final triangle
// that already exists, would change the topology and is refused.
#include "retriangulate.h"

#include <limits>

namespace pare::engine {

Retri Retriangulator::run(const MeshState& m, const Fan& fan, double min_ratio) {
  min_ratio_ = min_ratio;
  out_.clear();
  topology_hit_ = false;
  const std::size_t n = fan.tris.size();

  if (fan.cls == VertexClass::Simple) {
    if (n == 3 && m.triangle_exists(fan.loop[0], fan.loop[1], fan.loop[2])) return Retri::Topology;  // a tetrahedron
    return fill(m, fan.loop, fan.normal);
  }

  if (fan.cls == VertexClass::Boundary) {
    // note: the new boundary edge closes the polygon; if it exists already the
    // removal would collapse a hole (3.6).
    if (m.edge_exists(fan.loop.back(), fan.loop.front())) return Retri::Topology;
    return fill(m, fan.loop, fan.normal);
  }

  if (fan.cls == VertexClass::InteriorEdge) {
    // Split along the feature edge first: two polygons, one each side of the
    // crease, each with the average plane of its own side's triangles.
    const int f0 = fan.feature[0], f1 = fan.feature[1];
    if (f1 - f0 < 2 || int(n) - (f1 - f0) < 2) return Retri::NoSplit;  // one side is a single triangle
    const VertexIndex a = fan.loop[std::size_t(f0)], b = fan.loop[std::size_t(f1)];
    if (m.edge_exists(a, b)) return Retri::Topology;
    for (int side = 0; side < 2; ++side) {
      half_.clear();
      Vec3 nsum;
      const int from = side == 0 ? f0 : f1;
      const int to = side == 0 ? f1 : f0 + int(n);
      for (int k = from; k < to; ++k) {
        half_.push_back(fan.loop[std::size_t(k) % n]);
        nsum += fan.tri_cross[std::size_t(k) % n];
      }
      half_.push_back(fan.loop[std::size_t(to) % n]);
      const Retri r = fill(m, half_, normalized(nsum));
      if (r != Retri::Ok) return r;
    }
    return Retri::Ok;
  }
  return Retri::NoSplit;
}

Retri Retriangulator::fill(const MeshState& m, const std::vector<VertexIndex>& poly, Vec3 normal) {
  const std::size_t k = poly.size();
  verts_.assign(poly.begin(), poly.end());
  pts_.resize(k);
  for (std::size_t i = 0; i < k; ++i) pts_[i] = m.pos(poly[i]);
  pool_.clear();
  pool_.reserve((k + 2) * (k + 2));
  for (std::size_t i = 0; i < k; ++i) pool_.push_back(int(i));
  const Retri r = split(m, 0, k, normal);
  if (r == Retri::NoSplit && topology_hit_) return Retri::Topology;
  return r;
}

Retri Retriangulator::split(const MeshState& m, std::size_t offset, std::size_t count, Vec3 normal) {
  const int* idx = pool_.data() + offset;
  if (count == 3) {
    const Vec3 a = pts_[std::size_t(idx[0])], b = pts_[std::size_t(idx[1])], c = pts_[std::size_t(idx[2])];
    const Vec3 cr = cross(b - a, c - a);
    // note: strictly positive against the average plane, so no new triangle is
    // degenerate or flipped relative to the surface it replaces.
    if (!(dot(cr, normal) > 0)) return Retri::Fold;
    for (int j = 0; j < 3; ++j) out_.push_back(verts_[std::size_t(idx[j])]);
    return Retri::Ok;
  }

  double best = -1;
  std::size_t bi = 0, bj = 0;
  for (std::size_t i = 0; i + 2 < count; ++i) {
    const Vec3 a = pts_[std::size_t(idx[i])];
    for (std::size_t j = i + 2; j < count; ++j) {
      if (i == 0 && j == count - 1) continue;  // neighbours across the wrap
      const Vec3 dir = pts_[std::size_t(idx[j])] - a;
      const double len = length(dir);
      Vec3 sn = cross(dir, normal);
      const double sl = length(sn);
      if (!(len > 0) || !(sl > 0)) continue;
      sn = sn * (1.0 / sl);
      // Vertices between i and j (loop order) lie on the positive side of the
      // split plane, the rest on the negative side.
      double mind = std::numeric_limits<double>::infinity();
      bool ok = true;
      for (std::size_t q = 0; q < count && ok; ++q) {
        if (q == i || q == j) continue;
        const double d = dot(sn, pts_[std::size_t(idx[q])] - a);
        const double signed_d = (q > i && q < j) ? d : -d;
        if (!(signed_d > 0)) ok = false;
        mind = std::min(mind, signed_d);
      }
      if (!ok) continue;
      const double ratio = mind / len;
      if (ratio < min_ratio_ || ratio <= best) continue;
      if (m.edge_exists(verts_[std::size_t(idx[i])], verts_[std::size_t(idx[j])])) {
        topology_hit_ = true;
        continue;
      }
      best = ratio;
      bi = i;
      bj = j;
    }
  }
  if (best < 0) return Retri::NoSplit;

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
