// The chunked Draco stream's reader: the header, the records in order (or
// the table alone), and the chunks welded back into one mesh by global id.
// Format: draco_stream_format.h.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <numeric>
#include <optional>

#include "atomic_file.h"
#include "draco_internal.h"
#include "draco_stream_format.h"
#include "pare/core/errno_text.h"

namespace pare::io {

using namespace pdrc;

// ---- reader --------------------------------------------------------------------

Result<DracoStreamReader> DracoStreamReader::open(std::span<const std::byte> bytes, std::string name) {
  auto h = parse_header(bytes, name);
  if (!h) return h.status();
  DracoStreamReader r;
  r.bytes_ = bytes;
  r.name_ = std::move(name);
  r.header_ = h.value();
  r.offset_ = kHeaderBytes;
  return r;
}

Result<bool> DracoStreamReader::next(DracoChunk& out, bool decode) {
  if (!failed_.is_ok()) return failed_;
  if (done_) return false;
  auto fail = [&](std::string_view what) -> Status {
    failed_ = stream_error(name_, next_index_, offset_, what);
    return failed_;
  };
  const std::uint64_t size = bytes_.size();
  const std::uint64_t left = size - offset_;
  if (left < 4) return fail("the stream ends without a trailer (truncated)");
  const std::byte* p = bytes_.data() + offset_;
  if (std::memcmp(p, kChunkTag, 4) == 0) {
    if (left < kRecordHeaderBytes)
      return fail("truncated record header: " + std::to_string(left) + " of " + std::to_string(kRecordHeaderBytes) +
                  " bytes");
    if (crc_of(p, kRecordHeaderBytes - 4) != get_le<std::uint32_t>(p + kRecordHeaderBytes - 4))
      return fail("record header checksum mismatch (corrupted)");
    DracoChunkEntry e;
    e.index = get_le<std::uint32_t>(p + 4);
    e.offset = offset_;
    e.draco_bytes = get_le<std::uint64_t>(p + 8);
    e.vertices = get_le<std::uint32_t>(p + 16);
    e.triangles = get_le<std::uint32_t>(p + 20);
    e.bounds = get_bounds(p + 24);
    if (e.index != next_index_) return fail("record says it is chunk " + std::to_string(e.index));
    if (!bounds_finite(e.bounds)) return fail("non-finite chunk bounds");
    if (e.draco_bytes > left - kRecordHeaderBytes)
      return fail("the record needs " + std::to_string(e.draco_bytes) + " bytes of Draco data, " +
                  std::to_string(left - kRecordHeaderBytes) + " remain (truncated)");
    const std::byte* payload = p + kRecordHeaderBytes;
    if (crc_of(payload, e.draco_bytes) != get_le<std::uint32_t>(p + 48))
      return fail("Draco data checksum mismatch (corrupted)");
    if (decode) {
      if (Status s = decode_chunk(bytes_, name_, e, out); !s) {
        failed_ = s;
        return s;
      }
    } else {
      out.entry = e;
      out.mesh = Mesh{};
      out.global_ids.clear();
    }
    offsets_.push_back(offset_);
    offset_ += kRecordHeaderBytes + e.draco_bytes;
    ++next_index_;
    return true;
  }
  if (std::memcmp(p, kTrailerTag, 4) != 0)
    return fail("expected a chunk record or the trailer, found " +
                detail::quoted(std::string_view(reinterpret_cast<const char*>(p), 4)));
  // The trailer: totals and offsets must agree with the records just read.
  if (left < kTrailerFixedBytes + kTrailerTailBytes) return fail("truncated trailer");
  const std::uint32_t chunks = get_le<std::uint32_t>(p + 4);
  const std::uint64_t want = kTrailerFixedBytes + 8 * std::uint64_t{chunks} + kTrailerTailBytes;
  if (left < want) return fail("truncated trailer");
  if (left > want) return fail(std::to_string(left - want) + " bytes after the trailer");
  const std::size_t body = kTrailerFixedBytes + 8 * std::size_t{chunks};
  if (crc_of(p, body) != get_le<std::uint32_t>(p + body)) return fail("trailer checksum mismatch (corrupted)");
  if (chunks != next_index_)
    return fail("the trailer lists " + std::to_string(chunks) + " chunks, the stream holds " +
                std::to_string(next_index_));
  for (std::uint32_t i = 0; i < chunks; ++i)
    if (get_le<std::uint64_t>(p + kTrailerFixedBytes + 8 * i) != offsets_[i])
      return fail("the trailer's offset of chunk " + std::to_string(i) + " disagrees with the stream");
  if (get_le<std::uint64_t>(p + body + 4) != offset_) return fail("the trailer's own offset is wrong");
  if (std::memcmp(p + body + 12, kEndMagic, sizeof kEndMagic) != 0) return fail("bad end magic");
  const std::uint64_t triangles = get_le<std::uint64_t>(p + 8);
  if (header_.chunk_count != kUnknownCount && header_.chunk_count != chunks)
    return fail("the header declared " + std::to_string(header_.chunk_count) + " chunks");
  if (header_.triangle_count != kUnknownCount && header_.triangle_count != triangles)
    return fail("the header declared " + std::to_string(header_.triangle_count) + " triangles, the trailer " +
                std::to_string(triangles));
  header_.chunk_count = chunks;
  header_.triangle_count = triangles;
  done_ = true;
  return false;
}

Result<DracoStreamTable> read_draco_stream_table(std::span<const std::byte> bytes, std::string_view name) {
  auto reader = DracoStreamReader::open(bytes, std::string(name));
  if (!reader) return reader.status();
  DracoStreamTable t;
  t.stream_bytes = bytes.size();
  DracoChunk chunk;
  for (;;) {
    auto more = reader->next(chunk, false);
    if (!more) {
      t.error = more.status();
      break;
    }
    if (!more.value()) {
      t.complete = true;
      break;
    }
    t.chunks.push_back(chunk.entry);
  }
  t.header = reader->header();
  return t;
}

Result<DracoStreamTable> read_draco_stream_table(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Status(ErrorCode::IoError, path + ": cannot open: " + errno_text(errno));
  std::string bytes;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      return Status(ErrorCode::IoError, path + ": read failed: " + errno_text(err));
    }
    if (n == 0) break;
    bytes.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return read_draco_stream_table(detail::Bytes(reinterpret_cast<const std::byte*>(bytes.data()), bytes.size()), path);
}

