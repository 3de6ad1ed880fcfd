// Freeing a vector's storage.
#pragma once

#include <vector>

namespace pare {

// note: `v = {}` does not free: it picks the initializer-list assignment,
// which empties the vector and keeps its capacity (a "freed" 800 MB array
// of positions stayed allocated that way).
template <typename T, typename A>
void release(std::vector<T, A>& v) {
  std::vector<T, A>().swap(v);
}

}  // namespace pare
