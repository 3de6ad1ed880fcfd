// The shared mesh vocabulary: an indexed triangle mesh in flat arrays, plus
// per-vertex attributes that ride along untouched.
//
// Contract:
// - positions: 3 floats per vertex, in mesh units (millimetres for CT/MRI data).
//   float32 is enough to store a scanner's coordinates; geometry is computed in
//   double wherever it matters.
// - triangles: 3 vertex indices per triangle, counter-clockwise seen from outside.
// - attributes: each holds vertex_count() * components values of one scalar type,
//   stored as raw bytes in the file's own layout (host endianness).
// Nothing here depends on a third-party library.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace pare {

// A global vertex index of a mesh. Chunk-local indices are a distinct type in
// partition/ so the two cannot be mixed up.
using VertexIndex = std::uint32_t;
inline constexpr VertexIndex kInvalidVertex = 0xFFFFFFFFu;

enum class ScalarType : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

constexpr std::size_t scalar_size(ScalarType t) {
  switch (t) {
    case ScalarType::Int8:
    case ScalarType::UInt8: return 1;
    case ScalarType::Int16:
    case ScalarType::UInt16: return 2;
    case ScalarType::Int32:
    case ScalarType::UInt32:
    case ScalarType::Float32: return 4;
    case ScalarType::Float64: return 8;
  }
  return 0;
}

// What an attribute means, so writers can map it to each format's own slot
// (PLY red/green/blue, OBJ vt/vn, glTF COLOR_0/TEXCOORD_0).
enum class AttributeSemantic : std::uint8_t { Generic, Color, Normal, TexCoord };

struct VertexAttribute {
  std::string name;  // for Generic: the property names joined by ',' (e.g. "confidence")
  AttributeSemantic semantic = AttributeSemantic::Generic;
  ScalarType type = ScalarType::Float32;
  std::uint32_t components = 1;
  // For Generic attributes read from PLY: one name per component.
  std::vector<std::string> component_names;
  std::vector<std::byte> data;  // vertex_count * components * scalar_size(type)

  std::size_t stride() const { return components * scalar_size(type); }
};

struct Mesh {
  std::vector<float> positions;        // x,y,z per vertex
  std::vector<VertexIndex> triangles;  // a,b,c per triangle
  std::vector<VertexAttribute> attributes;

  std::size_t vertex_count() const { return positions.size() / 3; }
  std::size_t triangle_count() const { return triangles.size() / 3; }
};

// Keeps the vertices with keep[v] != kInvalidVertex, renumbering them to keep[v]
// (which must be a dense 0..n-1 numbering in the same order), in positions and
// in every attribute. Triangles are left alone: the caller renumbers them.
void compact_vertices(Mesh& mesh, std::span<const VertexIndex> new_index, std::size_t new_count);

// The piece of `mesh` made of `triangles` (3 vertex indices of `mesh` each):
// its vertices are `ids` (ascending, and every index the triangles use), in
// that order, with positions and every attribute; the triangles are renumbered.
Mesh sub_mesh(const Mesh& mesh, std::span<const VertexIndex> ids, std::span<const VertexIndex> triangles);

struct Bounds {
  float min[3] = {0, 0, 0};
  float max[3] = {0, 0, 0};
  bool empty = true;
  double diagonal() const;
  double longest_side() const;
};

Bounds compute_bounds(std::span<const float> positions);

}  // namespace pare
