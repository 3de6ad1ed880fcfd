// Each chunk's triangles (global vertex ids), held in memory or spilled to
// files in a temporary directory, so an input larger than memory is only ever
// in memory one wave of chunks at a time (docs/pipeline.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "pare/core/large_vector.h"
#include "pare/core/mesh.h"
#include "pare/core/status.h"

namespace pare::partition {

using ChunkId = std::uint32_t;

// A block of triangles sorted by chunk: chunk c's ids are
// ids[3 * end[c - 1], 3 * end[c]) (from 0 for chunk 0).
struct SortedBlock {
  LargeVector<VertexIndex> ids;
  std::vector<std::uint64_t> end;  // per chunk, the triangles up to its part's end
};

struct ChunkVertices {
  std::vector<VertexIndex> ids;
  std::vector<float> positions;
  std::vector<std::byte> attributes;
};

class TriangleStore {
 public:
  virtual ~TriangleStore() = default;
  // Appends whole triangles (3 ids each) to chunk c. Not thread-safe.
  virtual Status append(ChunkId c, std::span<const VertexIndex> triangles) = 0;
  // Appends each chunk's part of the block, as append() would; a store in
  // memory keeps the block itself instead of copying it. Not thread-safe.
  virtual Status append(const std::shared_ptr<const SortedBlock>& block);
  // After the last append: flushes what is buffered.
  virtual Status seal() = 0;
  // Chunk c's triangles in the order appended. Thread-safe after seal().
  virtual Status load(ChunkId c, std::vector<VertexIndex>& out) const = 0;
  virtual std::uint64_t triangles(ChunkId c) const = 0;
  virtual std::uint32_t chunk_count() const = 0;
  // Drops chunk c's triangles once they are no longer needed.
  virtual void drop(ChunkId c) = 0;
  // A chunk's vertices, for a pass whose input positions and attributes are
  // spilled with its triangles (spill_vertices in chunks.h): the sorted
  // global ids its triangles use, their positions (3 each) and their
  // attributes' bytes (vertex by vertex, the attributes in mesh order).
  // Thread-safe; put once per chunk.
  virtual Status put_vertices(ChunkId c, const ChunkVertices& v) = 0;
  virtual Status load_vertices(ChunkId c, ChunkVertices& out) const = 0;
  // The input's vertex count once put_vertices has been called for every
  // chunk (set_spilled_vertices); 0 while the vertices are in memory.
  std::uint64_t spilled_vertices() const { return spilled_vertices_; }
  void set_spilled_vertices(std::uint64_t n) { spilled_vertices_ = n; }
  // Bytes written to disk so far. The spill file only grows (a dropped
  // chunk's extents are not reused), so after seal() this is the store's
  // peak disk use; an in-memory store uses none.
  virtual std::uint64_t disk_bytes() const { return 0; }

 private:
  std::uint64_t spilled_vertices_ = 0;
};

std::unique_ptr<TriangleStore> memory_store(std::uint32_t chunks);

// Spills to one file per chunk in a fresh directory made under `parent`
// (e.g. $TMPDIR). The directory and its files are removed when the store is
// destroyed, whatever happened; a failed write (a full disk) is an IoError
// naming the directory.
Result<std::unique_ptr<TriangleStore>> disk_store(std::uint32_t chunks, const std::string& parent);

}  // namespace pare::partition
