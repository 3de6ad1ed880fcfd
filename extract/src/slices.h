// Float slices of a volume on the padded extraction grid, optionally Gaussian
// smoothed, produced one k at a time in increasing order. Each slab owns its
// own SliceSource, so slabs can run in parallel and still compute the same
// floats (a slab recomputes the smoothing halo it needs from the voxels).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "pare/core/volume.h"

namespace pare::extract::detail {

// The padded grid: `pad` layers of outside voxels around the volume on every
// side, so every isosurface closes inside the grid.
struct Grid {
  std::int64_t nx = 0, ny = 0, nz = 0;  // padded sizes
  std::int64_t pad = 1;
  float outside = 0;  // the value everything beyond the volume reads as (below iso)
  std::size_t slice_size() const { return std::size_t(nx) * std::size_t(ny); }
};

class SliceSource {
 public:
  // sigma_vox[a]: the Gaussian's std-dev in voxels along axis a (0 = none on all axes).
  SliceSource(const Volume& volume, const Grid& grid, const double sigma_vox[3]);

  // Fills `out` (grid.slice_size() floats) with padded slice k, 0 <= k < grid.nz.
  // Successive calls must not go backwards by more than one slice.
  void slice(std::int64_t k, float* out);

  static std::int64_t kernel_radius(double sigma_vox);

 private:
  void raw_slice(std::int64_t k, float* out) const;  // unsmoothed, padded
  void smooth_xy(std::int64_t k, float* out);        // raw slice k smoothed along x and y
  const float* xy_slice(std::int64_t k);             // cached smooth_xy

  const Volume& volume_;
  Grid grid_;
  bool smooth_ = false;
  std::int64_t radius_[3] = {0, 0, 0};
  std::vector<float> kernel_[3];  // 2 r + 1 normalised weights per axis
  std::vector<float> ring_;       // (2 rz + 1) cached xy-smoothed slices
  std::vector<std::int64_t> ring_k_;
  std::vector<float> tmp_;
};

}  // namespace pare::extract::detail
