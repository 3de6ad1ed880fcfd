// OVERALL QUALITY LEVEL (Keeve et al. 3.7): one knob that sets the six
// parameters to reasonable values. Distances scale with the mesh's size
// (a fraction of the bounding-box diagonal), as in Schroeder's implementation,
// so a level means the same on a skull in millimetres and on a unit sphere.
#include <algorithm>

#include "pare/engine/decimate.h"

namespace pare::engine {

namespace {
struct Preset {
  double distance;       // fraction of the diagonal, for both distance criteria
  double feature_angle;  // degrees
  double aspect_ratio;
  double normal_variation;  // degrees
  int iterations;
};

// note: Marching Cubes surfaces carry 20-40 degree steps between neighbouring
// triangles everywhere (the voxel staircase), so feature and normal angles
// below that would lock the whole surface; the finer levels still guard
// real creases and bumps. The aspect ratios are looser than a clean CAD mesh
// would need: on MRI skin at ratio 25 a third of the vertices still standing
// at 8:1 had no split left within the ratio, and the default level must reach
// 8.5:1 on such a surface (measured on the Colin27 scalp, 1.07M triangles).
constexpr Preset kPresets[5] = {
    {0.0040, 80.0, 60.0, 75.0, 20},  // 1: coarsest, for previews
    {0.0020, 70.0, 50.0, 65.0, 15},  // 2
    {0.0010, 60.0, 40.0, 60.0, 10},  // 3: default
    {0.0005, 50.0, 30.0, 45.0, 8},   // 4
    {0.0002, 40.0, 20.0, 30.0, 6},   // 5: finest
};
}  // namespace

Parameters quality_preset(int level, double diagonal) {
  const Preset& q = kPresets[std::clamp(level, 1, 5) - 1];
  Parameters p;
  p.distance_to_plane = q.distance * diagonal;
  p.distance_to_edge = q.distance * diagonal;
  p.feature_angle = q.feature_angle;
  p.aspect_ratio = q.aspect_ratio;
  p.normal_variation = q.normal_variation;
  p.iterations = q.iterations;
  return p;
}

}  // namespace pare::engine

namespace pare::engine {

Parameters resolve(const ParameterSpec& s, double diagonal, std::uint64_t input_triangles) {
  Parameters p = quality_preset(s.quality, diagonal);
  const double unit = s.relative ? diagonal : 1.0;
  if (s.distance_to_plane >= 0) p.distance_to_plane = s.distance_to_plane * unit;
  if (s.distance_to_edge >= 0) p.distance_to_edge = s.distance_to_edge * unit;
  if (s.feature_angle >= 0) p.feature_angle = s.feature_angle;
  if (s.aspect_ratio > 0) p.aspect_ratio = s.aspect_ratio;
  if (s.normal_variation >= 0) p.normal_variation = s.normal_variation;
  if (s.iterations > 0) p.iterations = s.iterations;
  p.normal_criterion = s.normal_criterion;
  p.flip_edges = s.flip_edges;

  std::uint64_t target = s.target_triangles;
  if (s.ratio > 0) {
    const auto by_ratio = std::uint64_t(double(input_triangles) / s.ratio);
    target = target ? std::min(target, by_ratio) : by_ratio;
  }
  if (target) {
    p.target_triangles = std::max<std::uint64_t>(target, 1);
    if (s.initial_error > 0) p.initial_error = s.initial_error * unit;
    if (s.error_increment > 0) p.error_increment = s.error_increment * unit;
    if (s.max_error > 0)
      p.max_error = s.max_error * unit;
    else if (s.distance_to_plane >= 0)
      p.max_error = p.distance_to_plane;
  }
  return p;
}

}  // namespace pare::engine
