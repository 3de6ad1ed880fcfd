// An indexed binary min-heap of vertices, keyed by a caller-owned array of
// costs: target mode removes the cheapest vertex first (as vtkDecimatePro
// does), and a vertex's key changes whenever a removal changes its fan.
// Ties go to the lower vertex index, so the order of removals depends only
// on the costs, never on the heap's history.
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
    heap_.clear();
  }
  bool empty() const { return heap_.empty(); }
  std::size_t size() const { return heap_.size(); }
  VertexIndex top() const { return heap_[0]; }
  bool contains(VertexIndex v) const { return pos_[v] != kAbsent; }

  // Inserts v, or moves it to where key[v] (changed by the caller) puts it.
  void update(VertexIndex v, const float* key) {
    std::uint32_t i = pos_[v];
    if (i == kAbsent) {
      i = std::uint32_t(heap_.size());
      heap_.push_back(v);
      pos_[v] = i;
      up(i, key);
      return;
    }
    if (!up(i, key)) down(i, key);
  }

  void erase(VertexIndex v, const float* key) {
    const std::uint32_t i = pos_[v];
    if (i == kAbsent) return;
    pos_[v] = kAbsent;
    const VertexIndex last = heap_.back();
    heap_.pop_back();
    if (i == heap_.size()) return;
    heap_[i] = last;
    pos_[last] = i;
    if (!up(i, key)) down(i, key);
  }

  VertexIndex pop(const float* key) {
    const VertexIndex v = heap_[0];
    erase(v, key);
    return v;
  }

  std::size_t bytes() const { return pos_.capacity() * 4 + heap_.capacity() * sizeof(VertexIndex); }

 private:
  static constexpr std::uint32_t kAbsent = 0xFFFFFFFFu;

  static bool less(VertexIndex a, VertexIndex b, const float* key) {
    return key[a] < key[b] || (key[a] == key[b] && a < b);
  }
  // Returns whether v moved.
  bool up(std::uint32_t i, const float* key) {
    const VertexIndex v = heap_[i];
    const std::uint32_t start = i;
    while (i > 0) {
      const std::uint32_t parent = (i - 1) / 2;
      if (!less(v, heap_[parent], key)) break;
      heap_[i] = heap_[parent];
      pos_[heap_[i]] = i;
      i = parent;
    }
    heap_[i] = v;
    pos_[v] = i;
    return i != start;
  }
  void down(std::uint32_t i, const float* key) {
    const VertexIndex v = heap_[i];
    const std::uint32_t n = std::uint32_t(heap_.size());
    for (;;) {
      std::uint32_t c = 2 * i + 1;
      if (c >= n) break;
      if (c + 1 < n && less(heap_[c + 1], heap_[c], key)) ++c;
      if (!less(heap_[c], v, key)) break;
      heap_[i] = heap_[c];
      pos_[heap_[i]] = i;
      i = c;
    }
    heap_[i] = v;
    pos_[v] = i;
  }

  LargeVector<std::uint32_t> pos_;
  std::vector<VertexIndex> heap_;
};

}  // namespace pare::engine
