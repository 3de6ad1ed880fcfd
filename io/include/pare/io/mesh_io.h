// Mesh files in and out: PLY (ASCII, binary little and big endian), STL (ASCII
// and binary), OBJ, and the Draco forms .drc, .pdrc and .glb (draco_io.h,
// docs/draco.md). Knows no algorithm.
//
// Contract:
// - Readers never trust the file: every count, index and coordinate is checked,
//   and an error names the file and the byte offset (binary) or line (ASCII).
//   A header cannot make a reader allocate more than the file's size supports.
// - Writers write to a temporary file beside the output and rename it into place,
//   so a failure leaves no half-written file and an existing file untouched.
// - Per-vertex attributes (PLY colours and other properties, OBJ vt/vn where
//   each vertex has exactly one) are read into Mesh::attributes and written back.
//
// Attribute mapping (component_names hold the file's property names, and the
// PLY writer uses them, so PLY -> PLY keeps names, types and order):
// - PLY read: red/green/blue[/alpha] (or diffuse_red/...) of one type -> Color in
//   that type; nx/ny/nz (or normal_x/...) float or double -> Normal; u/v, s/t,
//   texture_u/texture_v, texture_s/texture_t -> TexCoord; every other scalar
//   vertex property -> one Generic attribute per property (name = property name,
//   type kept). Vertex list properties, face properties other than the index
//   list, and unknown elements are skipped and named in ReadInfo::dropped_attributes.
// - OBJ read: `v x y z r g b` -> Color Float32 x3 (only if every v has colours);
//   vt -> TexCoord Float32 x2 (w dropped); vn -> Normal Float32 x3.
// - STL read: none (facet normals are recomputed on write, attribute bytes ignored).
// - PLY write: every attribute. OBJ write: Color (as float; UInt8/UInt16 scaled
//   to [0,1]; alpha dropped), TexCoord (first two components), Normal; others
//   dropped. STL write: none.
// - Non-finite coordinates are an error on read and an InvalidArgument on write;
//   so are coordinates that do not fit in a float (PLY double, text beyond
//   3.4e38). Text values too small for their type (1e-50 as float) read as
//   zero or a subnormal, not as an error.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>

#include "pare/core/mesh.h"
#include "pare/core/status.h"

namespace pare::io {

// Drc: one Draco mesh; DracoStream: pare's chunked Draco stream; Glb: glTF 2.0
// binary with KHR_draco_mesh_compression (see draco_io.h and docs/draco.md).
enum class Format { Unknown, Ply, Stl, Obj, Drc, DracoStream, Glb };

// By extension, case-insensitive: .ply .stl .obj .drc .pdrc .glb; the path "-"
// (standard output) is a DracoStream.
Format format_from_path(std::string_view path);
// The Draco forms (.drc, .pdrc, .glb): positions quantized on a grid.
constexpr bool is_draco(Format f) { return f == Format::Drc || f == Format::DracoStream || f == Format::Glb; }
std::string_view format_name(Format f);

struct ReadInfo {
  Format format = Format::Unknown;
  bool binary = false;
  std::size_t file_bytes = 0;
  // STL stores every triangle's corners separately; they are welded by exact
  // position. This many corner copies were merged into shared vertices.
  std::size_t welded_vertices = 0;
  // Faces with more than three corners were fan-triangulated into this many extra triangles
  // (an n-gon adds n - 3, whether or not its fan triangles survive the next check).
  std::size_t extra_triangles_from_polygons = 0;
  // Triangles dropped because they have fewer than 3 distinct corners: faces listing
  // 0, 1 or 2 corners, and triangles (including fan pieces of polygons) that repeat
  // a vertex index. STL counts triangles whose corners weld together. Zero-area
  // triangles with three distinct vertices are kept.
  std::size_t dropped_degenerate_faces = 0;
  bool big_endian = false;  // PLY binary_big_endian
  // What the file carried that the Mesh does not keep, '; '-separated, e.g. OBJ
  // vt/vn that are not one per position, PLY face properties and unknown elements.
  std::string dropped_attributes;
  // Oddities that were tolerated, '; '-separated (non-standard PLY header lines,
  // trailing bytes after the last element, OBJ l/p elements ignored).
  std::string warnings;
};

// Format by extension; with an unknown extension the content decides (PLY magic,
// STL size or "solid"). The whole file is read with one read(); an empty file is
// an InvalidInput, a file that cannot be opened or read an IoError.
Result<Mesh> read_mesh(const std::string& path, ReadInfo* info = nullptr);

// The same parsers over bytes in memory; `name` is used in error messages.
// Format::Unknown sniffs as above. For fuzzing and tests.
Result<Mesh> read_mesh_from_memory(std::span<const std::byte> bytes, Format format, std::string_view name,
                                   ReadInfo* info = nullptr);

enum class Encoding { Binary, BinaryBigEndian, Ascii };

struct WriteOptions {
  Encoding encoding = Encoding::Binary;  // OBJ is always ASCII
  // Draco forms only. Position bits, 8..30; 0 picks the fewest bits whose
  // error stays below 1/20 of the default decimation distance (draco_io.h).
  int quantization_bits = 0;
  // Draco forms only, 0..10: Draco speed = 10 - level (0 keeps vertex order
  // and barely compresses; 10 is smallest and slowest).
  int compression_level = 7;
  // Draco forms only: the box the quantization grid spans; empty means the
  // mesh's own bounds. A decimation job passes its input's, the grid its
  // engine kept every new triangle's area on.
  Bounds grid_bounds;
};

// Checks the mesh first (index range, attribute sizes, finite positions: InvalidArgument)
// and streams the encoding into the temporary file, so a big mesh is never held twice.
// STL has no big-endian form: Encoding::BinaryBigEndian is an InvalidArgument for STL.
// The path "-" writes the chunked Draco stream to standard output as it is encoded.
// .drc and .glb need at least one triangle (InvalidArgument otherwise).
Status write_mesh(const Mesh& mesh, const std::string& path, const WriteOptions& options = {});

// Serialises to bytes (no file); for tests and for streaming to stdout.
Result<std::string> encode_mesh(const Mesh& mesh, Format format, const WriteOptions& options = {});

// Writes `bytes` to `path` through a temporary in the same directory
// (".NAME.tmp-PID-RANDOM"), fsync and a rename. On failure the temporary is
// removed, an existing `path` is untouched, and the IoError names the path and errno text.
Status write_file_atomically(const std::string& path, std::string_view bytes);

}  // namespace pare::io
