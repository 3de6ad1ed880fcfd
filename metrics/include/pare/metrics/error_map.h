// Where a decimation's error lies: each vertex of a mesh coloured by its
// distance to another surface (`pare compare A B --error-map out.ply`, and the
// daemon's viewer, which draws the same colours).
//
// Definitions:
// - distance of vertex v of `mesh` = the exact distance (closest point on a
//   triangle, in double, through a BVH) from v to the surface of `reference`,
//   in mesh units (mm). A vertex no triangle uses gets 0.
// - The error map's value at vertex v of `mesh` is the larger of v's own
//   distance to `reference` and the largest distance of any `reference` vertex
//   whose closest point on `mesh` lies on a triangle of v (ties: the smaller
//   triangle index). Both sides count because a decimation that only deletes
//   vertices (pare's) keeps every vertex of the result on the input, exactly:
//   its error is where the deleted vertices were, and the second term puts it
//   on the result's vertices around them. A mesh whose vertices moved (another
//   tool's, a smoothing) shows the first term too.
// - The ramp runs from 0 (blue) through green and yellow to `scale_mm` (red);
//   farther vertices are red too. scale_mm <= 0 means the largest value.
// - The same meshes give the same values and colours for any thread count
//   (each query is independent; the gathering is a maximum, done in order).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/core/status.h"

namespace pare::metrics {

// Distances of every vertex of `mesh` to `reference`, mm. InvalidArgument when
// `reference` has no triangles, InvalidInput when an index is out of range or
// a coordinate is not finite (in either mesh).
Result<std::vector<float>> vertex_distances(const Mesh& mesh, const Mesh& reference);

// The ramp's colour (sRGB, 0..255) for a distance on a scale.
std::array<std::uint8_t, 3> error_colour(double distance_mm, double scale_mm);

struct ErrorMap {
  Mesh mesh;            // the input mesh with "distance" (float, mm) and a colour per vertex
  double max_mm = 0;    // the largest distance
  double mean_mm = 0;   // over the vertices triangles use
  double scale_mm = 0;  // what red stands for
};

// The error map's value of every vertex of `mesh` (see above), mm. Errors as
// vertex_distances, and InvalidArgument when `mesh` has no triangles.
Result<std::vector<float>> vertex_errors(const Mesh& mesh, const Mesh& reference);

// `mesh` with a Generic float attribute "distance" (PLY: property float
// distance) holding vertex_errors, and its Color attribute (PLY
// red/green/blue, glTF COLOR_0) replaced by the ramp.
Result<ErrorMap> error_map(const Mesh& mesh, const Mesh& reference, double scale_mm = 0);

}  // namespace pare::metrics
