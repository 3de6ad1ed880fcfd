#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <limits>

#include "pare/core/errno_text.h"
#include "pare/io/volume_io.h"
#include "volume_common.h"

namespace pare::io {
namespace detail {

Status MemorySource::read(std::byte* dst, std::size_t n, std::size_t* got) {
  const std::size_t k = std::min(n, b_.size() - pos_);
  if (k) std::memcpy(dst, b_.data() + pos_, k);
  pos_ += k;
  *got = k;
  return Status::ok();
}

Result<std::unique_ptr<FileSource>> FileSource::open(const std::string& path, std::uint64_t start) {
  std::unique_ptr<FileSource> s(new FileSource());
  s->path_ = path;
  s->f_ = std::fopen(path.c_str(), "rb");
  if (!s->f_) return Status(ErrorCode::IoError, path + ": cannot open: " + errno_text(errno));
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Status(ErrorCode::IoError, path + ": cannot stat: " + ec.message());
  s->size_ = size;
  if (start > size) return error_in_file(path, "data starts at byte " + std::to_string(start) + " past the end");
  if (start && std::fseek(s->f_, long(start), SEEK_SET) != 0)
    return Status(ErrorCode::IoError, path + ": cannot seek: " + errno_text(errno));
  s->pos_ = start;
  return s;
}

FileSource::~FileSource() {
  if (f_) std::fclose(f_);
}

Status FileSource::read(std::byte* dst, std::size_t n, std::size_t* got) {
  const std::size_t k = std::fread(dst, 1, n, f_);
  if (k < n && std::ferror(f_)) return Status(ErrorCode::IoError, path_ + ": read failed: " + errno_text(errno));
  pos_ += k;
  *got = k;
  return Status::ok();
}

struct GzipSource::Impl {
  z_stream z{};
  bool ok = false;
  bool ended = false;  // the last member ended and no more input follows
  std::vector<std::byte> inbuf = std::vector<std::byte>(1 << 16);
};

GzipSource::GzipSource(ByteSource& in, std::string name)
    : impl_(std::make_unique<Impl>()), in_(in), name_(std::move(name)) {
  // note: 15 + 32 lets zlib detect gzip or zlib framing by itself.
  impl_->ok = inflateInit2(&impl_->z, 15 + 32) == Z_OK;
}

GzipSource::~GzipSource() {
  if (impl_->ok) inflateEnd(&impl_->z);
}

std::uint64_t GzipSource::bound() const {
  const std::uint64_t pending = impl_->z.avail_in + in_.bound();
  if (impl_->ended) return 0;
  return pending > std::numeric_limits<std::uint64_t>::max() / kMaxDeflateRatio
             ? std::numeric_limits<std::uint64_t>::max()
             : pending * kMaxDeflateRatio + 64;
}

Status GzipSource::read(std::byte* dst, std::size_t n, std::size_t* got) {
  *got = 0;
  Impl& s = *impl_;
  if (!s.ok) return Status(ErrorCode::Internal, name_ + ": cannot start zlib");
  while (*got < n && !s.ended) {
    if (s.z.avail_in == 0) {
      std::size_t k = 0;
      PARE_RETURN_IF_ERROR(in_.read(s.inbuf.data(), s.inbuf.size(), &k));
      if (k == 0)
        return error_at_byte(name_, produced_ + *got,
                             "gzip data ends early (truncated file): the decompressed data stops here");
      s.z.next_in = reinterpret_cast<Bytef*>(s.inbuf.data());
      s.z.avail_in = static_cast<uInt>(k);
    }
    const std::size_t want = std::min<std::size_t>(n - *got, std::numeric_limits<uInt>::max());
    s.z.next_out = reinterpret_cast<Bytef*>(dst + *got);
    s.z.avail_out = static_cast<uInt>(want);
    const int rc = inflate(&s.z, Z_NO_FLUSH);
    *got += want - s.z.avail_out;
    if (rc == Z_STREAM_END) {
      // Another member may follow (concatenated gzip); trailing zeros are padding.
      if (s.z.avail_in == 0) {
        std::size_t k = 0;
        PARE_RETURN_IF_ERROR(in_.read(s.inbuf.data(), s.inbuf.size(), &k));
        s.z.next_in = reinterpret_cast<Bytef*>(s.inbuf.data());
        s.z.avail_in = static_cast<uInt>(k);
      }
      if (s.z.avail_in == 0 || s.z.next_in[0] != 0x1f) {
        s.ended = true;
        break;
      }
      inflateReset(&s.z);
    } else if (rc == Z_BUF_ERROR && s.z.avail_out == 0) {
      break;
    } else if (rc != Z_OK && rc != Z_BUF_ERROR) {
      return error_at_byte(name_, produced_ + *got,
                           std::string("corrupt gzip data: ") + (s.z.msg ? s.z.msg : "inflate failed"));
    }
  }
  produced_ += *got;
  return Status::ok();
}

Status read_exact(ByteSource& src, std::byte* dst, std::size_t n, std::string_view name, std::string_view what) {
  const std::uint64_t at = src.offset();
  std::size_t got = 0;
  PARE_RETURN_IF_ERROR(src.read(dst, n, &got));
  if (got < n)
    return error_at_byte(name, at + got,
                         "file ends early (truncated): " + std::string(what) + " needs " + std::to_string(n) +
                             " bytes from byte " + std::to_string(at) + ", only " + std::to_string(got) + " there");
  return Status::ok();
}

Status skip_bytes(ByteSource& src, std::uint64_t n, std::string_view name, std::string_view what) {
  std::vector<std::byte> buf(std::min<std::uint64_t>(n, 1 << 16));
  while (n) {
    const std::size_t k = std::min<std::uint64_t>(n, buf.size());
    PARE_RETURN_IF_ERROR(read_exact(src, buf.data(), k, name, what));
    n -= k;
  }
  return Status::ok();
}

Status check_claim(const ByteSource& src, std::uint64_t bytes, std::string_view name, std::string_view what) {
  if (bytes <= src.bound()) return Status::ok();
  std::string m = std::string(what) + " claims " + std::to_string(bytes) + " bytes from byte " +
                  std::to_string(src.offset()) + ", but ";
  if (src.compressed())
    m += "the compressed data left can expand to at most " + std::to_string(src.bound()) +
         " bytes (truncated or hostile header)";
  else
    m += "only " + std::to_string(src.bound()) + " bytes are left (truncated file or wrong header)";
  return error_at_byte(name, src.offset(), m);
}

bool checked_volume_bytes(const std::array<std::uint64_t, 3>& dims, std::uint64_t elem, std::uint64_t& out) {
  constexpr std::uint64_t kMax = std::uint64_t(1) << 62;
  std::uint64_t n = elem;
  for (std::uint64_t d : dims) {
    if (d == 0) {
      out = 0;
      return true;
    }
    if (n > kMax / d) return false;
    n *= d;
  }
  out = n;
  return true;
}

void swap_volume_bytes(Volume& v) {
  const std::size_t e = v.voxel_bytes();
  if (e == 1) return;
  for (std::size_t i = 0; i + e <= v.data.size(); i += e) swap_bytes_inplace(v.data.data() + i, e);
}

Status read_voxels(ByteSource& src, Volume& v, bool file_big_endian, std::string_view name) {
  std::uint64_t bytes = 0;
  if (!checked_volume_bytes(v.dims, v.voxel_bytes(), bytes))
    return error_in_file(name, "the dimensions' product overflows (hostile header)");
  if (bytes == 0) return error_in_file(name, "the volume has no voxels (a dimension is 0)");
  PARE_RETURN_IF_ERROR(check_claim(src, bytes, name, "the voxel data"));
  v.data.resize(bytes);
  PARE_RETURN_IF_ERROR(read_exact(src, v.data.data(), bytes, name, "the voxel data"));
  if (file_big_endian != (std::endian::native == std::endian::big)) swap_volume_bytes(v);
  return Status::ok();
}

}  // namespace detail

namespace {

char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

bool ends_with_ci(std::string_view s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i)
    if (lower(s[s.size() - suffix.size() + i]) != suffix[i]) return false;
  return true;
}

// Without a known extension the first bytes decide: NIfTI's sizeof_hdr (348 in
// either byte order), gzip (assumed NIfTI, the common case), NRRD's magic.
VolumeFormat sniff(detail::Bytes head) {
  if (head.size() >= 4 && std::memcmp(head.data(), "NRRD", 4) == 0) return VolumeFormat::Nrrd;
  if (detail::is_gzip(head)) return VolumeFormat::Nifti;
  if (head.size() >= 4) {
    const auto le = detail::load_endian<std::int32_t>(head.data(), std::endian::native == std::endian::big);
    const auto be = detail::load_endian<std::int32_t>(head.data(), std::endian::native == std::endian::little);
    if (le == 348 || be == 348) return VolumeFormat::Nifti;
  }
  return VolumeFormat::Unknown;
}

}  // namespace

