// Reading a mesh without holding all of it: the vertices in memory, the
// triangles handed over in blocks as the file is parsed. For inputs larger
// than the memory the pipeline may use (partition/ spills the blocks to disk).
//
// Contract:
// - Binary PLY (and ASCII PLY) is mapped and parsed in place; the pages of a
//   binary file are released as the parser passes them, so memory is the
//   vertices plus one block of triangles, not the file.
// - STL (binary and ASCII) and OBJ are mapped and read twice: once to check
//   the whole file and find the vertices (an STL's corners welded by
//   position), once to hand the triangles over; the pages are released in
//   both passes, so memory is the vertices (and an STL's weld table, an OBJ's
//   vt/vn) plus one block. The vertices, triangles and their order are
//   read_mesh's, and so is the first error, with its line.
// - Other formats, and files that cannot be mapped (a pipe), are read in core
//   and then handed over the same way.
// - The checks and errors are read_mesh's: every index is range-checked before
//   its block is handed over, and an error names the file and the byte or line.
// - A callback's error stops the read and is returned as it is.
#pragma once

#include <cstddef>
#include <functional>
#include <span>
#include <string>

#include "pare/core/mesh.h"
#include "pare/core/status.h"
#include "pare/io/mesh_io.h"

namespace pare::io {

struct MeshStreamSink {
  // Called once, before any triangles, with the vertices (positions and
  // attributes; no triangles). May move them out.
  std::function<Status(Mesh& vertices)> vertices;
  // Blocks of triangles (3 vertex indices each), in file order.
  std::function<Status(std::span<const VertexIndex> triangles)> triangles;
  // Fraction of the file read so far (0..1); optional.
  std::function<void(double)> progress;
  std::size_t block_triangles = std::size_t{1} << 20;
};

Status stream_mesh(const std::string& path, const MeshStreamSink& sink, ReadInfo* info = nullptr);

}  // namespace pare::io
