// The metrics' big arrays use the shared huge-page vector.
#pragma once

#include "pare/core/large_vector.h"

namespace pare::metrics {
using pare::LargeAllocator;
using pare::LargeVector;
}  // namespace pare::metrics
