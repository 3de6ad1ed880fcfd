// Draco-compressed output and input: a single Draco mesh (.drc), a chunked
// Draco stream (.pdrc, layout in docs/draco.md), and glTF 2.0 binary with
// KHR_draco_mesh_compression (.glb). read_mesh / write_mesh in mesh_io.h pick
// these by extension; this header is for callers that stream chunks themselves
// (the pipeline, the daemon) and for `pare info`'s chunk table.
//
// Contract:
// - Positions are quantized on a grid: origin = the bounds' minimum corner,
//   range = the bounds' longest side, 2^bits - 1 steps. A decoded coordinate is
//   within half a step (plus float rounding) of the written one on each axis.
// - Every chunk of one stream uses the same grid, so a vertex written in two
//   chunks decodes to bit-identical coordinates in both.
// - Draco at compression level > 0 reorders vertices and faces, splits
//   non-manifold vertices and drops degenerate faces; chunks carry each vertex's
//   global id so the reader welds them back (duplicates of one id become one vertex).
// - Readers never trust the bytes: a truncated or corrupted stream is an
//   InvalidInput naming the file, the chunk index and the byte offset; the
//   chunks before it stay readable through DracoStreamReader.
// - No Draco type appears here; the library is linked privately into pare_io.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/core/status.h"
#include "pare/io/mesh_io.h"

namespace pare::io {

// ---- quantization ----------------------------------------------------------

// Draco accepts 1..30 position bits; pare refuses fewer than 8 as useless.
inline constexpr int kMinQuantizationBits = 8;
inline constexpr int kMaxQuantizationBits = 30;
// The automatic rule: the largest position error (half a step on every axis,
// sqrt(3)/2 of a step) stays below this fraction of the bounding-box diagonal,
// 1/20 of the default decimation distance (--quality 3: 0.001 x diagonal).
inline constexpr double kAutoQuantizationErrorFraction = 0.001 / 20;
// Draco's speed is 10 - level; level 7 is draco_encoder's default (speed 3).
inline constexpr int kDefaultCompressionLevel = 7;

// The shared quantization grid of a stream (Draco's explicit quantization).
struct DracoGrid {
  float origin[3] = {0, 0, 0};
  float range = 1;  // mesh units, > 0
  int bits = 14;
  // One quantization step in mesh units.
  double step() const { return double(range) / double((std::uint64_t{1} << bits) - 1); }
};

// The fewest bits (8..30) whose largest position error, sqrt(3)/2 of a step,
// is at most `max_error` (mesh units). The pipeline can pass its decimation
// threshold / 20 to keep quantization below the decimation error.
int quantization_bits_for_error(const Bounds& bounds, double max_error);
// bits == 0 picks quantization_bits_for_error(bounds, kAutoQuantizationErrorFraction x diagonal).
// An empty or flat box gets range 1 so the grid stays valid.
DracoGrid make_draco_grid(const Bounds& bounds, int bits);

// ---- the chunked stream ----------------------------------------------------

inline constexpr std::uint64_t kUnknownCount = ~std::uint64_t{0};
// write_mesh(".pdrc") cuts a mesh into chunks of about this many triangles.
inline constexpr std::size_t kDefaultStreamChunkTriangles = 100000;

struct DracoStreamHeader {
  std::uint32_t version = 1;
  DracoGrid grid;
  int compression_level = kDefaultCompressionLevel;
  Bounds bounds;  // of every position in the stream
  // Declared totals; kUnknownCount when the writer streamed (the trailer has them).
  std::uint64_t chunk_count = kUnknownCount;
  std::uint64_t vertex_count = kUnknownCount;  // distinct global ids
  std::uint64_t triangle_count = kUnknownCount;
};

// One chunk record as it sits in the stream.
struct DracoChunkEntry {
  std::uint32_t index = 0;
  std::uint64_t offset = 0;       // byte offset of the record in the stream
  std::uint64_t draco_bytes = 0;  // the Draco mesh's size, after the record header
  std::uint32_t vertices = 0;     // as written (before Draco splits or drops any)
  std::uint32_t triangles = 0;
  Bounds bounds;  // of the chunk's positions as written
};

struct DracoChunk {
  DracoChunkEntry entry;
  Mesh mesh;                            // decoded; vertex order is Draco's
  std::vector<VertexIndex> global_ids;  // one per decoded vertex
};

// A chunk encoded but not yet placed in a stream: encode_draco_chunk is
// thread-safe, so callers encode chunks in parallel and append them in a
// fixed order with DracoStreamWriter::write_encoded.
struct EncodedChunk {
  std::string draco;  // one self-contained Draco mesh
  std::uint32_t vertices = 0;
  std::uint32_t triangles = 0;
  Bounds bounds;
  VertexIndex max_global_id = 0;
  DracoGrid grid;  // must be the writer's grid
};

// `chunk` is an ordinary mesh (any attributes); global_vertex_ids holds one id
// per chunk vertex, the same id for the same vertex in every chunk. Positions
// must lie inside the grid's box (InvalidArgument otherwise).
Result<EncodedChunk> encode_draco_chunk(const Mesh& chunk, std::span<const VertexIndex> global_vertex_ids,
                                        const DracoGrid& grid, int compression_level);

struct DracoStreamOptions {
  // Must contain every position of every chunk: the output's bounds, or the
  // input's (vertex decimation only removes vertices, so they contain the output).
  Bounds bounds;
  int quantization_bits = 0;                         // 0: automatic (make_draco_grid)
  int compression_level = kDefaultCompressionLevel;  // 0..10
  // Totals for the header when known in advance; finish() checks them.
  std::uint64_t chunk_count = kUnknownCount;
  std::uint64_t vertex_count = kUnknownCount;
  std::uint64_t triangle_count = kUnknownCount;
};

// Writes a chunked stream record by record, so the output is never held whole.
// Not thread-safe: one thread appends (encode in parallel with encode_draco_chunk).
class DracoStreamWriter {
 public:
  DracoStreamWriter();
  ~DracoStreamWriter();  // without a successful finish(), removes a path's temporary
  DracoStreamWriter(const DracoStreamWriter&) = delete;
  DracoStreamWriter& operator=(const DracoStreamWriter&) = delete;

