#include "slices.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace pare::extract::detail {
namespace {

template <typename T>
void convert_row(const std::byte* src, std::int64_t n, double slope, double intercept, float* out) {
  for (std::int64_t i = 0; i < n; ++i) {
    T v;
    std::memcpy(&v, src + std::size_t(i) * sizeof(T), sizeof(T));
    out[i] = float(double(v) * slope + intercept);
  }
}

}  // namespace

std::int64_t SliceSource::kernel_radius(double sigma_vox) {
  // note: 3 sigma leaves 0.3% of the weight out, below what a float surface shows.
  return sigma_vox > 0 ? std::max<std::int64_t>(1, std::int64_t(std::ceil(3.0 * sigma_vox - 1e-9))) : 0;
}

SliceSource::SliceSource(const Volume& volume, const Grid& grid, const double sigma_vox[3])
    : volume_(volume), grid_(grid) {
  for (int a = 0; a < 3; ++a) {
    radius_[a] = kernel_radius(sigma_vox[a]);
    if (radius_[a] == 0) continue;
    smooth_ = true;
    auto& k = kernel_[a];
    k.resize(std::size_t(2 * radius_[a] + 1));
    double sum = 0;
    for (std::int64_t d = -radius_[a]; d <= radius_[a]; ++d)
      sum += std::exp(-0.5 * double(d * d) / (sigma_vox[a] * sigma_vox[a]));
    for (std::int64_t d = -radius_[a]; d <= radius_[a]; ++d)
      k[std::size_t(d + radius_[a])] = float(std::exp(-0.5 * double(d * d) / (sigma_vox[a] * sigma_vox[a])) / sum);
  }
  if (smooth_) {
    // An axis without smoothing gets the identity kernel, so all three passes run alike.
    for (int a = 0; a < 3; ++a)
      if (kernel_[a].empty()) kernel_[a] = {1.0f};
    const std::size_t slots = std::size_t(2 * radius_[2] + 1);
    ring_.resize(slots * grid_.slice_size());
    ring_k_.assign(slots, std::int64_t(-1) << 40);
    tmp_.resize(grid_.slice_size());
  }
}

void SliceSource::raw_slice(std::int64_t k, float* out) const {
  const std::int64_t p = grid_.pad;
  std::fill(out, out + grid_.slice_size(), grid_.outside);
  const std::int64_t vk = k - p;
  if (vk < 0 || vk >= std::int64_t(volume_.dims[2])) return;
  const auto nx = std::int64_t(volume_.dims[0]), ny = std::int64_t(volume_.dims[1]);
  const std::size_t es = volume_.voxel_bytes();
  for (std::int64_t j = 0; j < ny; ++j) {
    const std::byte* src = volume_.data.data() + std::size_t((vk * ny + j) * nx) * es;
    float* dst = out + std::size_t((j + p) * grid_.nx + p);
    const double s = volume_.slope, c = volume_.intercept;
    switch (volume_.type) {
      case ScalarType::Int8: convert_row<std::int8_t>(src, nx, s, c, dst); break;
      case ScalarType::UInt8: convert_row<std::uint8_t>(src, nx, s, c, dst); break;
      case ScalarType::Int16: convert_row<std::int16_t>(src, nx, s, c, dst); break;
      case ScalarType::UInt16: convert_row<std::uint16_t>(src, nx, s, c, dst); break;
      case ScalarType::Int32: convert_row<std::int32_t>(src, nx, s, c, dst); break;
      case ScalarType::UInt32: convert_row<std::uint32_t>(src, nx, s, c, dst); break;
      case ScalarType::Float32: convert_row<float>(src, nx, s, c, dst); break;
      case ScalarType::Float64: convert_row<double>(src, nx, s, c, dst); break;
    }
    // note: a NaN or infinite voxel (float scans have them) reads as outside, not as a hole.
    if (volume_.type == ScalarType::Float32 || volume_.type == ScalarType::Float64 || !std::isfinite(s) ||
        !std::isfinite(c))
      for (std::int64_t i = 0; i < nx; ++i)
        if (!std::isfinite(dst[i])) dst[i] = grid_.outside;
  }
}

void SliceSource::smooth_xy(std::int64_t k, float* out) {
  raw_slice(k, tmp_.data());
  const std::int64_t nx = grid_.nx, ny = grid_.ny, rx = radius_[0], ry = radius_[1];
  const float* wx = kernel_[0].data();
  const float* wy = kernel_[1].data();
  const float o = grid_.outside;
  // x pass: tmp -> out
  for (std::int64_t j = 0; j < ny; ++j) {
    const float* row = tmp_.data() + j * nx;
    float* dst = out + j * nx;
    for (std::int64_t i = 0; i < nx; ++i) {
      float acc = 0;
      for (std::int64_t d = -rx; d <= rx; ++d) {
        const std::int64_t x = i + d;
        acc += wx[d + rx] * (x >= 0 && x < nx ? row[x] : o);
      }
      dst[i] = acc;
    }
  }
  // y pass: out -> tmp -> out
  for (std::int64_t j = 0; j < ny; ++j) {
    float* dst = tmp_.data() + j * nx;
    std::fill(dst, dst + nx, 0.0f);
    for (std::int64_t d = -ry; d <= ry; ++d) {
      const std::int64_t y = j + d;
      const float w = wy[d + ry];
      if (y >= 0 && y < ny) {
        const float* src = out + y * nx;
        for (std::int64_t i = 0; i < nx; ++i) dst[i] += w * src[i];
      } else {
        for (std::int64_t i = 0; i < nx; ++i) dst[i] += w * o;
      }
    }
  }
  std::copy(tmp_.begin(), tmp_.end(), out);
}

const float* SliceSource::xy_slice(std::int64_t k) {
  const auto slots = std::int64_t(ring_k_.size());
  const auto slot = std::size_t(((k % slots) + slots) % slots);
  float* buf = ring_.data() + slot * grid_.slice_size();
  if (ring_k_[slot] != k) {
    smooth_xy(k, buf);
    ring_k_[slot] = k;
  }
  return buf;
}

void SliceSource::slice(std::int64_t k, float* out) {
  if (!smooth_) {
    raw_slice(k, out);
    return;
  }
  const std::int64_t rz = radius_[2];
  const float* wz = kernel_[2].data();
  const std::size_t n = grid_.slice_size();
  std::fill(out, out + n, 0.0f);
  for (std::int64_t d = -rz; d <= rz; ++d) {
    const float w = wz[d + rz];
    const std::int64_t kk = k + d;
    if (kk < 0 || kk >= grid_.nz) {
      for (std::size_t i = 0; i < n; ++i) out[i] += w * grid_.outside;
    } else {
      const float* src = xy_slice(kk);
      for (std::size_t i = 0; i < n; ++i) out[i] += w * src[i];
    }
  }
}

}  // namespace pare::extract::detail
