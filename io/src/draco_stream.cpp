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
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_pipeline.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <numeric>
#include <optional>

#include "atomic_file.h"
#include "draco_internal.h"
#include "pare/core/errno_text.h"
#include "pare/core/kd_split.h"

namespace pare::io {
namespace {

using detail::Bytes;

// note: byte 0 is non-ASCII and bytes 5..7 are CR LF SUB, as in PNG, so a text
// mode transfer or a `type` on Windows visibly breaks the magic.
constexpr char kMagic[8] = {'\x89', 'P', 'D', 'R', 'C', '\r', '\n', '\x1a'};
constexpr char kChunkTag[4] = {'C', 'H', 'N', 'K'};
constexpr char kTrailerTag[4] = {'T', 'E', 'N', 'D'};
constexpr char kEndMagic[8] = {'P', 'D', 'R', 'C', '-', 'E', 'N', 'D'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeaderBytes = 96;
constexpr std::size_t kRecordHeaderBytes = 56;
constexpr std::size_t kTrailerFixedBytes = 24;        // before the offsets
constexpr std::size_t kTrailerTailBytes = 4 + 8 + 8;  // crc, trailer offset, end magic

// ---- little-endian fields --------------------------------------------------

using bytes::append_le;

template <typename T>
T get_le(const std::byte* p) {
  return bytes::load_le<T>(p);
}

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

// ---- sinks -------------------------------------------------------------------

class FdSink final : public detail::ByteSink {
 public:
  FdSink(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  Status write(std::string_view bytes) override {
    const char* p = bytes.data();
    std::size_t left = bytes.size();
    while (left > 0) {
      const ssize_t n = ::write(fd_, p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        return Status(ErrorCode::IoError, name_ + ": write failed: " + errno_text(errno));
      }
      p += n;
      left -= static_cast<std::size_t>(n);
    }
    return Status::ok();
  }

 private:
  int fd_;
  std::string name_;
};

class StringSink final : public detail::ByteSink {
 public:
  explicit StringSink(std::string* out) : out_(out) {}
  Status write(std::string_view bytes) override {
    out_->append(bytes);
    return Status::ok();
  }

 private:
  std::string* out_;
};

bool same_grid(const DracoGrid& a, const DracoGrid& b) {
  return a.bits == b.bits && a.range == b.range && a.origin[0] == b.origin[0] && a.origin[1] == b.origin[1] &&
         a.origin[2] == b.origin[2];
}

}  // namespace

// ---- writer --------------------------------------------------------------------

struct DracoStreamWriter::Impl {
  std::string name;
  std::optional<detail::AtomicFile> file;
  std::unique_ptr<detail::ByteSink> sink;  // FdSink or StringSink
  detail::ByteSink* out = nullptr;
  DracoStreamOptions options;
  DracoStreamHeader header;
  std::uint64_t offset = 0;
  std::vector<std::uint64_t> offsets;
  std::uint64_t triangles = 0;
  std::uint64_t id_bound = 0;
  Status status;  // the first failure; every later call returns it
  bool open = false;
  bool finished = false;

  Status write(std::string_view bytes) {
    if (Status s = out->write(bytes); !s) return fail(s);
    offset += bytes.size();
    return Status::ok();
  }
  Status fail(Status s) {
    if (status.is_ok()) status = s;
    if (file) file->abort();
    return status;
  }
  Status start(const DracoStreamOptions& o) {
    if (Status s = detail::check_draco_options(o.quantization_bits, o.compression_level, name); !s) return fail(s);
    options = o;
    header.grid = make_draco_grid(o.bounds, o.quantization_bits);
    header.compression_level = o.compression_level;
    header.bounds = o.bounds;
    header.chunk_count = o.chunk_count;
    header.vertex_count = o.vertex_count;
    header.triangle_count = o.triangle_count;
    open = true;
    return write(encode_header(header));
  }
};

DracoStreamWriter::DracoStreamWriter() : impl_(std::make_unique<Impl>()) {}
DracoStreamWriter::~DracoStreamWriter() = default;  // AtomicFile removes an uncommitted temporary

Status DracoStreamWriter::open(const std::string& path, const DracoStreamOptions& options) {
  if (impl_->open) return Status(ErrorCode::InvalidArgument, path + ": stream writer already open");
  impl_->name = path;
  impl_->file.emplace();
  if (Status s = impl_->file->open(path); !s) return impl_->fail(s);
  impl_->out = &*impl_->file;
  return impl_->start(options);
}

Status DracoStreamWriter::open_fd(int fd, const DracoStreamOptions& options, std::string name) {
  if (impl_->open) return Status(ErrorCode::InvalidArgument, name + ": stream writer already open");
  impl_->name = std::move(name);
  impl_->sink = std::make_unique<FdSink>(fd, impl_->name);
  impl_->out = impl_->sink.get();
  return impl_->start(options);
}

Status DracoStreamWriter::open_memory(std::string* out, const DracoStreamOptions& options) {
  if (impl_->open) return Status(ErrorCode::InvalidArgument, "memory: stream writer already open");
  impl_->name = "memory";
  impl_->sink = std::make_unique<StringSink>(out);
  impl_->out = impl_->sink.get();
  return impl_->start(options);
}

const DracoGrid& DracoStreamWriter::grid() const { return impl_->header.grid; }
int DracoStreamWriter::compression_level() const { return impl_->header.compression_level; }
std::uint64_t DracoStreamWriter::chunks_written() const { return impl_->offsets.size(); }

Status DracoStreamWriter::write_chunk(const Mesh& chunk, std::span<const VertexIndex> global_vertex_ids) {
  if (!impl_->status.is_ok()) return impl_->status;
  auto encoded = encode_draco_chunk(chunk, global_vertex_ids, impl_->header.grid, impl_->header.compression_level);
  if (!encoded) return impl_->fail(encoded.status());
  return write_encoded(encoded.value());
}

Status DracoStreamWriter::write_encoded(const EncodedChunk& chunk) {
  Impl& m = *impl_;
  if (!m.status.is_ok()) return m.status;
  if (!m.open || m.finished) return Status(ErrorCode::InvalidArgument, m.name + ": stream writer is not open");
  if (!same_grid(chunk.grid, m.header.grid))
    return m.fail(
        Status(ErrorCode::InvalidArgument, where(m.name, static_cast<std::uint32_t>(m.offsets.size()), m.offset) +
                                               ": chunk was encoded on another quantization grid"));
  if (m.offsets.size() >= 0xFFFFFFFFu) return m.fail(Status(ErrorCode::InvalidArgument, m.name + ": too many chunks"));
  std::string rec(kChunkTag, sizeof kChunkTag);
  append_le<std::uint32_t>(rec, static_cast<std::uint32_t>(m.offsets.size()));
  append_le<std::uint64_t>(rec, chunk.draco.size());
  append_le<std::uint32_t>(rec, chunk.vertices);
  append_le<std::uint32_t>(rec, chunk.triangles);
  put_bounds(rec, chunk.bounds.empty ? Bounds{} : chunk.bounds);
  append_le<std::uint32_t>(rec, crc_of(chunk.draco));
  append_le<std::uint32_t>(rec, crc_of(rec));
  m.offsets.push_back(m.offset);
  PARE_RETURN_IF_ERROR(m.write(rec));
  PARE_RETURN_IF_ERROR(m.write(chunk.draco));
  m.triangles += chunk.triangles;
  if (chunk.vertices > 0) m.id_bound = std::max<std::uint64_t>(m.id_bound, std::uint64_t{chunk.max_global_id} + 1);
  return Status::ok();
}

Status DracoStreamWriter::finish() {
  Impl& m = *impl_;
  if (!m.status.is_ok()) return m.status;
  if (!m.open || m.finished) return Status(ErrorCode::InvalidArgument, m.name + ": stream writer is not open");
  const std::uint64_t chunks = m.offsets.size();
  if (m.header.chunk_count != kUnknownCount && m.header.chunk_count != chunks)
    return m.fail(Status(ErrorCode::Internal, m.name + ": header declared " + std::to_string(m.header.chunk_count) +
                                                  " chunks, " + std::to_string(chunks) + " were written"));
  if (m.header.triangle_count != kUnknownCount && m.header.triangle_count != m.triangles)
    return m.fail(Status(ErrorCode::Internal, m.name + ": header declared " + std::to_string(m.header.triangle_count) +
                                                  " triangles, " + std::to_string(m.triangles) + " were written"));
  const std::uint64_t trailer_offset = m.offset;
  std::string t(kTrailerTag, sizeof kTrailerTag);
  append_le<std::uint32_t>(t, static_cast<std::uint32_t>(chunks));
  append_le<std::uint64_t>(t, m.triangles);
  append_le<std::uint64_t>(t, m.id_bound);
  for (std::uint64_t o : m.offsets) append_le<std::uint64_t>(t, o);
  append_le<std::uint32_t>(t, crc_of(t));
  append_le<std::uint64_t>(t, trailer_offset);
  t.append(kEndMagic, sizeof kEndMagic);
  PARE_RETURN_IF_ERROR(m.write(t));
  if (m.file)
    if (Status s = m.file->commit(); !s) return m.fail(s);
  m.finished = true;
  return Status::ok();
}

Result<EncodedChunk> encode_draco_chunk(const Mesh& chunk, std::span<const VertexIndex> global_vertex_ids,
                                        const DracoGrid& grid, int compression_level) {
  if (chunk.vertex_count() >= kInvalidVertex || chunk.triangle_count() >= kInvalidVertex)
    return Status(ErrorCode::InvalidArgument, "chunk: too large for one record");
  if (global_vertex_ids.size() != chunk.vertex_count())
    return Status(ErrorCode::InvalidArgument, "chunk: " + std::to_string(global_vertex_ids.size()) +
                                                  " global ids for " + std::to_string(chunk.vertex_count()) +
                                                  " vertices");
  detail::DracoEncodeParams params;
  params.grid = grid;
  params.compression_level = compression_level;
  params.global_ids = global_vertex_ids;
  auto bytes = detail::encode_draco(chunk, params, "chunk");
  if (!bytes) return bytes.status();
  EncodedChunk e;
  e.draco = std::move(bytes.value());
  e.vertices = static_cast<std::uint32_t>(chunk.vertex_count());
  e.triangles = static_cast<std::uint32_t>(chunk.triangle_count());
  e.bounds = compute_bounds(chunk.positions);
  e.grid = grid;
  for (VertexIndex id : global_vertex_ids) e.max_global_id = std::max(e.max_global_id, id);
  return e;
}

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

namespace {

// A balanced k-d split of the triangles by centroid: each leaf is one chunk.
// Ties break on the triangle index, so the plan is the same on every platform.
void kd_split(std::vector<std::uint32_t>& tris, std::size_t b, std::size_t e, const std::vector<float>& centroid,
              std::size_t leaf_size, std::vector<std::pair<std::size_t, std::size_t>>& leaves) {
  if (e - b <= leaf_size) {
    leaves.emplace_back(b, e);
    return;
  }
  const std::size_t mid = b + (e - b) / 2;
  kd_split_longest_axis(tris, b, e, mid, centroid);
  kd_split(tris, b, mid, centroid, leaf_size, leaves);
  kd_split(tris, mid, e, centroid, leaf_size, leaves);
}

// The chunk of `mesh` made of triangles tris[b, e): its vertices in ascending
// global index, which is also their id.
void cut_chunk(const Mesh& mesh, const std::uint32_t* tris, std::size_t count, Mesh& chunk,
               std::vector<VertexIndex>& ids) {
  std::vector<VertexIndex> corners;
  corners.reserve(3 * count);
  for (std::size_t i = 0; i < count; ++i)
    for (int c = 0; c < 3; ++c) corners.push_back(mesh.triangles[3 * std::size_t{tris[i]} + c]);
  ids = corners;
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  chunk = sub_mesh(mesh, ids, corners);
}

}  // namespace

Status write_draco_stream(const Mesh& mesh, DracoStreamWriter& writer, std::size_t chunk_triangles,
                          std::span<const VertexIndex> global_ids) {
  if (chunk_triangles == 0) chunk_triangles = kDefaultStreamChunkTriangles;
  const std::size_t f = mesh.triangle_count();
  if (f >= 0xFFFFFFFFu) return Status(ErrorCode::InvalidArgument, "mesh: too many triangles for a stream");
  if (!global_ids.empty() && global_ids.size() != mesh.vertex_count())
    return Status(ErrorCode::InvalidArgument, "mesh: one global id per vertex is needed");
  std::vector<float> centroid(3 * f);
  for (std::size_t t = 0; t < f; ++t)
    for (int c = 0; c < 3; ++c)
      centroid[3 * t + c] = (mesh.positions[3 * std::size_t{mesh.triangles[3 * t]} + c] +
                             mesh.positions[3 * std::size_t{mesh.triangles[3 * t + 1]} + c] +
                             mesh.positions[3 * std::size_t{mesh.triangles[3 * t + 2]} + c]) /
                            3.0f;
  std::vector<std::uint32_t> tris(f);
  std::iota(tris.begin(), tris.end(), 0u);
  std::vector<std::pair<std::size_t, std::size_t>> leaves;
  if (f > 0) kd_split(tris, 0, f, centroid, chunk_triangles, leaves);

  const DracoGrid grid = writer.grid();
  const int level = writer.compression_level();
  Status status;
  std::size_t next_leaf = 0;
  struct Job {
    std::size_t leaf;
    Result<EncodedChunk> result = Status(ErrorCode::Internal, "not encoded");
  };
  // note: serial in-order stages around a parallel encoder keep the file in
  // k-d order whatever the thread count, while only a few chunks are in flight.
  const std::size_t tokens = 2 * static_cast<std::size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
  tbb::parallel_pipeline(
      tokens, tbb::make_filter<void, Job*>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) -> Job* {
                if (next_leaf == leaves.size() || !status.is_ok()) {
                  fc.stop();
                  return nullptr;
                }
                return new Job{next_leaf++};
              }) & tbb::make_filter<Job*, Job*>(tbb::filter_mode::parallel, [&](Job* job) {
                Mesh chunk;
                std::vector<VertexIndex> ids;
                const auto [b, e] = leaves[job->leaf];
                cut_chunk(mesh, tris.data() + b, e - b, chunk, ids);
                if (!global_ids.empty())
                  for (VertexIndex& id : ids) id = global_ids[id];
                job->result = encode_draco_chunk(chunk, ids, grid, level);
                return job;
              }) & tbb::make_filter<Job*, void>(tbb::filter_mode::serial_in_order, [&](Job* job) {
                std::unique_ptr<Job> owned(job);
                if (!status.is_ok()) return;
                if (!job->result)
                  status = job->result.status();
                else
                  status = writer.write_encoded(job->result.value());
              }));
  return status;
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

Status write_draco_stream_for(const Mesh& mesh, const std::string& path, const WriteOptions& options,
                              std::string* memory) {
  DracoStreamOptions o;
  o.bounds = compute_bounds(mesh.positions);
  o.quantization_bits = options.quantization_bits;
  o.compression_level = options.compression_level;
  // The header's totals: chunks as write_draco_stream will cut them, triangles, referenced vertices.
  const std::size_t f = mesh.triangle_count();
  std::uint64_t chunks = 0;
  if (f > 0) {
    std::vector<std::size_t> stack{f};
    while (!stack.empty()) {
      const std::size_t n = stack.back();
      stack.pop_back();
      if (n <= kDefaultStreamChunkTriangles) {
        ++chunks;
      } else {
        stack.push_back(n / 2);
        stack.push_back(n - n / 2);
      }
    }
  }
  std::vector<std::uint8_t> used(mesh.vertex_count(), 0);
  for (VertexIndex v : mesh.triangles) used[v] = 1;
  o.chunk_count = chunks;
  o.triangle_count = f;
  o.vertex_count = static_cast<std::uint64_t>(std::count(used.begin(), used.end(), std::uint8_t{1}));
  DracoStreamWriter writer;
  Status s = memory ? writer.open_memory(memory, o) : path == "-" ? writer.open_fd(1, o) : writer.open(path, o);
  if (!s) return s;
  PARE_RETURN_IF_ERROR(write_draco_stream(mesh, writer, kDefaultStreamChunkTriangles));
  return writer.finish();
}

}  // namespace detail
}  // namespace pare::io
