#include "pare/partition/store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "pare/core/errno_text.h"
#include "pare/core/temp_files.h"

namespace pare::partition {
namespace {

class MemoryStore final : public TriangleStore {
 public:
  explicit MemoryStore(std::uint32_t chunks) : tris_(chunks) {}
  Status append(ChunkId c, std::span<const VertexIndex> t) override {
    tris_[c].insert(tris_[c].end(), t.begin(), t.end());
    return Status::ok();
  }
  Status seal() override { return Status::ok(); }
  Status load(ChunkId c, std::vector<VertexIndex>& out) const override {
    out = tris_[c];
    return Status::ok();
  }
  std::uint64_t triangles(ChunkId c) const override { return tris_[c].size() / 3; }
  std::uint32_t chunk_count() const override { return std::uint32_t(tris_.size()); }
  void drop(ChunkId c) override { tris_[c] = {}; }

 private:
  std::vector<std::vector<VertexIndex>> tris_;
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
    counts_.assign(chunks, 0);
    return Status::ok();
  }

  Status append(ChunkId c, std::span<const VertexIndex> t) override {
    std::vector<VertexIndex>& b = buffers_[c];
    b.insert(b.end(), t.begin(), t.end());
    counts_[c] += t.size() / 3;
    if (b.size() >= kBufferIds) return flush(c);
    return Status::ok();
  }
  Status seal() override {
    for (std::uint32_t c = 0; c < buffers_.size(); ++c) PARE_RETURN_IF_ERROR(flush(c));
    buffers_ = {};
    return Status::ok();
  }
  Status load(ChunkId c, std::vector<VertexIndex>& out) const override {
    out.resize(3 * counts_[c]);
    auto* dst = reinterpret_cast<char*>(out.data());
    for (const Extent& e : extents_[c]) {
      std::size_t done = 0;
      while (done < e.bytes) {
        const ssize_t n = ::pread(fd_, dst + done, e.bytes - done, off_t(e.offset + done));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return io_error("cannot read back", n < 0 ? errno : EIO);
        done += std::size_t(n);
      }
      dst += e.bytes;
    }
    return Status::ok();
  }
  std::uint64_t triangles(ChunkId c) const override { return counts_[c]; }
  std::uint32_t chunk_count() const override { return std::uint32_t(counts_.size()); }
  void drop(ChunkId c) override { extents_[c] = {}; }
  std::uint64_t disk_bytes() const override { return end_; }

 private:
  static constexpr std::size_t kBufferIds = 3 * 4096;  // 48 KiB per chunk
  struct Extent {
    std::uint64_t offset, bytes;
  };

  Status io_error(const char* what, int err) const {
    return Status(ErrorCode::IoError, "spill file " + file_ + ": " + what + ": " + errno_text(err));
  }
  Status flush(std::uint32_t c) {
    std::vector<VertexIndex>& b = buffers_[c];
    if (b.empty()) return Status::ok();
    const auto* src = reinterpret_cast<const char*>(b.data());
    const std::size_t bytes = b.size() * sizeof(VertexIndex);
    std::size_t left = bytes;
    while (left > 0) {
      const ssize_t n = ::write(fd_, src, left);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return io_error("cannot write", n < 0 ? errno : ENOSPC);
      src += n;
      left -= std::size_t(n);
    }
    extents_[c].push_back({end_, bytes});
    end_ += bytes;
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
};

}  // namespace

std::unique_ptr<TriangleStore> memory_store(std::uint32_t chunks) { return std::make_unique<MemoryStore>(chunks); }

Result<std::unique_ptr<TriangleStore>> disk_store(std::uint32_t chunks, const std::string& parent) {
  auto s = std::make_unique<DiskStore>();
  PARE_RETURN_IF_ERROR(s->open(chunks, parent));
  return std::unique_ptr<TriangleStore>(std::move(s));
}

}  // namespace pare::partition
