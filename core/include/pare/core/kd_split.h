// The one k-d cut pare makes, shared by the chunk planner (over vertices) and
// the .pdrc writer (over triangle centroids): across the longest side of the
// points' box, at a given rank, ties broken by id so that the cut is the same
// on every platform.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace pare {

// Reorders ids[begin, end) (end - begin >= 1) so that ids[at] is the point
// of rank `at - begin` along the longest axis of their box, with the smaller
// ones before it and the larger after (std::nth_element, (coordinate, id)
// order). `xyz` holds three floats per id. Returns the axis (0, 1 or 2).
int kd_split_longest_axis(std::span<std::uint32_t> ids, std::size_t begin, std::size_t end, std::size_t at,
                          std::span<const float> xyz);

}  // namespace pare
