// Vertex decimation after Schroeder, Zarge & Lorensen (1992) with the normal
// variation criterion of Keeve et al. ("Adaptive Surface Data Compression",
// section 3). The engine is pure: caller-owned buffers in, a result out; no
// files, threads, logging or globals, so many chunks can run at once.
//
// Units: distances in mesh units (millimetres for CT/MRI), angles in degrees.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/core/progress.h"

namespace pare::engine {

// Section 3.3: the five classes a vertex can fall in.
enum class VertexClass : std::uint8_t { Simple = 0, Complex, Boundary, InteriorEdge, Corner };
inline constexpr int kVertexClassCount = 5;
const char* vertex_class_name(VertexClass c);

// The grid a quantized output puts the positions on (Draco's explicit
// quantization: q = floor((x - origin) * inverse_step + 0.5), in float).
struct OutputGrid {
  float origin[3] = {0, 0, 0};
  float inverse_step = 0;  // 0: the output is not quantized
};

struct Parameters {
  // The paper's six (section 3.7).
  double distance_to_plane = 0.1;  // mm; SIMPLE vertices farther from their average plane stay
  double distance_to_edge = 0.1;   // mm; INTERIOR_EDGE/BOUNDARY vertices farther from their edge line stay
  double feature_angle = 60.0;     // degrees; a dihedral angle above it makes a feature edge
  double aspect_ratio = 25.0;      // a split is rejected when split length / min distance exceeds it
  double normal_variation = 60.0;  // degrees; keep a vertex whose normal deviates more from a neighbour's
                                   // (target mode: a fan fill turning past half of it costs more)
  int iterations = 10;             // sweeps over all vertices (fixed-threshold mode)
  bool normal_criterion = true;    // Keeve's extra test; off gives Schroeder's original algorithm

  // Target mode: when target_triangles > 0 the cheapest vertex goes first
  // until the triangle count is at or below the target. A vertex's cost is
  // the level (mm) at which it may go: its measured error (the root of the
  // summed squared distances of the original vertices attached to its patch
  // to the new triangles, so at least the largest of them), raised by the
  // normal test's weight, or the level at which a relaxed angle admits it.
  // Past distance_to_plane, the feature angle and the aspect ratio grow in
  // proportion to the level. The level is raised in steps,
  // from initial_error by error_increment up to max_error, only so that
  // several chunks can share it (Stepper); removals within and across steps
  // are in cost order.
  std::uint64_t target_triangles = 0;
  double initial_error = 0.0;    // mm; 0 = derived: 0.0005 x bounding-box diagonal
  double error_increment = 0.0;  // mm; 0 = derived: 0.0005 x bounding-box diagonal
  double max_error = 0.0;        // mm; 0 = derived: the bounding-box diagonal
  // Fixed-threshold sweeps allowed at each level (a sweep that removes
  // nothing moves on at once); target mode does not sweep.
  int sweeps_per_level = 2;

  // Fixed-threshold mode: accumulate each removal's error on its neighbours,
  // so the thresholds bound the error against the original surface rather
  // than against the last sweep. Target mode measures the error instead.
  bool accumulate_error = true;

  // Target mode, after each level and at the end: swap the diagonal of two
  // triangles wherever the other one lies nearer the removed vertices
  // attached to them (Hoppe et al.'s edge swap, on Klein's points), unless
  // the swap sharpens their crease past 3/4 of normal_variation (with the
  // normal criterion on), or takes a point or either diagonal's midpoint
  // farther from the other pair than the largest removal cost. No vertex
  // moves, none is added, and the topology stays as it is.
  bool flip_edges = true;

