// Internal helpers shared by the format readers and writers: error messages,
// endian-aware loads through memcpy (file bytes are never aligned), number
// parsing and formatting, and the output buffer that streams to a sink.
// Internal to io; fuzz/fuzz_ply_stream.cpp includes it to drive the streaming
// PLY parser directly (the one io internal header anything outside io may
// include).
#pragma once

#include <bit>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/core/status.h"
#include "pare/io/mesh_io.h"

#include "pare/core/bytes.h"

namespace pare::io::detail {

using Bytes = std::span<const std::byte>;

// ---- errors --------------------------------------------------------------

inline Status error_at_byte(std::string_view file, std::size_t offset, std::string_view what) {
  std::string m;
  m.reserve(file.size() + what.size() + 32);
  m.append(file).append(": byte ").append(std::to_string(offset)).append(": ").append(what);
  return Status(ErrorCode::InvalidInput, std::move(m));
}

inline Status error_at_line(std::string_view file, std::size_t line, std::string_view what) {
  std::string m;
  m.reserve(file.size() + what.size() + 32);
  m.append(file).append(":").append(std::to_string(line)).append(": ").append(what);
  return Status(ErrorCode::InvalidInput, std::move(m));
}

inline Status error_in_file(std::string_view file, std::string_view what, ErrorCode code = ErrorCode::InvalidInput) {
  std::string m(file);
  m.append(": ").append(what);
  return Status(code, std::move(m));
}

// A token from the file, made safe to print: at most 40 characters, control
// and non-ASCII bytes as \xNN, so a binary blob cannot garble the message.
std::string quoted(std::string_view token);

// Appends `note` to a '; '-separated human-readable list.
inline void add_note(std::string& list, std::string_view note) {
  if (!list.empty()) list.append("; ");
  list.append(note);
}

// ---- byte loads ----------------------------------------------------------

using bytes::byteswap;
using bytes::load;
using bytes::load_endian;

// Reverses `size` bytes in place (size 1, 2, 4 or 8).
inline void swap_bytes_inplace(std::byte* p, std::size_t size) {
  for (std::size_t i = 0, j = size - 1; i < j; ++i, --j) {
    const std::byte t = p[i];
    p[i] = p[j];
    p[j] = t;
  }
}

// A scalar of `type` at p (host byte order) as double; exact for every type.
inline double scalar_as_double(const std::byte* p, ScalarType type) {
  switch (type) {
    case ScalarType::Int8: return load<std::int8_t>(p);
    case ScalarType::UInt8: return load<std::uint8_t>(p);
    case ScalarType::Int16: return load<std::int16_t>(p);
    case ScalarType::UInt16: return load<std::uint16_t>(p);
    case ScalarType::Int32: return load<std::int32_t>(p);
    case ScalarType::UInt32: return load<std::uint32_t>(p);
    case ScalarType::Float32: return load<float>(p);
    case ScalarType::Float64: return load<double>(p);
  }
  return 0;
}

inline bool is_integer_type(ScalarType t) { return t != ScalarType::Float32 && t != ScalarType::Float64; }

// An integer scalar of `type` at p (host byte order) as int64; `type` must be an integer type.
inline std::int64_t scalar_as_int(const std::byte* p, ScalarType type) {
  switch (type) {
    case ScalarType::Int8: return load<std::int8_t>(p);
    case ScalarType::UInt8: return load<std::uint8_t>(p);
    case ScalarType::Int16: return load<std::int16_t>(p);
    case ScalarType::UInt16: return load<std::uint16_t>(p);
    case ScalarType::Int32: return load<std::int32_t>(p);
    case ScalarType::UInt32: return load<std::uint32_t>(p);
    default: return 0;
  }
}

// ---- text parsing --------------------------------------------------------

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// std::from_chars rejects a leading '+', which real files (OBJ, PLY) do write.
inline std::string_view strip_plus(std::string_view t) {
  if (t.size() >= 2 && t[0] == '+' && t[1] != '-' && t[1] != '+') t.remove_prefix(1);
  return t;
}

template <typename F>
inline bool parse_float(std::string_view tok, F& out) {
  static_assert(std::is_same_v<F, float> || std::is_same_v<F, double>);
  tok = strip_plus(tok);
  if (tok.empty()) return false;
  const char* const end = tok.data() + tok.size();
  const auto r = std::from_chars(tok.data(), end, out, std::chars_format::general);
  if (r.ptr != end) return false;
  if (r.ec == std::errc()) return true;
  if (r.ec != std::errc::result_out_of_range) return false;
  // note: from_chars reports underflow (e.g. "1e-50" as float) as out of range
  // too, but a value too small to represent is just zero, not bad input. Parse
  // it in a wider type to tell the two apart; overflow stays an error rather
  // than being clamped.
  using Wide = std::conditional_t<std::is_same_v<F, float>, double, long double>;
  Wide w;
  const auto rw = std::from_chars(tok.data(), end, w, std::chars_format::general);
  if (rw.ec != std::errc() || rw.ptr != end || !(w < 1 && w > -1)) return false;
  out = static_cast<F>(w);  // rounds to a signed zero or a subnormal
  return true;
}

inline bool parse_int(std::string_view tok, std::int64_t& out) {
  tok = strip_plus(tok);
  if (tok.empty()) return false;
  const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return r.ec == std::errc() && r.ptr == tok.data() + tok.size();
}

// Splits a line into whitespace-separated tokens, one at a time.
class Tokenizer {
 public:
  explicit Tokenizer(std::string_view s) : s_(s) {}
  bool next(std::string_view& tok) {
    while (pos_ < s_.size() && is_space(s_[pos_])) ++pos_;
    if (pos_ >= s_.size()) return false;
    const std::size_t b = pos_;
    while (pos_ < s_.size() && !is_space(s_[pos_])) ++pos_;
    tok = s_.substr(b, pos_ - b);
    return true;
  }
  std::string_view rest() {
    while (pos_ < s_.size() && is_space(s_[pos_])) ++pos_;
    return s_.substr(pos_);
  }