Result<Mesh> weld_draco_chunks(std::span<const DracoChunk> chunks, std::string_view name) {
  Mesh out;
  if (chunks.empty()) return out;
  const Mesh& first = chunks[0].mesh;
  for (const DracoChunk& c : chunks) {
    bool same = c.mesh.attributes.size() == first.attributes.size();
    for (std::size_t i = 0; same && i < first.attributes.size(); ++i) {
      const VertexAttribute& a = c.mesh.attributes[i];
      const VertexAttribute& b = first.attributes[i];
      same = a.name == b.name && a.semantic == b.semantic && a.type == b.type && a.components == b.components;
    }
    if (!same) return stream_error(name, c.entry.index, c.entry.offset, "its attributes differ from chunk 0's");
    if (c.global_ids.size() != c.mesh.vertex_count())
      return stream_error(name, c.entry.index, c.entry.offset, "global ids do not match the vertices");
  }
  std::vector<VertexIndex> ids;
  std::size_t total = 0;
  for (const DracoChunk& c : chunks) total += c.global_ids.size();
  detail::reserve_for_fill(ids, total);
  for (const DracoChunk& c : chunks) ids.insert(ids.end(), c.global_ids.begin(), c.global_ids.end());
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  const std::size_t n = ids.size();

  detail::resize_for_fill(out.positions, 3 * n);
  for (const VertexAttribute& a : first.attributes) {
    VertexAttribute b = a;
    b.data.clear();
    detail::resize_for_fill(b.data, n * a.stride());
    out.attributes.push_back(std::move(b));
  }
  std::vector<std::uint8_t> filled(n, 0);
  std::size_t tris = 0;
  for (const DracoChunk& c : chunks) tris += c.mesh.triangle_count();
  detail::reserve_for_fill(out.triangles, 3 * tris);
  std::vector<VertexIndex> local;
  for (const DracoChunk& c : chunks) {
    const std::size_t cn = c.mesh.vertex_count();
    local.resize(cn);
    for (std::size_t p = 0; p < cn; ++p) {
      const auto k = static_cast<VertexIndex>(std::lower_bound(ids.begin(), ids.end(), c.global_ids[p]) - ids.begin());
      local[p] = k;
      if (filled[k]) continue;
      filled[k] = 1;
      std::memcpy(&out.positions[3 * k], &c.mesh.positions[3 * p], 3 * sizeof(float));
      for (std::size_t i = 0; i < out.attributes.size(); ++i) {
        const std::size_t s = out.attributes[i].stride();
        std::memcpy(out.attributes[i].data.data() + k * s, c.mesh.attributes[i].data.data() + p * s, s);
      }
    }
    for (VertexIndex v : c.mesh.triangles) out.triangles.push_back(local[v]);
  }
  return out;
}

namespace detail {

bool looks_like_draco_stream(Bytes bytes) {
  return bytes.size() >= sizeof kMagic && std::memcmp(bytes.data(), kMagic, sizeof kMagic) == 0;
}

Result<Mesh> read_draco_stream(Bytes bytes, std::string_view name, ReadInfo& info) {
  info.binary = true;
  auto reader = DracoStreamReader::open(bytes, std::string(name));
  if (!reader) return reader.status();
  // First check every record's framing and checksum, then decode in parallel.
  std::vector<DracoChunk> chunks;
  for (;;) {
    DracoChunk c;
    auto more = reader->next(c, false);
    if (!more) return more.status();
    if (!more.value()) break;
    chunks.push_back(std::move(c));
  }
  std::vector<Status> errors(chunks.size());
  tbb::parallel_for(std::size_t{0}, chunks.size(), [&](std::size_t i) {
    const DracoChunkEntry e = chunks[i].entry;
    errors[i] = decode_chunk(bytes, name, e, chunks[i]);
  });
  for (const Status& s : errors)
    if (!s) return s;
  auto mesh = weld_draco_chunks(chunks, name);
  if (!mesh) return mesh;
  const DracoStreamHeader& h = reader->header();
  if (h.vertex_count != kUnknownCount && h.vertex_count != mesh->vertex_count())
    return error_at_byte(name, 72,
                         "the header declared " + std::to_string(h.vertex_count) + " vertices, the chunks weld to " +
                             std::to_string(mesh->vertex_count()));
  return mesh;
}

}  // namespace detail
}  // namespace pare::io