  // When the output will be quantized: a fill may not add triangles that
  // lose their area on the grid (two corners on one grid point, or three in
  // a line). Where the fan already has some, the fill must have fewer, so a
  // crowd of vertices on one grid point still thins out; otherwise the fill
  // is refused as a fold is. The paper's triangles are exact, a Draco file's
  // are not.
  OutputGrid output_grid;
};

// OVERALL QUALITY LEVEL (section 3.7): 1 (coarsest) .. 5 (finest). Distances
// are given as fractions of the bounding-box diagonal and scaled by `diagonal`.
// The table is documented in README.md and printed by `pare decimate --help`.
Parameters quality_preset(int level, double diagonal);

// What a user asks for: a quality level, any of the six parameters set
// explicitly, and optionally a target. Unset values come from the level.
struct ParameterSpec {
  int quality = 3;
  // Negative means "not set".
  double distance_to_plane = -1, distance_to_edge = -1;  // mm, or fractions of the diagonal when relative
  double feature_angle = -1, aspect_ratio = -1, normal_variation = -1;
  int iterations = -1;
  bool relative = false;
  bool normal_criterion = true;
  bool flip_edges = true;                                           // target mode's edge swaps (Parameters::flip_edges)
  double ratio = 0;                                                 // input/output triangles; 0 = no ratio target
  std::uint64_t target_triangles = 0;                               // 0 = no count target
  double initial_error = -1, error_increment = -1, max_error = -1;  // mm (or relative)
};

// Resolves a spec against the whole input's diagonal and triangle count.
// With a ratio or count target, the distance thresholds become the target
// mode's schedule; an explicit distance_to_plane then caps max_error.
Parameters resolve(const ParameterSpec& spec, double diagonal, std::uint64_t input_triangles);

struct SweepStats {
  double threshold = 0;  // the distance threshold of this sweep
  std::uint64_t removed = 0;
  std::uint64_t triangles_after = 0;
};

struct Stats {
  std::array<std::uint64_t, kVertexClassCount> initial_classes{};  // before the first sweep
  std::uint64_t rejected_normal = 0;                               // kept by the normal variation test
  std::uint64_t rejected_distance = 0;                             // kept by distance to plane/edge
  std::uint64_t rejected_triangulation = 0;                        // no split met the aspect ratio, or it would fold
  std::uint64_t rejected_topology = 0;                             // would create an existing edge or triangle
  std::uint64_t flips = 0;                                         // edges swapped after the removals (flip_edges)
  // Why the surviving vertices survived, by their last verdict: what to relax
  // when a target is not met.
  struct Kept {
    std::uint64_t locked = 0;          // the caller's lock (or a ring too large to edit)
    std::uint64_t classification = 0;  // COMPLEX or CORNER
    std::uint64_t normal = 0;
    std::uint64_t distance = 0;
    std::uint64_t triangulation = 0;
    std::uint64_t topology = 0;
  } kept;
  std::vector<SweepStats> sweeps;
  double seconds_build = 0, seconds_classify = 0, seconds_decimate = 0, seconds_flip = 0, seconds_compact = 0;
  bool target_met = true;      // false when max_error stopped target mode first
  double final_threshold = 0;  // target mode: the highest level a removal reached
  // Fixed-threshold mode: the largest error bound held by a vertex at the
  // end. Target mode: the largest cost of a removal, which bounds the
  // distance of every input vertex to the output (plus any carried error).
  double max_accumulated_error = 0;
  std::size_t peak_engine_bytes = 0;  // the engine's own arrays at their largest
};

struct Output {
  std::vector<float> positions;  // surviving vertices, in input order
  std::vector<VertexIndex> triangles;
  // For each input vertex, its index in the output or kInvalidVertex if removed
  // (unreferenced input vertices are dropped too). Used to carry attributes.
  std::vector<VertexIndex> vertex_map;
  // Per input vertex: the error bound it carries at the end (mm), including
  // Input::carried_error. A later pass over the output passes it back in.
  std::vector<float> error;
  // Target mode with Input::report_attached: per input vertex that is not in
  // the output (removed here, or attached on input), the output triangle it
  // lies nearest to; kInvalidVertex for the others. A later pass given these
  // (Input::attached_to) measures its error against the original surface
  // exactly, as one pass would.
  std::vector<std::uint32_t> attached_to;
  Stats stats;
};

struct Input {
  std::span<const float> positions;        // 3 per vertex
  std::span<const VertexIndex> triangles;  // 3 per triangle
  // Optional, one byte per vertex: non-zero means the vertex is locked, i.e.
  // never removed and never moved (chunk boundaries rely on this).
  std::span<const std::uint8_t> locked;
  // The locked vertices are a chunk seam: the chunk on the other side holds
  // them too and may join them as well, so no new edge between two locked
  // vertices is made here (it could end up in the stitched mesh twice).
  bool locks_are_seams = false;
  // Optional: the diagonal the derived target-mode errors scale with. Chunks of
  // one mesh pass the whole mesh's diagonal so one tolerance holds everywhere.
  double reference_diagonal = 0;
  // Optional, one per vertex (mm): error already carried from an earlier pass
  // (a chunk seam pass), so the thresholds keep bounding the distance to the
  // original surface.
  std::span<const float> carried_error;
  // Optional, one per vertex, target mode: for a vertex no triangle uses, the
  // input triangle it was attached to by an earlier pass (an original vertex
  // that pass removed); kInvalidVertex or ignored otherwise. Each removal's
  // error then counts these points too (Klein et al.), so no carried bound
  // is needed for them.
  std::span<const std::uint32_t> attached_to;
  // Target mode: fill Output::attached_to.
  bool report_attached = false;
};

// Decimates. Triangles are returned in a deterministic order: new triangles
// take the slots of the ones they replace, and slots are emitted in order. Throws nothing on
// valid indices; indices out of range are the caller's bug (asserted in debug).
Output decimate(const Input& input, const Parameters& params, const ProgressFn& progress = {},
                const CancelToken* cancel = nullptr);

// Target mode's threshold schedule (mm): from `initial` by `step` up to `max`;
// the derived defaults scale with `diagonal` (see Parameters).
struct Schedule {
  double initial = 0, step = 0, max = 0;
};
Schedule target_schedule(const Parameters& params, double diagonal);

// Target mode one threshold level at a time, for a caller that runs several
// meshes (the chunks of one mesh) on one shared schedule, so that no chunk
// climbs to errors its neighbours never reach. decimate() is the same engine
// driving its own schedule. `params.target_triangles` must be non-zero; the
// caller decides when to stop. The input's buffers must outlive the Stepper.
class Stepper {
 public:
  // Builds the rings and classifies every vertex against `initial_level`.
  Stepper(const Input& input, const Parameters& params, double initial_level);
  ~Stepper();
  Stepper(Stepper&&) noexcept;
  Stepper& operator=(Stepper&&) noexcept;

  std::uint64_t live_triangles() const;
  // Told the triangles left, every few thousand vertices tried.
  using LiveFn = std::function<void(std::uint64_t live_triangles)>;
  // Removes, cheapest first, every vertex whose cost is at most `level`,
  // stopping as soon as no more than `stop_at` triangles are left. Returns
  // triangles removed.
  std::uint64_t run_level(double level, std::uint64_t stop_at, const CancelToken* cancel = nullptr,
                          const LiveFn& live = {});
  // The smallest level at which some vertex could still go: 0 when a vertex
  // awaits a fresh verdict, infinity when every vertex stays for good.
  double next_level() const;
  Output finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The class of every vertex of the input under `params` (section 3.3), without
// decimating. Unreferenced vertices report COMPLEX.
std::vector<VertexClass> classify_vertices(const Input& input, const Parameters& params);

// Applies `vertex_map` from Output to a mesh's attributes and replaces its
// geometry with the output: the usual last step after decimate().
void apply_output(Mesh& mesh, Output&& out);

}  // namespace pare::engine
