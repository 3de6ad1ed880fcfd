// Format dispatch, whole-file reads, the pre-write mesh check and the helpers
// every format shares.
#include "pare/io/mesh_io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <new>

#include "atomic_file.h"
#include "draco_internal.h"
#include "io_common.h"
#include "pare/core/errno_text.h"

namespace pare::io {
namespace detail {

std::string quoted(std::string_view token) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = "'";
  const std::size_t n = std::min<std::size_t>(token.size(), 40);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f && c != '\'') {
      out.push_back(static_cast<char>(c));
    } else {
      out.append("\\x").push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 15]);
    }
  }
  if (token.size() > n) out.append("...");
  out.push_back('\'');
  return out;
}

void put_scalar_text(OutBuffer& out, const std::byte* p, ScalarType type) {
  switch (type) {
    case ScalarType::Float32: out.put_float(load<float>(p)); return;
    case ScalarType::Float64: out.put_double(load<double>(p)); return;
    default: out.put_int(scalar_as_int(p, type)); return;
  }
}

void advise_huge_pages(void* p, std::size_t bytes) {
  const auto b = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t lo = (b + kHugePageBytes - 1) & ~(std::uintptr_t{kHugePageBytes} - 1);
  const std::uintptr_t hi = (b + bytes) & ~(std::uintptr_t{kHugePageBytes} - 1);
  if (hi > lo) (void)::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
}

const VertexAttribute* find_attribute(const Mesh& mesh, AttributeSemantic semantic) {
  for (const VertexAttribute& a : mesh.attributes)
    if (a.semantic == semantic) return &a;
  return nullptr;
}

}  // namespace detail

namespace {

using detail::Bytes;

char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

Status io_error(const std::string& path, std::string_view what, int err) {
  std::string m = path;
  m.append(": ").append(what).append(": ").append(errno_text(err));
  return Status(ErrorCode::IoError, std::move(m));
}

// A file's bytes. Not a std::vector: value-initialising hundreds of megabytes
// before overwriting them would cost as much as the read itself.
class FileBytes {
 public:
  // Room for `cap` bytes, keeping the first size() bytes.
  bool reserve(std::size_t cap) {
    std::unique_ptr<std::byte[]> p(new (std::nothrow) std::byte[cap]);
    if (!p) return false;
    // note: a large new[] is usually a fresh mapping (glibc mmaps big blocks),
    // not yet touched; advised for huge pages it takes one fault per 2 MiB
    // instead of one per 4 KiB, which on a VM whose memory the host backs lazily
    // is most of the cost of reading a big file.
    if (cap >= 2 * detail::kHugePageBytes) detail::advise_huge_pages(p.get(), cap);
    if (size_ > 0) std::memcpy(p.get(), data_.get(), size_);
    data_ = std::move(p);
    cap_ = cap;
    return true;
  }
  std::byte* data() const { return data_.get(); }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return cap_; }
  void grow(std::size_t n) { size_ += n; }

 private:
  std::unique_ptr<std::byte[]> data_;
  std::size_t size_ = 0;
  std::size_t cap_ = 0;
};

Result<FileBytes> read_whole_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return io_error(path, "cannot open", errno);
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};

  struct stat st {};
  if (::fstat(fd, &st) != 0) return io_error(path, "cannot stat", errno);
  if (S_ISDIR(st.st_mode)) return io_error(path, "cannot read", EISDIR);

  FileBytes out;
  // One byte more than the size, so a file that grew shows up as a full buffer.
  const std::size_t first = S_ISREG(st.st_mode) ? static_cast<std::size_t>(st.st_size) + 1 : std::size_t{1} << 20;
  if (!out.reserve(first)) return io_error(path, "cannot allocate a read buffer", ENOMEM);
  for (;;) {
    if (out.size() == out.capacity()) {
      // The file grew, or is a pipe: double the buffer.
      if (!out.reserve(2 * out.capacity())) return io_error(path, "cannot allocate a read buffer", ENOMEM);
    }
    const ssize_t n = ::read(fd, out.data() + out.size(), out.capacity() - out.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return io_error(path, "read failed", errno);
    }
    if (n == 0) break;
    out.grow(static_cast<std::size_t>(n));
  }
  return out;
}

