// A scalar volume on a regular grid (CT, MRI): the vocabulary between the
// volume readers (io) and the isosurface extractor (extract). No third-party types.
//
// Contract:
// - dims: voxels along the file's axes i, j, k; i varies fastest in `data`.
// - data: voxel_count() values of `type`, host endianness, tightly packed.
// - value = raw * slope + intercept (NIfTI scl_slope/scl_inter; 1 and 0 when the
//   file has none). Isovalues are given in these scaled units.
// - affine: voxel index -> world position in millimetres, a row-major 3x4 matrix:
//   world = affine * (i, j, k, 1). World axes are RAS+ (x right, y anterior,
//   z superior), as NIfTI's; NRRD files in LPS are converted on read.
//   Its columns carry the spacing and orientation; a negative determinant
//   means the voxel axes are mirrored relative to world.
// - spacing: the lengths of the affine's first three columns (mm per voxel step),
//   kept for reporting and for sizing kernels given in mm.
// - modality, hounsfield: what the values measure, when the file says so (DICOM
//   Modality, e.g. "CT", "MR"); NIfTI and NRRD do not record it: empty, false.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "pare/core/mesh.h"

namespace pare {

struct Volume {
  std::array<std::uint64_t, 3> dims{0, 0, 0};
  std::array<double, 3> spacing{1, 1, 1};
  std::array<double, 12> affine{1, 0, 0, 0,  //
                                0, 1, 0, 0,  //
                                0, 0, 1, 0};
  ScalarType type = ScalarType::Float32;
  double slope = 1.0, intercept = 0.0;
  std::vector<std::byte> data;
  std::string modality;
  bool hounsfield = false;  // scaled values are Hounsfield units (CT)

  std::uint64_t voxel_count() const { return dims[0] * dims[1] * dims[2]; }
  std::size_t voxel_bytes() const { return scalar_size(type); }

  // The scaled value of voxel (i, j, k); no bounds check (callers iterate dims).
  double value(std::uint64_t i, std::uint64_t j, std::uint64_t k) const {
    return raw(((k * dims[1]) + j) * dims[0] + i) * slope + intercept;
  }

  // The unscaled value at linear index `n`.
  double raw(std::uint64_t n) const {
    const std::byte* p = data.data() + n * scalar_size(type);
    switch (type) {
      case ScalarType::Int8: return double(load<std::int8_t>(p));
      case ScalarType::UInt8: return double(load<std::uint8_t>(p));
      case ScalarType::Int16: return double(load<std::int16_t>(p));
      case ScalarType::UInt16: return double(load<std::uint16_t>(p));
      case ScalarType::Int32: return double(load<std::int32_t>(p));
      case ScalarType::UInt32: return double(load<std::uint32_t>(p));
      case ScalarType::Float32: return double(load<float>(p));
      case ScalarType::Float64: return load<double>(p);
    }
    return 0.0;
  }

  // world = affine * (i, j, k, 1), in mm; fractional indices allowed.
  std::array<double, 3> to_world(double i, double j, double k) const {
    const auto& a = affine;
    return {a[0] * i + a[1] * j + a[2] * k + a[3],  //
            a[4] * i + a[5] * j + a[6] * k + a[7],  //
            a[8] * i + a[9] * j + a[10] * k + a[11]};
  }

  // Determinant of the affine's 3x3 part: negative when the grid is mirrored.
  double determinant() const {
    const auto& a = affine;
    return a[0] * (a[5] * a[10] - a[6] * a[9]) - a[1] * (a[4] * a[10] - a[6] * a[8]) +
           a[2] * (a[4] * a[9] - a[5] * a[8]);
  }

  // Recomputes `spacing` from the affine's columns.
  void update_spacing() {
    for (int c = 0; c < 3; ++c)
      spacing[c] = std::sqrt(affine[c] * affine[c] + affine[4 + c] * affine[4 + c] + affine[8 + c] * affine[8 + c]);
  }

 private:
  template <typename T>
  static T load(const std::byte* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
  }
};

}  // namespace pare
