// The chunked Draco stream's format: see draco_stream_format.h.
#include "draco_stream_format.h"

#include <cmath>

namespace pare::io::pdrc {

void put_bounds(std::string& s, const Bounds& b) {
  for (float v : b.min) append_le(s, v);
  for (float v : b.max) append_le(s, v);
}

Bounds get_bounds(const std::byte* p) {
  Bounds b;
  for (int c = 0; c < 3; ++c) b.min[c] = get_le<float>(p + 4 * c);
  for (int c = 0; c < 3; ++c) b.max[c] = get_le<float>(p + 12 + 4 * c);
  b.empty = !(b.min[0] <= b.max[0] && b.min[1] <= b.max[1] && b.min[2] <= b.max[2]);
  return b;
}

bool bounds_finite(const Bounds& b) {
  for (int c = 0; c < 3; ++c)
    if (!std::isfinite(b.min[c]) || !std::isfinite(b.max[c])) return false;
  return true;
}

std::uint32_t crc_of(const std::string& s) { return detail::crc32(s.data(), s.size()); }
std::uint32_t crc_of(const std::byte* p, std::size_t n) { return detail::crc32(p, n); }

std::string encode_header(const DracoStreamHeader& h) {
  std::string s(kMagic, sizeof kMagic);
  append_le<std::uint32_t>(s, kVersion);
  append_le<std::uint32_t>(s, kHeaderBytes);
  append_le<std::uint32_t>(s, static_cast<std::uint32_t>(h.grid.bits));
  append_le<std::uint32_t>(s, static_cast<std::uint32_t>(h.compression_level));
  for (float v : h.grid.origin) append_le(s, v);
  append_le(s, h.grid.range);
  Bounds b = h.bounds;
  if (b.empty) b = Bounds{};
  put_bounds(s, b);
  append_le<std::uint64_t>(s, h.chunk_count);
  append_le<std::uint64_t>(s, h.vertex_count);
  append_le<std::uint64_t>(s, h.triangle_count);
  append_le<std::uint32_t>(s, 0);  // flags, none defined yet
  append_le<std::uint32_t>(s, crc_of(s));
  return s;
}

std::string where(std::string_view name, std::uint32_t chunk, std::uint64_t offset) {
  std::string w(name);
  w.append(": chunk ").append(std::to_string(chunk)).append(" at byte ").append(std::to_string(offset));
  return w;
}

Status stream_error(std::string_view name, std::uint32_t chunk, std::uint64_t offset, std::string_view what) {
  return detail::error_in_file(where(name, chunk, offset), what);
}

Result<DracoStreamHeader> parse_header(Bytes bytes, std::string_view name) {
  if (bytes.size() < kHeaderBytes)
    return detail::error_at_byte(
        name, bytes.size(),
        "truncated header: " + std::to_string(bytes.size()) + " of " + std::to_string(kHeaderBytes) + " bytes");
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    return detail::error_at_byte(name, 0, "not a pare Draco stream (bad magic)");
  const std::byte* p = bytes.data();
  const std::uint32_t version = get_le<std::uint32_t>(p + 8);
  if (version != kVersion)
    return detail::error_at_byte(name, 8, "unsupported stream version " + std::to_string(version));
  if (get_le<std::uint32_t>(p + 12) != kHeaderBytes)
    return detail::error_at_byte(name, 12, "unexpected header size " + std::to_string(get_le<std::uint32_t>(p + 12)));
  if (crc_of(p, kHeaderBytes - 4) != get_le<std::uint32_t>(p + kHeaderBytes - 4))
    return detail::error_at_byte(name, 0, "header checksum mismatch (corrupted)");
  DracoStreamHeader h;
  h.version = version;
  const std::uint32_t bits = get_le<std::uint32_t>(p + 16);
  const std::uint32_t level = get_le<std::uint32_t>(p + 20);
  if (bits < 1 || bits > std::uint32_t(kMaxQuantizationBits))
    return detail::error_at_byte(name, 16, "quantization bits " + std::to_string(bits) + " out of range");
  if (level > 10)
    return detail::error_at_byte(name, 20, "compression level " + std::to_string(level) + " out of range");
  h.grid.bits = static_cast<int>(bits);
  h.compression_level = static_cast<int>(level);
  for (int c = 0; c < 3; ++c) h.grid.origin[c] = get_le<float>(p + 24 + 4 * c);
  h.grid.range = get_le<float>(p + 36);
  h.bounds = get_bounds(p + 40);
  if (!std::isfinite(h.grid.origin[0]) || !std::isfinite(h.grid.origin[1]) || !std::isfinite(h.grid.origin[2]) ||
      !(h.grid.range > 0) || !std::isfinite(h.grid.range) || !bounds_finite(h.bounds))
    return detail::error_at_byte(name, 24, "non-finite or empty quantization grid or bounds");
  h.chunk_count = get_le<std::uint64_t>(p + 64);
  h.vertex_count = get_le<std::uint64_t>(p + 72);
  h.triangle_count = get_le<std::uint64_t>(p + 80);
  return h;
}

// Decodes one record's Draco mesh (already checksummed) into `out`.
Status decode_chunk(Bytes stream, std::string_view name, const DracoChunkEntry& e, DracoChunk& out) {
  out.entry = e;
  const std::uint64_t at = e.offset + kRecordHeaderBytes;
  const std::string w = where(name, e.index, at);
  auto dm = detail::decode_draco(stream.subspan(at, e.draco_bytes), w);
  if (!dm) return dm.status();
  out.global_ids.clear();
  auto mesh = detail::from_draco(*dm.value(), w, &out.global_ids, nullptr);
  if (!mesh) return mesh.status();
  out.mesh = std::move(mesh.value());
  return Status::ok();
}

bool same_grid(const DracoGrid& a, const DracoGrid& b) {
  return a.bits == b.bits && a.range == b.range && a.origin[0] == b.origin[0] && a.origin[1] == b.origin[1] &&
         a.origin[2] == b.origin[2];
}

}  // namespace pare::io::pdrc