Format sniff(Bytes bytes) {
  if (detail::looks_like_ply(bytes)) return Format::Ply;
  if (detail::looks_like_drc(bytes)) return Format::Drc;
  if (detail::looks_like_draco_stream(bytes)) return Format::DracoStream;
  if (detail::looks_like_glb(bytes)) return Format::Glb;
  if (detail::looks_like_stl(bytes)) return Format::Stl;
  return Format::Unknown;
}

Status validate_for_write(const Mesh& mesh) {
  if (mesh.positions.size() % 3 != 0)
    return Status(ErrorCode::InvalidArgument, "mesh: positions size is not a multiple of 3");
  if (mesh.triangles.size() % 3 != 0)
    return Status(ErrorCode::InvalidArgument, "mesh: triangles size is not a multiple of 3");
  const std::size_t n = mesh.vertex_count();
  if (n >= kInvalidVertex) return Status(ErrorCode::InvalidArgument, "mesh: too many vertices");
  for (std::size_t i = 0; i < mesh.positions.size(); ++i)
    if (!std::isfinite(mesh.positions[i]))
      return Status(ErrorCode::InvalidArgument,
                    "mesh: vertex " + std::to_string(i / 3) + " has a non-finite coordinate");
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
    if (mesh.triangles[i] >= n)
      return Status(ErrorCode::InvalidArgument, "mesh: triangle " + std::to_string(i / 3) + " uses vertex " +
                                                    std::to_string(mesh.triangles[i]) + " of " + std::to_string(n));
  for (const VertexAttribute& a : mesh.attributes) {
    if (a.components == 0 || scalar_size(a.type) == 0)
      return Status(ErrorCode::InvalidArgument, "mesh: attribute '" + a.name + "' has no components");
    if (a.data.size() != n * a.stride())
      return Status(ErrorCode::InvalidArgument, "mesh: attribute '" + a.name + "' holds " +
                                                    std::to_string(a.data.size()) + " bytes, expected " +
                                                    std::to_string(n * a.stride()));
    if (!a.component_names.empty() && a.component_names.size() != a.components)
      return Status(ErrorCode::InvalidArgument,
                    "mesh: attribute '" + a.name + "' has a component name count unlike its components");
  }
  return Status::ok();
}

Status encode_into(const Mesh& mesh, Format format, const WriteOptions& options, detail::OutBuffer& out) {
  switch (format) {
    case Format::Ply: return detail::encode_ply(mesh, options.encoding, out);
    case Format::Stl: return detail::encode_stl(mesh, options.encoding, out);
    case Format::Obj: return detail::encode_obj(mesh, out);
    case Format::Drc: return detail::encode_drc(mesh, options, "encode", out);
    case Format::Glb: return detail::encode_glb(mesh, options, "encode", out);
    case Format::DracoStream: {
      std::string bytes;
      PARE_RETURN_IF_ERROR(detail::write_draco_stream_for(mesh, "encode", options, &bytes));
      out.put(bytes);
      return Status::ok();
    }
    case Format::Unknown: break;
  }
  return Status(ErrorCode::InvalidArgument, "encode: unknown format");
}

}  // namespace

Format format_from_path(std::string_view path) {
  if (path == "-") return Format::DracoStream;
  const std::size_t slash = path.find_last_of('/');
  const std::string_view base = slash == std::string_view::npos ? path : path.substr(slash + 1);
  const std::size_t dot = base.rfind('.');
  if (dot == std::string_view::npos) return Format::Unknown;
  std::string ext;
  for (char c : base.substr(dot + 1)) ext.push_back(lower(c));
  if (ext == "ply") return Format::Ply;
  if (ext == "stl") return Format::Stl;
  if (ext == "obj") return Format::Obj;
  if (ext == "drc") return Format::Drc;
  if (ext == "pdrc") return Format::DracoStream;
  if (ext == "glb") return Format::Glb;
  return Format::Unknown;
}

