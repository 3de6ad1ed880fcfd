// Shared by the fuzz targets: what a reader's answer must look like on any
// input. A reader may refuse the bytes, but then with a message naming the
// file; when it accepts them, the mesh or volume must be one the rest of pare
// can trust. A broken promise aborts, so libFuzzer records it as a crash.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <string_view>

#include "pare/core/mesh.h"
#include "pare/core/status.h"
#include "pare/core/volume.h"

namespace pare::fuzz {

// The name every target passes to the reader; errors must carry it.
inline constexpr std::string_view kName = "fuzz-input";

[[noreturn]] inline void broken(const char* what) {
  std::fprintf(stderr, "fuzz contract broken: %s\n", what);
  std::abort();
}

inline std::span<const std::byte> bytes_of(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const std::byte*>(data), size};
}

inline void check_error(const Status& s, std::string_view name = kName) {
  if (s.is_ok()) broken("a failed read returned an ok status");
  if (s.message().find(name) == std::string::npos) {
    std::fprintf(stderr, "message: %s\n", s.message().c_str());
    broken("the error message does not name the file");
  }
}

// Indices in range, attribute sizes that match the vertex count, finite coordinates.
inline void check_mesh(const Mesh& m) {
  if (m.positions.size() % 3 != 0) broken("positions are not xyz triples");
  if (m.triangles.size() % 3 != 0) broken("triangles are not index triples");
  const std::size_t n = m.vertex_count();
  for (float p : m.positions)
    if (!std::isfinite(p)) broken("a non-finite coordinate was accepted");
  for (VertexIndex i : m.triangles)
    if (std::size_t(i) >= n) broken("a triangle index is out of range");
  for (const VertexAttribute& a : m.attributes)
    if (a.data.size() != n * a.components * scalar_size(a.type)) broken("an attribute's size does not match");
}

inline void check_volume(const Volume& v) {
  if (v.dims[0] == 0 || v.dims[1] == 0 || v.dims[2] == 0) broken("a volume with an empty dimension was accepted");
  if (v.data.size() != v.voxel_count() * v.voxel_bytes()) broken("volume data size does not match its dims");
  for (double s : v.spacing)
    if (!std::isfinite(s)) broken("a non-finite spacing was accepted");
  for (double a : v.affine)
    if (!std::isfinite(a)) broken("a non-finite affine was accepted");
}

}  // namespace pare::fuzz
