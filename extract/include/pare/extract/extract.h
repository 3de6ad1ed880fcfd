// Isosurface extraction from a scalar volume: Marching Cubes with shared
// vertices, streamed slab by slab to a sink (Lorensen & Cline, "Marching Cubes:
// A High Resolution 3D Surface Construction Algorithm", SIGGRAPH 1987; face
// ambiguities by the asymptotic decider of Nielson & Hamann, "The Asymptotic
// Decider", Visualization 1991).
//
// Contract:
// - Inside is value >= iso (a voxel equal to the isovalue is inside). The
//   surface separates inside from outside and is oriented outward: its normals
//   point toward lower values, i.e. triangles are counter-clockwise seen from the
//   outside of a region of values above iso. A mirroring affine (negative
//   determinant) has its winding flipped so this stays true in world space.
// - Everything beyond the volume's edge reads as outside, so every surface is
//   closed: watertight and edge- and vertex-manifold (each edge has exactly two
//   triangles, each vertex one fan), also where voxels equal iso exactly.
// - One vertex per grid edge that the surface crosses, shared by the cells
//   around it; vertex positions are interpolated linearly along the edge and
//   kept at least 1/1024 of the edge from either voxel, so no two vertices
//   coincide and no triangle collapses to a point. Positions are world mm
//   through Volume::affine, rounded to float.
// - Vertex ids are dense, ascending in the order the sink receives them, and in
//   slice order along k; triangles only refer to vertices already delivered. The
//   output (ids, order, bytes) is the same for any thread count and slab size.
// - Memory: besides the volume, a few slices of values and edge ids per slab in
//   flight (with smoothing, 2 * ceil(3 sigma / spacing) + 2 more slices), and the
//   triangles of the slabs in flight. extract_surface never holds the surface.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "pare/core/mesh.h"
#include "pare/core/progress.h"
#include "pare/core/status.h"
#include "pare/core/volume.h"

namespace pare::extract {

struct ExtractOptions {
  double iso = 0.0;            // in the volume's scaled units (Volume::slope/intercept applied)
  std::string iso_name;        // when set, a named CT value (iso_names.h) that replaces `iso`;
                               // refused (InvalidArgument) unless the volume is in HU
  double smooth_sigma_mm = 0;  // Gaussian pre-smoothing std-dev in mm (sigma / voxel step along each axis); 0 = none.
                               // Separable, truncated at 3 sigma; voxels beyond the edge count as the
                               // outside value, so smoothing never opens the surface. 3 sigma may
                               // span at most 64 voxels.
  bool largest_component = false;  // extract_mesh only: keep the component with the most triangles
  int threads = 1;                 // slabs in parallel: 0 = all cores, 1 = serial; output does not change
  std::uint32_t slab_slices = 32;  // cell layers per slab (>= 1); output does not change
};

// Receives the surface as it is made, slab by slab in k order, from one thread at a time.
class SurfaceSink {
 public:
  virtual ~SurfaceSink() = default;
  // Vertices first, first + 1, ...: xyz in mm, 3 floats each. `first` is the
  // number of vertices delivered before.
  virtual Status add_vertices(VertexIndex first, std::span<const float> xyz) = 0;
  // Triangles as vertex-id triples, outward-oriented; every id is below the
  // number of vertices delivered so far.
  virtual Status add_triangles(std::span<const VertexIndex> abc) = 0;
  // After each slab: no later triangle refers to a vertex below `first_live`,
  // so a streaming consumer may finish everything older. Default: nothing.
  virtual Status slab_done(VertexIndex first_live) {
    (void)first_live;
    return Status::ok();
  }
};

struct ExtractStats {
  std::uint64_t vertices = 0, triangles = 0;  // what the sink received (or the mesh holds)
  std::uint64_t components = 0;               // extract_mesh with largest_component: before keeping one
  std::uint64_t dropped_triangles = 0;        // removed by largest_component
  std::uint32_t slabs = 0;
  double iso = 0;                                     // the isovalue used (iso_name resolved)
  int threads = 1;
  double seconds_smooth_and_extract = 0, seconds_components = 0;
};

// Streams the isosurface of `volume` into `sink`. InvalidArgument for a
// non-finite iso or sigma, a kernel over 64 voxels, an empty volume or one
// with a dimension above 2^24, a degenerate affine, or more than 2^32 - 1 vertices;
// Cancelled when `cancel` fires (polled between slabs); a sink's error stops
// the extraction and is returned. Progress stage "extract".
Result<ExtractStats> extract_surface(const Volume& volume, const ExtractOptions& options, SurfaceSink& sink,
                                     const ProgressFn& progress = {}, const CancelToken* cancel = nullptr);

// The same into a Mesh, then largest_component if asked.
Result<Mesh> extract_mesh(const Volume& volume, const ExtractOptions& options, ExtractStats* stats = nullptr,
                          const ProgressFn& progress = {}, const CancelToken* cancel = nullptr);

// Keeps the connected component (through shared vertices) with the most
// triangles, the first in vertex order on ties, and drops unreferenced vertices
// (attributes follow). Returns the number of components there were.
std::uint64_t keep_largest_component(Mesh& mesh);

}  // namespace pare::extract