VolumeFormat volume_format_from_path(std::string_view path) {
  if (ends_with_ci(path, ".nii") || ends_with_ci(path, ".nii.gz")) return VolumeFormat::Nifti;
  if (ends_with_ci(path, ".nrrd") || ends_with_ci(path, ".nhdr")) return VolumeFormat::Nrrd;
  if (is_dicom_path(path)) return VolumeFormat::Dicom;
  return VolumeFormat::Unknown;
}

Result<Volume> read_volume_from_memory(std::span<const std::byte> bytes, VolumeFormat format, std::string_view name,
                                       VolumeReadInfo* info) {
  VolumeReadInfo local;
  VolumeReadInfo& inf = info ? *info : local;
  inf = VolumeReadInfo{};
  inf.file_bytes = bytes.size();
  if (bytes.empty()) return detail::error_at_byte(name, 0, "file is empty");
  if (format == VolumeFormat::Unknown) format = sniff(bytes);
  inf.format = format;
  detail::MemorySource mem(bytes);
  if (format == VolumeFormat::Nifti) {
    if (detail::is_gzip(bytes)) {
      inf.gzip = true;
      detail::GzipSource gz(mem, std::string(name));
      return detail::parse_nifti(gz, name, inf);
    }
    return detail::parse_nifti(mem, name, inf);
  }
  if (format == VolumeFormat::Nrrd) return detail::parse_nrrd(mem, name, std::string(), inf);
  if (format == VolumeFormat::Dicom) {
    const DicomMemoryFile one{std::string(name), bytes};
    Result<Volume> v = read_dicom_from_memory({&one, 1}, name, {}, &inf.dicom);
    inf.warnings = inf.dicom.warnings;
    return v;
  }
  return detail::error_in_file(name, "not a NIfTI-1 or NRRD volume (unknown extension and no known magic)",
                               ErrorCode::Unsupported);
}

