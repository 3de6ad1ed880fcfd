// The chunked Draco stream's writer: records appended in chunk order as they
// are encoded (in parallel), then the trailer. Format: draco_stream_format.h.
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
#include <utility>

#include "atomic_file.h"
#include "draco_internal.h"
#include "draco_stream_format.h"
#include "pare/core/errno_text.h"
#include "pare/core/kd_split.h"

namespace pare::io {
namespace {

using namespace pdrc;

// ---- sinks -------------------------------------------------------------------

class FdSink final : public detail::ByteSink {
 public:
  FdSink(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  Status write(std::string_view bytes) override {
    if (const int err = detail::write_fully(fd_, bytes))
      return Status(ErrorCode::IoError, name_ + ": write failed: " + errno_text(err));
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
    if (status.is_ok()) status = std::move(s);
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

Status write_draco_stream_for(const Mesh& mesh, const std::string& path, const WriteOptions& options,
                              std::string* memory) {
  DracoStreamOptions o;
  o.bounds = grid_bounds_for(mesh, options);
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