 private:
  std::string_view s_;
  std::size_t pos_ = 0;
};

// Walks a text buffer line by line, counting lines from 1; strips "\r\n".
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t nl = text_.find('\n', pos_);
    const std::size_t end = nl == std::string_view::npos ? text_.size() : nl;
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = nl == std::string_view::npos ? text_.size() : nl + 1;
    ++line_no_;
    return true;
  }
  std::size_t line_no() const { return line_no_; }
  std::size_t offset() const { return pos_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_no_ = 0;
};

inline std::string_view as_text(Bytes b) { return {reinterpret_cast<const char*>(b.data()), b.size()}; }

// ---- output --------------------------------------------------------------

// Where encoded bytes go once a buffer fills up (a temp file for write_mesh).
class ByteSink {
 public:
  virtual ~ByteSink() = default;
  virtual Status write(std::string_view bytes) = 0;
};

// Encoders append to buf(); between records they call flush_if_full(), which
// hands a full buffer to the sink, so writing a big mesh never holds the whole
// file in memory. Without a sink everything stays in buf() (encode_mesh).
class OutBuffer {
 public:
  static constexpr std::size_t kFlushBytes = std::size_t{1} << 20;

  explicit OutBuffer(ByteSink* sink = nullptr) : sink_(sink) {
    if (sink_) buf_.reserve(kFlushBytes + 4096);
  }
  std::string& buf() { return buf_; }

  // Returns false once the sink failed; the encoder then stops and returns status().
  bool flush_if_full() {
    if (sink_ && buf_.size() >= kFlushBytes) return flush();
    return status_.is_ok();
  }
  bool flush() {
    if (!status_.is_ok()) return false;
    if (sink_ && !buf_.empty()) {
      status_ = sink_->write(buf_);
      buf_.clear();
    }
    return status_.is_ok();
  }
  const Status& status() const { return status_; }

  void put(std::string_view s) { buf_.append(s); }
  void put(char c) { buf_.push_back(c); }

  void put_float(float v) { put_chars(v); }
  void put_double(double v) { put_chars(v); }
  void put_int(std::int64_t v) { put_chars(v); }
  void put_uint(std::uint64_t v) { put_chars(v); }

  // One scalar in the given byte order.
  template <typename T>
  void put_binary(T v, bool big_endian) {
    if (big_endian != (std::endian::native == std::endian::big)) v = byteswap(v);
    char tmp[sizeof(T)];
    std::memcpy(tmp, &v, sizeof(T));
    buf_.append(tmp, sizeof(T));
  }
  // Raw bytes of one scalar stored in host order, written in the given byte order.
  void put_scalar_bytes(const std::byte* p, std::size_t size, bool big_endian) {
    char tmp[8];
    std::memcpy(tmp, p, size);
    if (big_endian != (std::endian::native == std::endian::big))
      swap_bytes_inplace(reinterpret_cast<std::byte*>(tmp), size);
    buf_.append(tmp, size);
  }