std::string_view format_name(Format f) {
  switch (f) {
    case Format::Ply: return "PLY";
    case Format::Stl: return "STL";
    case Format::Obj: return "OBJ";
    case Format::Drc: return "Draco";
    case Format::DracoStream: return "chunked Draco stream";
    case Format::Glb: return "glTF binary";
    case Format::Unknown: break;
  }
  return "unknown";
}

Result<Mesh> read_mesh_from_memory(std::span<const std::byte> bytes, Format format, std::string_view name,
                                   ReadInfo* info) {
  ReadInfo local;
  ReadInfo& ri = info ? *info : local;
  ri = ReadInfo{};
  ri.file_bytes = bytes.size();
  if (bytes.empty()) return detail::error_at_byte(name, 0, "file is empty");
  if (format == Format::Unknown) format = sniff(bytes);
  ri.format = format;
  switch (format) {
    case Format::Ply: return detail::read_ply(bytes, name, ri);
    case Format::Stl: return detail::read_stl(bytes, name, ri);
    case Format::Obj: return detail::read_obj(bytes, name, ri);
    case Format::Drc: return detail::read_drc(bytes, name, ri);
    case Format::DracoStream: return detail::read_draco_stream(bytes, name, ri);
    case Format::Glb: return detail::read_glb(bytes, name, ri);
    case Format::Unknown: break;
  }
  return detail::error_in_file(name, "unknown mesh format (expected .ply, .stl, .obj, .drc, .pdrc or .glb)",
                               ErrorCode::Unsupported);
}

Result<Mesh> read_mesh(const std::string& path, ReadInfo* info) {
  PARE_ASSIGN_OR_RETURN(FileBytes file, read_whole_file(path));
  return read_mesh_from_memory(std::span<const std::byte>(file.data(), file.size()), format_from_path(path), path,
                               info);
}

Result<std::string> encode_mesh(const Mesh& mesh, Format format, const WriteOptions& options) {
  PARE_RETURN_IF_ERROR(validate_for_write(mesh));
  detail::OutBuffer out;
  PARE_RETURN_IF_ERROR(encode_into(mesh, format, options, out));
  return std::move(out.buf());
}

Status write_mesh(const Mesh& mesh, const std::string& path, const WriteOptions& options) {
  const Format format = format_from_path(path);
  if (format == Format::Unknown)
    return Status(ErrorCode::InvalidArgument,
                  path + ": cannot tell the format from the extension (.ply, .stl, .obj, .drc, .pdrc, .glb)");
  PARE_RETURN_IF_ERROR(validate_for_write(mesh));
  // The chunked stream writes record by record itself (to a file or stdout).
  if (format == Format::DracoStream) return detail::write_draco_stream_for(mesh, path, options, nullptr);
  if (format == Format::Stl && options.encoding == Encoding::BinaryBigEndian)
    return Status(ErrorCode::InvalidArgument, path + ": STL has no big-endian encoding");
  detail::AtomicFile file;
  PARE_RETURN_IF_ERROR(file.open(path));
  detail::OutBuffer out(&file);
  PARE_RETURN_IF_ERROR(encode_into(mesh, format, options, out));
  if (!out.flush()) return out.status();
  return file.commit();
}

Status write_file_atomically(const std::string& path, std::string_view bytes) {
  detail::AtomicFile file;
  PARE_RETURN_IF_ERROR(file.open(path));
  PARE_RETURN_IF_ERROR(file.write(bytes));
  return file.commit();
}

}  // namespace pare::io
