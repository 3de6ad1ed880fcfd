#include "pare/io/mesh_stream.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "io_common.h"
#include "pare/core/errno_text.h"
#include "pare/core/release.h"

namespace pare::io {
namespace {

// A read-only private mapping of a whole regular file.
class MappedFile {
 public:
  ~MappedFile() {
    if (data_) ::munmap(data_, size_);
    if (fd_ >= 0) ::close(fd_);
  }
  // False (with errno) when the file cannot be opened or mapped; `mappable`
  // false when it is not a regular non-empty file (then read it another way).
  bool open(const std::string& path, bool& mappable) {
    mappable = false;
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) return false;
    struct stat st {};
    if (::fstat(fd_, &st) != 0) return false;
    if (!S_ISREG(st.st_mode) || st.st_size == 0) return true;
    size_ = static_cast<std::size_t>(st.st_size);
    void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (p == MAP_FAILED) {
      size_ = 0;
      return true;  // e.g. a file system without mmap: the in-core path reads it
    }
    data_ = static_cast<std::byte*>(p);
    (void)::madvise(data_, size_, MADV_SEQUENTIAL);
    mappable = true;
    return true;
  }
  // note: the pages of a file mapping count in the process's resident set
  // until dropped; dropping the parsed part keeps memory at the vertices plus
  // a block, which is the point of streaming. They stay in the page cache.
  void release_before(std::size_t offset) {
    const auto page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
    const std::size_t upto = std::min(offset, size_) / page * page;
    if (upto > released_) {
      (void)::madvise(data_ + released_, upto - released_, MADV_DONTNEED);
      released_ = upto;
    }
  }
  // A second pass from the start: its pages are dropped again as it goes.
  void restart() { released_ = 0; }
  std::span<const std::byte> bytes() const { return {data_, size_}; }

 private:
  int fd_ = -1;
  std::byte* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t released_ = 0;
};

Status hand_over(Mesh& mesh, const MeshStreamSink& sink) {
  std::vector<VertexIndex> tris = std::move(mesh.triangles);
  release(mesh.triangles);
  PARE_RETURN_IF_ERROR(sink.vertices(mesh));
  const std::size_t block = 3 * std::max<std::size_t>(1, sink.block_triangles);
  for (std::size_t i = 0; i < tris.size(); i += block) {
    const std::size_t n = std::min(block, tris.size() - i);
    PARE_RETURN_IF_ERROR(sink.triangles(std::span<const VertexIndex>(tris.data() + i, n)));
  }
  return Status::ok();
}

}  // namespace

Status stream_mesh(const std::string& path, const MeshStreamSink& sink, ReadInfo* info) {
  ReadInfo local;
  ReadInfo& ri = info ? *info : local;
  Format format = format_from_path(path);
  MappedFile file;
  bool mappable = false;
  if (!file.open(path, mappable)) return Status(ErrorCode::IoError, path + ": cannot open: " + errno_text(errno));
  if (mappable && format == Format::Unknown && detail::looks_like_ply(file.bytes())) format = Format::Ply;
  if (mappable && format == Format::Unknown && detail::looks_like_stl(file.bytes())) format = Format::Stl;
  if (!mappable || (format != Format::Ply && format != Format::Stl && format != Format::Obj)) {
    PARE_ASSIGN_OR_RETURN(Mesh m, read_mesh(path, &ri));
    if (sink.progress) sink.progress(1.0);
    return hand_over(m, sink);
  }
  ri = ReadInfo{};
  ri.format = format;
  ri.file_bytes = file.bytes().size();
  const double total = double(file.bytes().size());
  detail::PlyStream stream;
  stream.vertices = sink.vertices;
  stream.triangles = sink.triangles;
  stream.block_triangles = std::max<std::size_t>(1, sink.block_triangles);
  stream.release = [&](std::size_t offset) {
    file.release_before(offset);
    if (sink.progress) sink.progress(double(offset) / total);
  };
  if (format == Format::Stl || format == Format::Obj) {
    // Two passes over the file (check and find the vertices, then hand the
    // triangles over): progress runs to half in the first.
    int pass = 0;
    std::size_t last = 0;
    stream.release = [&](std::size_t offset) {
      if (offset < last) file.restart();
      last = offset;
      file.release_before(offset);
      if (offset >= file.bytes().size()) ++pass;
      if (sink.progress) sink.progress(std::min(1.0, 0.5 * (pass + double(offset) / total)));
    };
    const auto read = format == Format::Stl ? detail::stream_stl : detail::stream_obj;
    PARE_RETURN_IF_ERROR(read(file.bytes(), path, ri, stream));
    if (sink.progress) sink.progress(1.0);
    return Status::ok();
  }
  PARE_ASSIGN_OR_RETURN(Mesh m, detail::read_ply(file.bytes(), path, ri, &stream));
  if (sink.progress) sink.progress(1.0);
  return Status::ok();
}

}  // namespace pare::io
