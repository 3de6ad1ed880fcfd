// Surface comparison of two meshes (`pare compare A B`): Hausdorff, mean and
// RMS surface distance in both directions, normal deviation, and the topology
// of both side by side.
//
// Definitions:
// - Direction a_to_b: distances from sample points on A to the surface of B
//   (exact closest point on B's triangles, in double, through a BVH).
// - Samples on a surface: `area samples` spread over the triangles in
//   proportion to their area (deterministic stratified allocation by cumulative
//   area, positions uniform in each triangle from a counter-based generator
//   seeded with `seed`), plus every vertex referenced by a triangle.
//   Default: 2 area samples per triangle (at least 100,000), so a 1M-triangle
//   mesh gets ~2M area samples + ~0.5M vertices.
// - hausdorff = max, mean_distance = mean, rms_distance = sqrt(mean of squares)
//   over all samples of a direction. symmetric: the larger of the two
//   directions for Hausdorff, the average of the two for mean and RMS.
// - Percentages are of the bounding-box diagonal of A and B together (the box
//   of both meshes' referenced vertices), so swapping A and B changes no
//   symmetric value, and a stray unreferenced vertex does not inflate it.
// - Normal deviation: for each area sample on A (not vertex samples: a vertex
//   has no single face), the angle between the face normal of A's triangle and
//   the face normal of B's closest triangle (ties between triangles at an equal
//   distance, as on a shared edge, go to the smaller triangle index). Samples
//   where either triangle has zero area are left out. Face normals only (no
//   interpolated vertex normals); the orientation counts, so a flipped triangle
//   deviates by 180 degrees. p95 is the nearest-rank 95th percentile. symmetric:
//   the average of the two directions for the mean, the larger for the p95.
// - Results are identical for any thread count: per-block partial sums are
//   combined in block order and the percentile comes from a sorted array.
//
// Cost: about 0.4 to 0.8 microseconds of one core per sample when the
// surfaces are close (a decimation against its input), more when they are far
// apart relative to their triangle size; a 10M-triangle mesh against a
// 1.2M-triangle one is ~30M samples and ~20 CPU seconds. Memory at the peak:
// about 110 bytes a triangle of the two meshes together, besides the meshes.
//
// Use from a pipeline (e.g. `pare decimate --measure`):
//   metrics::CompareOptions o;              // defaults as `pare compare`
//   o.name_a = "input"; o.name_b = "output";  // for error messages
//   auto r = metrics::compare_meshes(input, output, o);
//   if (!r) return r.status();
//   std::string json = metrics::compare_to_json(r.value());  // what `pare compare --json` prints
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/core/status.h"
#include "pare/metrics/topology.h"

namespace pare::metrics {

struct CompareOptions {
  // Area samples per surface: total_samples if non-zero, else
  // max(min_samples, samples_per_triangle * triangle count).
  double samples_per_triangle = 2.0;
  std::uint64_t total_samples = 0;
  std::uint64_t min_samples = 100000;
  bool include_vertices = true;  // also sample every referenced vertex
  std::uint64_t seed = 0x5EED;
  bool topology = true;  // fill CompareResult::a and ::b
  int threads = 0;       // 0: the current oneTBB arena; results do not depend on it
  // What error messages call the two meshes (e.g. their file names).
  std::string name_a = "mesh A";
  std::string name_b = "mesh B";
};

struct Symmetric {
  double a_to_b = 0;
  double b_to_a = 0;
  double symmetric = 0;
};

struct CompareResult {
  Symmetric hausdorff;
  Symmetric mean_distance;
  Symmetric rms_distance;
  // The same three as a percentage of `diagonal`.
  Symmetric hausdorff_percent;
  Symmetric mean_distance_percent;
  Symmetric rms_distance_percent;
  double diagonal = 0;  // bounding-box diagonal of A and B together

  Symmetric normal_deviation_mean_deg;
  Symmetric normal_deviation_p95_deg;

  // Distance samples (area + vertex) and normal samples per direction.
  std::uint64_t samples_a_to_b = 0;
  std::uint64_t samples_b_to_a = 0;
  std::uint64_t normal_samples_a_to_b = 0;
  std::uint64_t normal_samples_b_to_a = 0;

  TopologyStats a;
  TopologyStats b;
};

// Fails with InvalidArgument when a mesh has no triangles or an option is out of
// range, InvalidInput when an index is out of range or a coordinate is not finite
// (messages start with name_a or name_b). Reentrant; the meshes are only read.
Result<CompareResult> compare_meshes(const Mesh& a, const Mesh& b, const CompareOptions& options = {});

// The sample points compare_meshes uses on `mesh` for the same options, in its
// order: area samples (xyz, triangle by triangle), then the vertices. For tests
// and tools; compare_meshes itself never stores them. `triangle_of` (optional)
// receives each area sample's triangle.
std::vector<double> sample_surface(const Mesh& mesh, const CompareOptions& options,
                                   std::vector<std::uint32_t>* triangle_of = nullptr);

// JSON object: hausdorff, mean_distance, rms_distance (each {"a_to_b", "b_to_a",
// "symmetric"}), the same under "percent_of_diagonal", "diagonal",
// normal_deviation_mean_deg, normal_deviation_p95_deg (same three keys),
// "samples", and "a" / "b" topology objects.
std::string compare_to_json(const CompareResult& result);
// The same, first naming the two files the numbers are about: "files": {"a": .., "b": ..}.
std::string compare_to_json(const CompareResult& result, std::string_view file_a, std::string_view file_b);

// A human-readable multi-line table of the same numbers.
std::string compare_to_text(const CompareResult& result);

// A topology summary as a JSON object (the keys of compare_to_json's "a").
std::string topology_to_json(const TopologyStats& stats);

}  // namespace pare::metrics