Result<Volume> read_volume(const std::string& path, VolumeReadInfo* info, const DicomReadOptions& dicom) {
  VolumeReadInfo local;
  VolumeReadInfo& inf = info ? *info : local;
  inf = VolumeReadInfo{};
  if (volume_format_from_path(path) == VolumeFormat::Dicom) {
    inf.format = VolumeFormat::Dicom;
    Result<Volume> v = read_dicom_series(path, dicom, &inf.dicom);
    inf.warnings = inf.dicom.warnings;
    if (v) inf.data_bytes = v->data.size();
    return v;
  }
  auto opened = detail::FileSource::open(path);
  if (!opened) return opened.status();
  detail::FileSource& file = *opened.value();
  inf.file_bytes = file.size();
  if (file.size() == 0) return detail::error_at_byte(path, 0, "file is empty");

  // Peek at the magic, then start over: the sources are sequential.
  std::byte head[4] = {};
  std::size_t got = 0;
  PARE_RETURN_IF_ERROR(file.read(head, sizeof head, &got));
  VolumeFormat format = volume_format_from_path(path);
  if (format == VolumeFormat::Unknown) format = sniff({head, got});
  inf.format = format;
  auto reopened = detail::FileSource::open(path);
  if (!reopened) return reopened.status();
  detail::FileSource& src = *reopened.value();

  if (format == VolumeFormat::Nifti) {
    if (detail::is_gzip({head, got})) {
      inf.gzip = true;
      detail::GzipSource gz(src, path);
      return detail::parse_nifti(gz, path, inf);
    }
    return detail::parse_nifti(src, path, inf);
  }
  if (format == VolumeFormat::Nrrd) {
    const std::string dir = std::filesystem::path(path).parent_path().string();
    return detail::parse_nrrd(src, path, dir.empty() ? std::string(".") : dir, inf);
  }
  return detail::error_in_file(path, "not a NIfTI-1 or NRRD volume (unknown extension and no known magic)",
                               ErrorCode::Unsupported);
}

}  // namespace pare::io