 private:
  template <typename T>
  void put_chars(T v) {
    char tmp[64];
    // Shortest round-trip form for floats: reading it back gives the same bits.
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    buf_.append(tmp, static_cast<std::size_t>(r.ptr - tmp));
  }

  ByteSink* sink_;
  std::string buf_;
  Status status_;
};

// Writes one attribute component as text: integers exactly, floats shortest round-trip.
void put_scalar_text(OutBuffer& out, const std::byte* p, ScalarType type);

// ---- memory --------------------------------------------------------------

inline constexpr std::size_t kHugePageBytes = std::size_t{2} << 20;

// Advises the kernel to back the 2 MiB-aligned part of [p, p + bytes) with
// transparent huge pages. Only useful before the memory is first touched (a
// fresh large allocation); advisory, so failure is ignored.
void advise_huge_pages(void* p, std::size_t bytes);

// Sizes a vector that is about to be filled to n elements, advising huge pages
// first when it is large.
template <typename T>
inline void resize_for_fill(std::vector<T>& v, std::size_t n) {
  if (n * sizeof(T) >= 2 * kHugePageBytes && v.capacity() < n) {
    v.reserve(n);
    advise_huge_pages(v.data(), n * sizeof(T));
  }
  v.resize(n);
}

// Reserves room for n elements, advising huge pages when it is large.
template <typename T>
inline void reserve_for_fill(std::vector<T>& v, std::size_t n) {
  if (v.capacity() >= n) return;
  v.reserve(n);
  if (n * sizeof(T) >= 2 * kHugePageBytes) advise_huge_pages(v.data(), n * sizeof(T));
}

// ---- attributes ----------------------------------------------------------

const VertexAttribute* find_attribute(const Mesh& mesh, AttributeSemantic semantic);

inline double attribute_value(const VertexAttribute& a, std::size_t v, std::uint32_t c) {
  return scalar_as_double(a.data.data() + v * a.stride() + c * scalar_size(a.type), a.type);
}

// ---- per-format entry points ---------------------------------------------

// Streaming hooks for read_ply. `vertices` gets the vertices (positions and
// attributes) once they are read, before any triangle, and may move them out;
// `triangles` gets blocks of triangles in file order; `release(offset)` is told
// that the bytes before `offset` will not be read again (so a mapped file's
// pages can be dropped). When the face element precedes the vertex element
// the faces are held until the vertices have been read.
struct PlyStream {
  std::function<Status(Mesh&)> vertices;
  std::function<Status(std::span<const VertexIndex>)> triangles;
  std::function<void(std::size_t)> release;
  std::size_t block_triangles = std::size_t{1} << 20;
};

Result<Mesh> read_ply(Bytes bytes, std::string_view name, ReadInfo& info, PlyStream* stream = nullptr);
Result<Mesh> read_stl(Bytes bytes, std::string_view name, ReadInfo& info);
Result<Mesh> read_obj(Bytes bytes, std::string_view name, ReadInfo& info);
// Two-pass streaming readers: an STL (binary or ASCII) or OBJ handed over as
// read_stl / read_obj read it, without its triangles in memory. A first pass
// parses and checks the whole file and finds the vertices (an STL's corners
// welded by position), which go to `stream.vertices`; a second pass hands the
// triangles over in blocks. The first pass's release offsets run to the end,
// then the second's again from the start.
Status stream_stl(Bytes bytes, std::string_view name, ReadInfo& info, const PlyStream& stream);
Status stream_obj(Bytes bytes, std::string_view name, ReadInfo& info, const PlyStream& stream);

bool looks_like_ply(Bytes bytes);
bool looks_like_stl(Bytes bytes);

// The mesh was checked by validate_for_write; these only fail when the sink does
// or a format cannot express the mesh.
Status encode_ply(const Mesh& mesh, Encoding encoding, OutBuffer& out);
Status encode_stl(const Mesh& mesh, Encoding encoding, OutBuffer& out);
Status encode_obj(const Mesh& mesh, OutBuffer& out);

}  // namespace pare::io::detail
