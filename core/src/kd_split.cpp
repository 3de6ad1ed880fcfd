#include "pare/core/kd_split.h"

#include <algorithm>

namespace pare {

int kd_split_longest_axis(std::span<std::uint32_t> ids, std::size_t begin, std::size_t end, std::size_t at,
                          std::span<const float> xyz) {
  float lo[3], hi[3];
  for (int k = 0; k < 3; ++k) lo[k] = hi[k] = xyz[3 * std::size_t(ids[begin]) + std::size_t(k)];
  for (std::size_t i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      const float x = xyz[3 * std::size_t(ids[i]) + std::size_t(k)];
      lo[k] = std::min(lo[k], x);
      hi[k] = std::max(hi[k], x);
    }
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
  const auto a = std::size_t(axis);
  std::nth_element(ids.begin() + std::ptrdiff_t(begin), ids.begin() + std::ptrdiff_t(at),
                   ids.begin() + std::ptrdiff_t(end), [&](std::uint32_t u, std::uint32_t v) {
                     const float cu = xyz[3 * std::size_t(u) + a], cv = xyz[3 * std::size_t(v) + a];
                     return cu < cv || (cu == cv && u < v);
                   });
  return axis;
}

}  // namespace pare
