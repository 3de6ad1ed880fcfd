// The chunked Draco stream (.pdrc): a header with the shared quantization grid,
// one length-prefixed, checksummed record per spatial chunk holding a
// self-contained Draco mesh, and a trailer with the totals and every record's
// offset. Byte layout and the reasons for it: docs/draco.md.
//
// It mirrors Neuroglancer's precomputed multi-resolution mesh format (Draco
// fragments per octree cell, a fixed quantization per fragment, an index of
// fragment offsets) where that fits, but is one append-only stream so it can go
// to a pipe: the index is a trailer rather than a separate manifest, and all
// chunks share one grid instead of a grid per cell.
//
// The format's fields, checks and record decoding, shared by the writer
// (draco_stream_writer.cpp) and the reader (draco_stream_reader.cpp). Internal
// to io.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "draco_internal.h"
#include "pare/core/bytes.h"
#include "pare/io/draco_io.h"

namespace pare::io::pdrc {

using bytes::append_le;
using detail::Bytes;

// note: byte 0 is non-ASCII and bytes 5..7 are CR LF SUB, as in PNG, so a text
// mode transfer or a `type` on Windows visibly breaks the magic.
inline constexpr char kMagic[8] = {'\x89', 'P', 'D', 'R', 'C', '\r', '\n', '\x1a'};
inline constexpr char kChunkTag[4] = {'C', 'H', 'N', 'K'};
inline constexpr char kTrailerTag[4] = {'T', 'E', 'N', 'D'};
inline constexpr char kEndMagic[8] = {'P', 'D', 'R', 'C', '-', 'E', 'N', 'D'};
inline constexpr std::uint32_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 96;
inline constexpr std::size_t kRecordHeaderBytes = 56;
inline constexpr std::size_t kTrailerFixedBytes = 24;        // before the offsets
inline constexpr std::size_t kTrailerTailBytes = 4 + 8 + 8;  // crc, trailer offset, end magic

template <typename T>
T get_le(const std::byte* p) {
  return bytes::load_le<T>(p);
}

void put_bounds(std::string& s, const Bounds& b);
Bounds get_bounds(const std::byte* p);
bool bounds_finite(const Bounds& b);
std::uint32_t crc_of(const std::string& s);
std::uint32_t crc_of(const std::byte* p, std::size_t n);
std::string encode_header(const DracoStreamHeader& h);
std::string where(std::string_view name, std::uint32_t chunk, std::uint64_t offset);
Status stream_error(std::string_view name, std::uint32_t chunk, std::uint64_t offset, std::string_view what);
Result<DracoStreamHeader> parse_header(Bytes bytes, std::string_view name);
Status decode_chunk(Bytes stream, std::string_view name, const DracoChunkEntry& e, DracoChunk& out);
bool same_grid(const DracoGrid& a, const DracoGrid& b);

}  // namespace pare::io::pdrc
