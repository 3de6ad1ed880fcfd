// An indexed min-heap of vertices keyed by their costs:
// target mode removes the cheapest vertex first (as vtkDecimatePro does), and
// a vertex's key changes whenever a removal changes its fan. Ties go to the
// lower vertex index, so the order of removals depends only on the costs,
// never on the heap's history (or its shape).
// note: each entry carries a copy of its key, and the heap is 4-ary. Sifting
// through a million vertices by reading the caller's array at every step was
// a cache miss a comparison and 14% of the engine's time on a 2.1M scalp; a
// 4-ary heap halves the levels a pop walks, and a level's four children share
// a cache line.
#pragma once

#include <cstdint>
#include <vector>

#include "pare/core/large_vector.h"
#include "pare/core/mesh.h"

namespace pare::engine {

class VertexHeap {
 public:
  void reset(std::size_t vertex_count) {
    pos_.assign(vertex_count, kAbsent);
    // note: every vertex may be queued at once; one allocation of that size
    // spares the doubling's up to 2x of spare capacity.
    heap_.clear();
    heap_.shrink_to_fit();
    heap_.reserve(vertex_count);
  }
  bool empty() const { return heap_.empty(); }
  std::size_t size() const { return heap_.size(); }
  VertexIndex top() const { return heap_[0].v; }
  bool contains(VertexIndex v) const { return pos_[v] != kAbsent; }
  void prefetch(VertexIndex v) const { __builtin_prefetch(pos_.data() + v); }

  float top_key() const { return heap_[0].key; }

  // Inserts v with this key, or moves it to where its new key puts it.
  void update(VertexIndex v, float key) {
    const Entry e{key, v};
    std::uint32_t i = pos_[v];
    if (i == kAbsent) {
      i = std::uint32_t(heap_.size());
      heap_.push_back(e);
      up(i, e);
      return;
    }
    if (less(e, heap_[i]))
      up(i, e);
    else
      down(i, e);
  }

  void erase(VertexIndex v) {
    const std::uint32_t i = pos_[v];
    if (i == kAbsent) return;
    pos_[v] = kAbsent;
    const Entry last = heap_.back();
    heap_.pop_back();
    if (i == heap_.size()) return;
    if (less(last, heap_[i]))
      up(i, last);
    else
      down(i, last);
  }

  VertexIndex pop() {
    const VertexIndex v = heap_[0].v;
    erase(v);
    return v;
  }

  std::size_t bytes() const { return pos_.capacity() * 4 + heap_.capacity() * sizeof(Entry); }

 private:
  static constexpr std::uint32_t kAbsent = 0xFFFFFFFFu;
  static constexpr std::uint32_t kArity = 4;

  struct Entry {
    float key;
    VertexIndex v;
  };

  static bool less(const Entry& a, const Entry& b) { return a.key < b.key || (a.key == b.key && a.v < b.v); }

  // Places e at or above slot i.
  void up(std::uint32_t i, Entry e) {
    while (i > 0) {
      const std::uint32_t parent = (i - 1) / kArity;
      if (!less(e, heap_[parent])) break;
      heap_[i] = heap_[parent];
      pos_[heap_[i].v] = i;
      i = parent;
    }
    heap_[i] = e;
    pos_[e.v] = i;
  }
  // Places e at or below slot i.
  void down(std::uint32_t i, Entry e) {
    const std::uint32_t n = std::uint32_t(heap_.size());
    for (;;) {
      const std::uint32_t first = kArity * i + 1;
      if (first >= n) break;
      const std::uint32_t last = first + kArity < n ? first + kArity : n;
      std::uint32_t c = first;
      for (std::uint32_t k = first + 1; k < last; ++k)
        if (less(heap_[k], heap_[c])) c = k;
      if (!less(heap_[c], e)) break;
      heap_[i] = heap_[c];
      pos_[heap_[i].v] = i;
      i = c;
    }
    heap_[i] = e;
    pos_[e.v] = i;
  }

  LargeVector<std::uint32_t> pos_;
  std::vector<Entry> heap_;
};

}  // namespace pare::engine
