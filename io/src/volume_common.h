// Internal to the volume readers: sequential byte sources (memory, file, gzip)
// that know an upper bound on what they can still yield, so a header's claimed
// size is checked before anything is allocated.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "io_common.h"
#include "pare/core/status.h"
#include "pare/core/volume.h"
#include "pare/io/volume_io.h"

namespace pare::io::detail {

// Deflate cannot expand input by more than about 1032:1; with a margin for
// the gzip framing this bounds what a compressed file can really hold.
inline constexpr std::uint64_t kMaxDeflateRatio = 1032;

class ByteSource {
 public:
  virtual ~ByteSource() = default;
  // Reads up to n bytes into dst; *got < n only at the end of the data.
  virtual Status read(std::byte* dst, std::size_t n, std::size_t* got) = 0;
  // At most this many bytes can still come (exact for memory and files).
  virtual std::uint64_t bound() const = 0;
  // Bytes delivered so far: the offset in the (decompressed) stream.
  virtual std::uint64_t offset() const = 0;
  virtual bool compressed() const { return false; }
};

class MemorySource final : public ByteSource {
 public:
  explicit MemorySource(Bytes b) : b_(b) {}
  Status read(std::byte* dst, std::size_t n, std::size_t* got) override;
  std::uint64_t bound() const override { return b_.size() - pos_; }
  std::uint64_t offset() const override { return pos_; }

 private:
  Bytes b_;
  std::size_t pos_ = 0;
};

class FileSource final : public ByteSource {
 public:
  // Opens `path` (IoError naming it on failure); starts at `start`.
  static Result<std::unique_ptr<FileSource>> open(const std::string& path, std::uint64_t start = 0);
  ~FileSource() override;
  Status read(std::byte* dst, std::size_t n, std::size_t* got) override;
  std::uint64_t bound() const override { return size_ - pos_; }
  std::uint64_t offset() const override { return pos_; }
  std::uint64_t size() const { return size_; }

 private:
  FileSource() = default;
  std::FILE* f_ = nullptr;
  std::string path_;
  std::uint64_t size_ = 0, pos_ = 0;
};

// Inflates gzip (or zlib) data, concatenated members included, pulling the
// compressed bytes from another source as needed.
class GzipSource final : public ByteSource {
 public:
  GzipSource(ByteSource& in, std::string name);
  ~GzipSource() override;
  Status read(std::byte* dst, std::size_t n, std::size_t* got) override;
  std::uint64_t bound() const override;
  std::uint64_t offset() const override { return produced_; }
  bool compressed() const override { return true; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  ByteSource& in_;
  std::string name_;
  std::uint64_t produced_ = 0;
};

// The same message with another code (io_common's helpers make InvalidInput).
inline Status with_code(const Status& s, ErrorCode code) { return Status(code, s.message()); }

inline bool is_gzip(Bytes b) { return b.size() >= 2 && b[0] == std::byte{0x1f} && b[1] == std::byte{0x8b}; }

// Reads exactly n bytes or fails with a truncation error naming the offset.
Status read_exact(ByteSource& src, std::byte* dst, std::size_t n, std::string_view name, std::string_view what);

// Skips n bytes (reading through them); a truncation error if the data ends first.
Status skip_bytes(ByteSource& src, std::uint64_t n, std::string_view name, std::string_view what);

// Checks that `bytes` can come from `src` before they are allocated.
Status check_claim(const ByteSource& src, std::uint64_t bytes, std::string_view name, std::string_view what);

// dims product * element size without overflow; false if it exceeds 2^62.
bool checked_volume_bytes(const std::array<std::uint64_t, 3>& dims, std::uint64_t elem, std::uint64_t& out);

// Reverses every element's bytes of the volume's data.
void swap_volume_bytes(Volume& v);

// Fills the voxel data of `v` (dims and type set) from `src`: a bound check,
// one allocation, one read, a byte swap if the file's order is not the host's.
Status read_voxels(ByteSource& src, Volume& v, bool file_big_endian, std::string_view name);

Result<Volume> parse_nifti(ByteSource& src, std::string_view name, VolumeReadInfo& info);

// `header_dir` resolves a detached data file; empty means none allowed (memory).
// `src` continues right after the header's bytes when the data is attached.
Result<Volume> parse_nrrd(ByteSource& src, std::string_view name, const std::string& header_dir, VolumeReadInfo& info);

}  // namespace pare::io::detail