  // A path is written to a temporary beside it and renamed at finish().
  Status open(const std::string& path, const DracoStreamOptions& options);
  // An open descriptor (e.g. 1 for stdout); not closed, every record is written
  // as soon as it is given. `name` is used in messages.
  Status open_fd(int fd, const DracoStreamOptions& options, std::string name = "stdout");
  // Into memory (for encode_mesh and tests).
  Status open_memory(std::string* out, const DracoStreamOptions& options);

  Status write_chunk(const Mesh& chunk, std::span<const VertexIndex> global_vertex_ids);
  Status write_encoded(const EncodedChunk& chunk);
  // Writes the trailer (totals and the chunk offsets), then commits a path.
  Status finish();

  const DracoGrid& grid() const;
  int compression_level() const;
  std::uint64_t chunks_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads a stream chunk by chunk from bytes the caller keeps alive.
class DracoStreamReader {
 public:
  // Checks the header; an error names the file and offset.
  static Result<DracoStreamReader> open(std::span<const std::byte> bytes, std::string name);

  const DracoStreamHeader& header() const { return header_; }
  // The next chunk into `out` (decoded unless decode is false); false after the
  // last chunk, once the trailer checked out. Errors name the chunk and offset,
  // and repeat on every later call.
  Result<bool> next(DracoChunk& out, bool decode = true);
  // Offset of the next record (or of the trailer).
  std::uint64_t offset() const { return offset_; }

 private:
  DracoStreamReader() = default;
  std::span<const std::byte> bytes_;
  std::string name_;
  DracoStreamHeader header_;
  std::uint64_t offset_ = 0;
  std::uint32_t next_index_ = 0;
  std::vector<std::uint64_t> offsets_;
  Status failed_;
  bool done_ = false;
};

struct DracoStreamTable {
  DracoStreamHeader header;
  std::vector<DracoChunkEntry> chunks;  // every record that checked out
  bool complete = false;                // the trailer was found and agreed
  Status error;                         // why not complete
  std::uint64_t stream_bytes = 0;
};

// The header and chunk table without decoding the Draco meshes (checksums are
// checked). A bad header is an error; a bad chunk stops the table there.
Result<DracoStreamTable> read_draco_stream_table(std::span<const std::byte> bytes, std::string_view name);
Result<DracoStreamTable> read_draco_stream_table(const std::string& path);

// Welds decoded chunks into one mesh by their global ids: vertices in
// ascending id order (so ids 0..n-1 give back the original order), each from
// its first occurrence. Attributes must agree across chunks.
Result<Mesh> weld_draco_chunks(std::span<const DracoChunk> chunks, std::string_view name);

// Cuts `mesh` into spatial chunks (a k-d split by triangle centroid of about
// chunk_triangles each; 0 = the default) with global ids 0..n-1, or
// global_ids[v] for vertex v when given, encodes them in parallel on oneTBB
// and writes them in k-d order: the same bytes for any thread count.
Status write_draco_stream(const Mesh& mesh, DracoStreamWriter& writer, std::size_t chunk_triangles = 0,
                          std::span<const VertexIndex> global_ids = {});

}  // namespace pare::io
