// The paper's vertex-triangle ring structure (section 3.2, after [Sch92]) in
// flat arrays: the triangle list, and for each vertex the list of triangles
// using it. Neighbour lists are not stored: they are read off a vertex's ring
// (each triangle names the two neighbours it contributes), which saves 12
// bytes per triangle and cannot fall out of step with the triangles.
//
// Each ring lives in one pool with room to grow: built with two spare slots
// per vertex, a ring that outgrows its room moves to the end of the pool with
// twice the room. Rings of removed vertices are simply abandoned.
#pragma once

#include <cassert>
#include <cstdint>
#include <span>
#include <vector>

#include "pare/core/large_vector.h"
#include "pare/core/mesh.h"

namespace pare::engine {

using TriIndex = std::uint32_t;
inline constexpr TriIndex kDeadTriangle = 0xFFFFFFFFu;

class TriangleRings {
 public:
  // Returns false when a vertex has more triangles than a ring can hold
  // (65535); the caller treats such vertices as untouchable.
  void build(std::span<const VertexIndex> triangles, std::size_t vertex_count) {
    const std::size_t nt = triangles.size() / 3;
    LargeVector<std::uint32_t> valence(vertex_count, 0);
    for (std::size_t i = 0; i < nt * 3; ++i) ++valence[triangles[i]];
    at_.assign(vertex_count, Where{});
    std::uint64_t total = 0;
    for (std::size_t v = 0; v < vertex_count; ++v) {
      at_[v].offset = std::uint32_t(total);
      const std::uint32_t cap = valence[v] == 0 ? 0 : std::min<std::uint32_t>(valence[v] + kSlack, kMaxRing);
      at_[v].cap = std::uint16_t(cap);
      total += cap;
    }
    // note: a quarter of headroom absorbs ring moves without reallocating the pool.
    pool_.reserve(std::size_t(total + total / 4 + 16));
    pool_.resize(std::size_t(total));
    overfull_ = false;
    for (std::size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k) {
        const VertexIndex v = triangles[3 * t + k];
        Where& w = at_[v];
        if (w.count >= w.cap) {
          overfull_ = true;
          continue;
        }
        pool_[w.offset + w.count++] = TriIndex(t);
      }
  }

  // True when some vertex had more triangles than a ring holds; such vertices
  // have truncated rings and must be marked untouchable by the caller.
  bool overfull() const { return overfull_; }
  bool truncated(VertexIndex v, std::uint32_t valence) const { return valence > at_[v].cap; }

  std::span<const TriIndex> ring(VertexIndex v) const { return {pool_.data() + at_[v].offset, at_[v].count}; }
  // Hints for a vertex about to be visited: where its ring lies, then the ring.
  void prefetch_index(VertexIndex v) const { __builtin_prefetch(at_.data() + v); }
  void prefetch_ring(VertexIndex v) const { __builtin_prefetch(pool_.data() + at_[v].offset); }
  std::uint32_t size(VertexIndex v) const { return at_[v].count; }

  void remove(VertexIndex v, TriIndex t) {
    TriIndex* r = pool_.data() + at_[v].offset;
    const std::uint32_t n = at_[v].count;
    for (std::uint32_t i = 0; i < n; ++i)
      if (r[i] == t) {
        // note: keep the order of the rest so a vertex's ring order, and with it
        // every later decision, depends only on the sequence of edits.
        for (std::uint32_t j = i + 1; j < n; ++j) r[j - 1] = r[j];
        at_[v].count = std::uint16_t(n - 1);
        return;
      }
    assert(false && "triangle not in ring");
  }

  // Returns false if the ring would exceed kMaxRing.
  bool can_add(VertexIndex v, std::uint32_t extra) const { return at_[v].count + extra <= kMaxRing; }

  void add(VertexIndex v, TriIndex t) {
    if (at_[v].count == at_[v].cap) grow(v);
    Where& w = at_[v];
    pool_[w.offset + w.count++] = t;
  }

  void release(VertexIndex v) { at_[v].count = 0; }

  std::size_t bytes() const { return pool_.capacity() * sizeof(TriIndex) + at_.capacity() * sizeof(Where); }

  static constexpr std::uint32_t kMaxRing = 65535;

 private:
  static constexpr std::uint32_t kSlack = 2;

  void grow(VertexIndex v) {
    Where& w = at_[v];
    const std::uint32_t new_cap = std::min<std::uint32_t>(std::max<std::uint32_t>(w.cap * 2u, 4), kMaxRing);
    const std::size_t at = pool_.size();
    pool_.resize(at + new_cap);
    for (std::uint32_t i = 0; i < w.count; ++i) pool_[at + i] = pool_[w.offset + i];
    w.offset = std::uint32_t(at);
    w.cap = std::uint16_t(new_cap);
  }

  // note: where a ring lies, its length and its room side by side: read
  // together at every visit, as three arrays they were three cache misses.
  struct Where {
    std::uint32_t offset = 0;
    std::uint16_t count = 0, cap = 0;
  };
  LargeVector<TriIndex> pool_;
  LargeVector<Where> at_;
  bool overfull_ = false;
};

}  // namespace pare::engine
