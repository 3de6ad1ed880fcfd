#include "pare/partition/store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <mutex>

#include "pare/core/errno_text.h"
#include "pare/core/temp_files.h"
#include "pare/core/release.h"

namespace pare::partition {

Status TriangleStore::append(const std::shared_ptr<const SortedBlock>& block) {
  std::uint64_t from = 0;
  for (std::size_t c = 0; c < block->end.size(); ++c) {
    const std::uint64_t to = block->end[c];
    if (to > from)
      PARE_RETURN_IF_ERROR(append(ChunkId(c), std::span<const VertexIndex>(&block->ids[3 * from], 3 * (to - from))));
    from = to;
  }
  return Status::ok();
}

namespace {

// note: each append is kept as it came, a block whole and shared by its
// chunks until the last of them is dropped, and a load joins the parts. A
// vector per chunk grown append by append copied its triangles again at
// every doubling, and copying a block's parts out of it touched as many
// fresh pages (small ones: the parts are small): 0.23-0.27 s of an
// 8.2M-triangle scalp's read, the part the reader waited on. A block lives
// until its last chunk is dropped: a pass that loads its chunks one by one
// holds the input's triangles until its last chunk loads.
class MemoryStore final : public TriangleStore {
 public:
  explicit MemoryStore(std::uint32_t chunks) : parts_(chunks), counts_(chunks, 0), verts_(chunks) {}
  Status append(ChunkId c, std::span<const VertexIndex> t) override {
    auto block = std::make_shared<SortedBlock>();
    block->ids.assign(t.begin(), t.end());
    parts_[c].push_back({std::move(block), 0, t.size()});
    counts_[c] += t.size();
    return Status::ok();
  }
  Status append(const std::shared_ptr<const SortedBlock>& block) override {
    std::uint64_t from = 0;
    for (std::size_t c = 0; c < block->end.size() && c < parts_.size(); ++c) {
      const std::uint64_t to = block->end[c];
      if (to > from) {
        parts_[c].push_back({block, 3 * from, 3 * to});
        counts_[c] += 3 * (to - from);
      }
      from = to;
    }
    return Status::ok();
  }
  Status seal() override { return Status::ok(); }
  Status load(ChunkId c, std::vector<VertexIndex>& out) const override {
    out.clear();
    out.reserve(counts_[c]);
    for (const Part& p : parts_[c])
      out.insert(out.end(), p.block->ids.begin() + std::ptrdiff_t(p.begin),
                 p.block->ids.begin() + std::ptrdiff_t(p.end));
    return Status::ok();
  }
  std::uint64_t triangles(ChunkId c) const override { return counts_[c] / 3; }
  std::uint32_t chunk_count() const override { return std::uint32_t(parts_.size()); }
  void drop(ChunkId c) override {
    release(parts_[c]);
    counts_[c] = 0;
    verts_[c] = {};
  }
  Status put_vertices(ChunkId c, const ChunkVertices& v) override {
    verts_[c] = v;
    return Status::ok();
  }
  Status load_vertices(ChunkId c, ChunkVertices& out) const override {
    out = verts_[c];
    return Status::ok();
  }

 private:
  struct Part {
    std::shared_ptr<const SortedBlock> block;
    std::size_t begin, end;  // ids
  };
  std::vector<std::vector<Part>> parts_;  // per chunk, its appends
  std::vector<std::uint64_t> counts_;     // per chunk, the ids appended
  std::vector<ChunkVertices> verts_;
};

// One spill file; each chunk's triangles are a list of extents in it, written
// as the chunk's buffer fills, so the number of chunks never meets the limit
// on open files.
class DiskStore final : public TriangleStore {
 public:
  ~DiskStore() override {
    if (fd_ >= 0) ::close(fd_);
    if (!file_.empty()) (void)::unlink(file_.c_str());
    if (!dir_.empty()) (void)::rmdir(dir_.c_str());
    file_registration_.release();
    dir_registration_.release();
  }

  Status open(std::uint32_t chunks, const std::string& parent) {
    // Named and registered before mkdir and open, so a terminating signal at
    // any moment finds them (mkdtemp would pick the name only as it creates it).
    const std::string base = (parent.empty() ? std::string("/tmp") : parent) + "/pare-spill-";
    for (int attempt = 0; attempt < 100 && dir_.empty(); ++attempt) {
      std::string d = base + unique_temp_suffix();
      dir_registration_ = TempRegistration(d, TempKind::Directory);
      if (::mkdir(d.c_str(), 0700) == 0) {
        dir_ = std::move(d);
        break;
      }
      const int err = errno;
      dir_registration_.release();
      if (err != EEXIST) return Status(ErrorCode::IoError, d + ": cannot make a spill directory: " + errno_text(err));
    }
    if (dir_.empty()) return Status(ErrorCode::IoError, base + "*: cannot find a free spill directory name");
    file_ = dir_ + "/triangles.bin";
    file_registration_ = TempRegistration(file_, TempKind::File);
    fd_ = ::open(file_.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd_ < 0) return io_error("cannot create", errno);
    buffers_.resize(chunks);
    extents_.resize(chunks);
    vertices_.resize(chunks);
    counts_.assign(chunks, 0);
    return Status::ok();
  }

