// The Marching Cubes case table, built at first use from a rule rather than
// typed in, so every entry is manifold by construction (see cube_table.cpp).
// Internal to extract; tests/extract includes it to check every case (the one
// internal header of extract that anything outside it may include).
//
// Cube numbering (cell corner (i + dx, j + dy, k + dz)):
// - corner c = dx + 2 dy + 4 dz; bit c of a case is set when that corner is inside.
// - edge e = 4 * axis + (the other two offsets): x edges 0..3 (dy + 2 dz),
//   y edges 4..7 (dx + 2 dz), z edges 8..11 (dx + 2 dy).
// - face f = 2 * axis + side (side 0 at offset 0). A face's corners in canonical
//   order are (u0 v0), (u1 v0), (u1 v1), (u0 v1) over its two other axes u < v,
//   the same global voxels and order for both cells that share it.
#pragma once

#include <array>
#include <cstdint>

namespace pare::extract::detail {

inline constexpr int kMaxCellTriangles = 16;
inline constexpr int kMaxCellCenters = 4;

// Triangles name cube edges 0..11, and 12 + n for the cell's n-th centre
// vertex: a loop that cannot be cut by cell-private diagonals is fanned from a
// new vertex at the centroid of its crossings (rare: ambiguous faces joined
// so that one sheet passes a face twice).
struct CellCase {
  std::uint8_t triangles = 0;
  std::uint8_t centers = 0;
  std::array<std::uint16_t, kMaxCellCenters> center_edges{};  // bit e: crossing e belongs to that centre's loop
  std::array<std::uint8_t, 3 * kMaxCellTriangles> edges{};    // outward winding
};

struct CubeTable {
  // Indexed by case | (joined faces << 8): bit f of `joined` is set when face f is
  // ambiguous (inside corners on one diagonal, outside on the other) and its
  // inside corners are connected across the face; bits of unambiguous faces are 0.
  std::array<CellCase, 256 * 64> cases;
  std::array<std::uint8_t, 256> ambiguous_faces;             // per case: bit f when face f is ambiguous
  std::array<std::array<std::uint8_t, 4>, 6> face_corners;   // canonical order
  std::array<std::array<std::uint8_t, 2>, 12> edge_corners;  // lower corner first
  bool all_manifold = true;                                  // every loop was triangulated with cell-private edges only
  int centered_cases = 0;                                    // entries that needed a centre vertex
};

const CubeTable& cube_table();

}  // namespace pare::extract::detail
