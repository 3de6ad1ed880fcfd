// The resolved engine parameters as the report and the chunk directory's
// manifest write them: keys from the option table (options.h), the name in
// snake case with its unit ("distance_to_plane_mm", "feature_angle_deg").
// Internal to pipeline: nlohmann_json stays out of public headers.
#pragma once

#include <nlohmann/json.hpp>

#include "pare/engine/decimate.h"

namespace pare::pipeline {

nlohmann::ordered_json parameters_to_json(const engine::Parameters& p);
// Throws nlohmann::json::exception on a missing key or a wrong type.
engine::Parameters parameters_from_json(const nlohmann::json& j);

}  // namespace pare::pipeline
