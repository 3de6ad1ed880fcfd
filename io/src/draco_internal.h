// Between pare::Mesh and draco::Mesh, shared by the .drc, .pdrc and .glb code.
// Draco headers stay inside io/src.
#pragma once

#include <draco/mesh/mesh.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "io_common.h"
#include "pare/io/draco_io.h"

namespace pare::io::detail {

// Name of the GENERIC attribute that carries global vertex ids in stream chunks.
inline constexpr std::string_view kGlobalIdAttributeName = "pare:global_vertex_id";

struct DracoEncodeParams {
  DracoGrid grid;
  int compression_level = kDefaultCompressionLevel;
  // Optional global ids, one per vertex, as an extra GENERIC UInt32 attribute.
  std::span<const VertexIndex> global_ids;
  // Keep metadata (attribute names) out of the Draco data, for glTF.
  bool metadata = true;
};

// The Draco attribute unique id given to each pare attribute (in order), and
// to positions; the glTF writer lists them in the extension.
struct DracoLayout {
  std::uint32_t position_id = 0;
  std::vector<std::uint32_t> attribute_ids;
};

// Builds the draco::Mesh directly (position attribute with an identity
// mapping, faces filled in place) and encodes it. The mesh was validated.
Result<std::string> encode_draco(const Mesh& mesh, const DracoEncodeParams& params, std::string_view name,
                                 DracoLayout* layout = nullptr);

// Decodes one Draco mesh; `where` prefixes errors ("x.pdrc: chunk 3 at byte 96").
Result<std::unique_ptr<draco::Mesh>> decode_draco(Bytes bytes, std::string_view where);
// Refuses a buffer whose header claims more faces or vertices than its size
// can encode, before Draco allocates for them (draco_header.cpp).
Status check_draco_counts(Bytes bytes, std::string_view where);

// Copies a decoded draco::Mesh into a pare::Mesh: positions as float, faces,
// every other attribute by its Draco type (COLOR, NORMAL, TEX_COORD, GENERIC;
// names from attribute metadata). The global-id attribute goes to `ids` when
// given (and is an error when missing); it is never a Mesh attribute.
// One Draco attribute's values for points 0..n-1 into a.type, a.components and
// a.data (a.name is used in messages). Unsupported: no matching ScalarType.
Status attribute_from_draco(const draco::PointAttribute& pa, std::size_t n, std::string_view where, VertexAttribute& a);

// Attributes of a type pare has no ScalarType for are skipped and named in `dropped`.
Result<Mesh> from_draco(const draco::Mesh& dm, std::string_view where, std::vector<VertexIndex>* ids,
                        std::string* dropped);

// CRC-32 (IEEE, as zlib's crc32) for the stream's records.
std::uint32_t crc32(const void* data, std::size_t bytes, std::uint32_t crc = 0);

Status check_draco_options(int quantization_bits, int compression_level, std::string_view name);
// The box a write's grid spans: WriteOptions::grid_bounds, or the mesh's bounds.
Bounds grid_bounds_for(const Mesh& mesh, const WriteOptions& options);

// ---- format entry points used by mesh_io.cpp -------------------------------

bool looks_like_drc(Bytes bytes);
bool looks_like_draco_stream(Bytes bytes);
bool looks_like_glb(Bytes bytes);

Result<Mesh> read_drc(Bytes bytes, std::string_view name, ReadInfo& info);
Result<Mesh> read_draco_stream(Bytes bytes, std::string_view name, ReadInfo& info);
Result<Mesh> read_glb(Bytes bytes, std::string_view name, ReadInfo& info);

Status encode_drc(const Mesh& mesh, const WriteOptions& options, std::string_view name, OutBuffer& out);
Status encode_glb(const Mesh& mesh, const WriteOptions& options, std::string_view name, OutBuffer& out);
// The whole mesh as a chunked stream into `writer`'s target: path "-" is stdout,
// `memory` (when not null) collects the bytes instead of a file.
Status write_draco_stream_for(const Mesh& mesh, const std::string& path, const WriteOptions& options,
                              std::string* memory);

}  // namespace pare::io::detail