  // note: an append larger than the buffer is written as it comes (after
  // what is buffered), so no buffer grows past kBufferIds: a buffer that
  // took one big append would keep its capacity for the rest of the job.
  Status append(ChunkId c, std::span<const VertexIndex> t) override {
    std::vector<VertexIndex>& b = buffers_[c];
    counts_[c] += t.size() / 3;
    if (b.size() + t.size() > kBufferIds) {
      PARE_RETURN_IF_ERROR(flush(c));
      if (t.size() >= kBufferIds) return write_extent(c, t);
    }
    if (b.capacity() < kBufferIds) b.reserve(kBufferIds);
    b.insert(b.end(), t.begin(), t.end());
    if (b.size() >= kBufferIds) return flush(c);
    return Status::ok();
  }
  Status seal() override {
    for (std::uint32_t c = 0; c < buffers_.size(); ++c) PARE_RETURN_IF_ERROR(flush(c));
    release(buffers_);
    return Status::ok();
  }
  Status load(ChunkId c, std::vector<VertexIndex>& out) const override {
    out.resize(3 * counts_[c]);
    auto* dst = reinterpret_cast<char*>(out.data());
    for (const Extent& e : extents_[c]) {
      PARE_RETURN_IF_ERROR(read_at(e.offset, dst, e.bytes));
      dst += e.bytes;
    }
    return Status::ok();
  }
  std::uint64_t triangles(ChunkId c) const override { return counts_[c]; }
  std::uint32_t chunk_count() const override { return std::uint32_t(counts_.size()); }
  void drop(ChunkId c) override {
    release(extents_[c]);
    vertices_[c] = {};
  }
  std::uint64_t disk_bytes() const override { return end_; }

  // One record per chunk: the ids, then the positions, then the attributes,
  // each written from and read into its own array.
  Status put_vertices(ChunkId c, const ChunkVertices& v) override {
    const std::size_t n = v.ids.size();
    if (n == 0) return Status::ok();  // an empty chunk: nothing to load back
    const std::size_t bytes = 16 * n + v.attributes.size();
    std::uint64_t at;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      at = end_;
      end_ += bytes;
    }
    PARE_RETURN_IF_ERROR(write_at(at, reinterpret_cast<const char*>(v.ids.data()), 4 * n));
    PARE_RETURN_IF_ERROR(write_at(at + 4 * n, reinterpret_cast<const char*>(v.positions.data()), 12 * n));
    PARE_RETURN_IF_ERROR(write_at(at + 16 * n, reinterpret_cast<const char*>(v.attributes.data()), v.attributes.size()));
    vertices_[c] = {at, bytes, n};
    return Status::ok();
  }
  Status load_vertices(ChunkId c, ChunkVertices& out) const override {
    const VertexRecord& r = vertices_[c];
    out.ids.resize(r.count);
    out.positions.resize(3 * r.count);
    out.attributes.resize(r.bytes - 16 * r.count);
    PARE_RETURN_IF_ERROR(read_at(r.offset, reinterpret_cast<char*>(out.ids.data()), 4 * r.count));
    PARE_RETURN_IF_ERROR(read_at(r.offset + 4 * r.count, reinterpret_cast<char*>(out.positions.data()), 12 * r.count));
    PARE_RETURN_IF_ERROR(
        read_at(r.offset + 16 * r.count, reinterpret_cast<char*>(out.attributes.data()), out.attributes.size()));
    return Status::ok();
  }

 private:
  static constexpr std::size_t kBufferIds = 3 * 4096;  // 48 KiB per chunk
  struct Extent {
    std::uint64_t offset, bytes;
  };
  struct VertexRecord {
    std::uint64_t offset = 0, bytes = 0, count = 0;
  };

  Status io_error(const char* what, int err) const {
    return Status(ErrorCode::IoError, "spill file " + file_ + ": " + what + ": " + errno_text(err));
  }
  Status write_at(std::uint64_t offset, const char* src, std::size_t bytes) const {
    std::size_t done = 0;
    while (done < bytes) {
      const ssize_t n = ::pwrite(fd_, src + done, bytes - done, off_t(offset + done));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return io_error("cannot write", n < 0 ? errno : ENOSPC);
      done += std::size_t(n);
    }
    return Status::ok();
  }
  Status read_at(std::uint64_t offset, char* dst, std::size_t bytes) const {
    std::size_t done = 0;
    while (done < bytes) {
      const ssize_t n = ::pread(fd_, dst + done, bytes - done, off_t(offset + done));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return io_error("cannot read back", n < 0 ? errno : EIO);
      done += std::size_t(n);
    }
    return Status::ok();
  }
  Status write_extent(std::uint32_t c, std::span<const VertexIndex> ids) {
    const std::size_t bytes = ids.size() * sizeof(VertexIndex);
    PARE_RETURN_IF_ERROR(write_at(end_, reinterpret_cast<const char*>(ids.data()), bytes));
    extents_[c].push_back({end_, bytes});
    end_ += bytes;
    return Status::ok();
  }
  Status flush(std::uint32_t c) {
    std::vector<VertexIndex>& b = buffers_[c];
    if (b.empty()) return Status::ok();
    PARE_RETURN_IF_ERROR(write_extent(c, b));
    b.clear();
    return Status::ok();
  }

  std::string dir_, file_;
  TempRegistration dir_registration_, file_registration_;  // removed by a terminating signal
  int fd_ = -1;
  std::uint64_t end_ = 0;
  std::vector<std::vector<VertexIndex>> buffers_;
  std::vector<std::vector<Extent>> extents_;
  std::vector<std::uint64_t> counts_;
  std::vector<VertexRecord> vertices_;
  std::mutex mutex_;  // guards end_ while chunks put their vertices at once
};

}  // namespace

std::unique_ptr<TriangleStore> memory_store(std::uint32_t chunks) { return std::make_unique<MemoryStore>(chunks); }

Result<std::unique_ptr<TriangleStore>> disk_store(std::uint32_t chunks, const std::string& parent) {
  auto s = std::make_unique<DiskStore>();
  PARE_RETURN_IF_ERROR(s->open(chunks, parent));
  return std::unique_ptr<TriangleStore>(std::move(s));
}

}  // namespace pare::partition
