// The vertex heap behind target mode's order of removals: whatever the
// sequence of inserts, key changes and pops, it must pop the smallest key
// first and, among equal keys, the lowest vertex; the removal order (and with
// it every output byte) rests on that.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "heap.h"

namespace pare::engine {
namespace {

TEST(VertexHeap, PopsByKeyThenIndexThroughUpdatesAndPops) {
  constexpr std::size_t kVertices = 5000;
  std::mt19937 rng(7);
  // note: few distinct keys, so ties are common and the index must decide them.
  std::uniform_int_distribution<int> key_of(0, 60);
  std::uniform_int_distribution<std::size_t> vertex_of(0, kVertices - 1);
  std::vector<float> key(kVertices, 0.0f);
  VertexHeap heap;
  heap.reset(kVertices);
  std::set<std::pair<float, VertexIndex>> expected;
  auto set_key = [&](VertexIndex v, float k) {
    if (heap.contains(v)) expected.erase({key[v], v});
    key[v] = k;
    heap.update(v, k);
    expected.insert({k, v});
  };
  for (std::size_t v = 0; v < kVertices; v += 2) set_key(VertexIndex(v), float(key_of(rng)) * 0.25f);
  std::size_t pops = 0;
  for (int step = 0; step < 40000 && !expected.empty(); ++step) {
    ASSERT_EQ(heap.size(), expected.size());
    if (step % 3 == 0) {
      const VertexIndex v = heap.pop();
      ASSERT_EQ(v, expected.begin()->second) << "step " << step;
      expected.erase(expected.begin());
      ++pops;
    } else {
      // Raise, lower or insert a random vertex's key.
      set_key(VertexIndex(vertex_of(rng)), float(key_of(rng)) * 0.25f);
    }
  }
  while (!expected.empty()) {
    ASSERT_EQ(heap.top(), expected.begin()->second);
    ASSERT_EQ(heap.pop(), expected.begin()->second);
    expected.erase(expected.begin());
    ++pops;
  }
  EXPECT_TRUE(heap.empty());
  EXPECT_GT(pops, kVertices / 2);
}

TEST(VertexHeap, EraseKeepsTheRestInOrder) {
  std::vector<float> key = {5, 1, 4, 1, 3, 9, 2, 6};
  VertexHeap heap;
  heap.reset(key.size());
  for (std::size_t v = 0; v < key.size(); ++v) heap.update(VertexIndex(v), key[v]);
  heap.erase(4);  // key 3
  heap.erase(1);  // key 1, the top
  EXPECT_FALSE(heap.contains(4));
  std::vector<VertexIndex> order;
  while (!heap.empty()) order.push_back(heap.pop());
  EXPECT_EQ(order, (std::vector<VertexIndex>{3, 6, 2, 0, 7, 5}));
}

}  // namespace
}  // namespace pare::engine
