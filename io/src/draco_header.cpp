// A bound on what a Draco buffer may make the decoder allocate. Draco reads
// its face and vertex counts from the connectivity header and sizes its
// corner table and attribute arrays from them before it has checked that the
// buffer can hold that many: 36 bytes claiming 16.8M faces cost 400 MB and
// 7 s, 79 bytes claiming 240M vertices cost 5.6 GB. So the counts are read
// here first (the layout is the Draco bitstream specification's, versions
// 1.x to 2.2) and refused when the buffer is too small to encode them.
#include <cstdint>
#include <string>

#include "draco_internal.h"

namespace pare::io::detail {
namespace {

// The densest Draco we have seen: a 1001 x 1001 regular grid (2M faces) at
// compression 10 and 11 bits takes 50,720 bytes, 39 faces per byte, since
// every valence is 6 and every position is predicted. 1024 leaves a 25-fold
// margin for meshes more regular still and stops a header from claiming
// more than ~40 KB of decoder memory per byte of file.
constexpr std::uint64_t kMaxElementsPerByte = 1024;

class Reader {
 public:
  explicit Reader(Bytes b) : b_(b) {}
  bool u8(std::uint64_t& v) {
    if (at_ >= b_.size()) return false;
    v = std::uint8_t(b_[at_++]);
    return true;
  }
  bool u32(std::uint64_t& v) {
    if (b_.size() - at_ < 4 || at_ > b_.size()) return false;
    v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint64_t(std::uint8_t(b_[at_ + i])) << (8 * i);
    at_ += 4;
    return true;
  }
  // LEB128 as Draco writes it (at most 5 bytes for a 32-bit value).
  bool varint(std::uint64_t& v) {
    v = 0;
    for (int shift = 0; shift < 35; shift += 7) {
      std::uint64_t byte;
      if (!u8(byte)) return false;
      v |= (byte & 0x7f) << shift;
      if (!(byte & 0x80)) return true;
    }
    return false;
  }
  bool skip(std::uint64_t n) {
    if (n > b_.size() - at_) return false;
    at_ += n;
    return true;
  }
  std::size_t at() const { return at_; }

 private:
  Bytes b_;
  std::size_t at_ = 0;
};

// Draco's metadata: entries of (key, value) byte strings and nested named
// sub-metadata. Nesting is limited so a hostile buffer cannot recurse deep.
bool skip_metadata_element(Reader& r, int depth) {
  if (depth > 32) return false;
  std::uint64_t entries, size, subs;
  if (!r.varint(entries)) return false;
  for (std::uint64_t i = 0; i < entries; ++i)
    if (!r.u8(size) || !r.skip(size) || !r.u8(size) || !r.skip(size)) return false;
  if (!r.varint(subs)) return false;
  for (std::uint64_t i = 0; i < subs; ++i)
    if (!r.u8(size) || !r.skip(size) || !skip_metadata_element(r, depth + 1)) return false;
  return true;
}

bool skip_metadata(Reader& r) {
  std::uint64_t n, id;
  if (!r.varint(n)) return false;
  for (std::uint64_t i = 0; i < n; ++i)
    if (!r.varint(id) || !skip_metadata_element(r, 0)) return false;
  return skip_metadata_element(r, 0);
}

}  // namespace

Status check_draco_counts(Bytes bytes, std::string_view where) {
  Reader r(bytes);
  std::uint64_t major, minor, type, method, flags_lo, flags_hi;
  if (!r.skip(5) || !r.u8(major) || !r.u8(minor) || !r.u8(type) || !r.u8(method) || !r.u8(flags_lo) || !r.u8(flags_hi))
    return Status::ok();  // Draco refuses a short header itself, before allocating
  const unsigned version = unsigned(major << 8 | minor);
  if (version > 0x0202 || type != 1) return Status::ok();  // refused by Draco, or a point cloud (refused by us)
  // Draco reads metadata only from 1.3 on; before that the flag means nothing,
  // and skipping "metadata" there would misread the counts.
  if (version >= 0x0103 && ((flags_hi << 8 | flags_lo) & 0x8000))
    if (!skip_metadata(r)) return Status::ok();  // Draco fails on the same bytes

  // Counts are 32-bit words before 2.0 and varints since; 2.2 dropped the
  // edgebreaker's separate count of new vertices.
  auto count = [&](std::uint64_t& v) { return version < 0x0200 ? r.u32(v) : r.varint(v); };
  const std::size_t counts_at = r.at();
  std::uint64_t faces = 0, vertices = 0;
  if (method == 0) {  // sequential
    if (version < 0x0202 ? !(r.u32(faces) && r.u32(vertices)) : !(r.varint(faces) && r.varint(vertices)))
      return Status::ok();
  } else if (method == 1) {  // edgebreaker
    std::uint64_t traversal, new_vertices = 0, attribute_data, symbols, split_symbols;
    if (!r.u8(traversal)) return Status::ok();
    if (version < 0x0202 && !count(new_vertices)) return Status::ok();
    if (!count(vertices) || !count(faces) || !r.u8(attribute_data) || !count(symbols) || !count(split_symbols))
      return Status::ok();
    // The corner table is sized for the encoded vertices plus one per split
    // symbol (and the old format's new vertices).
    vertices += split_symbols + new_vertices;
  } else {
    return Status::ok();
  }
  const std::uint64_t limit = kMaxElementsPerByte * bytes.size();
  if (faces > limit || vertices > limit) {
    std::string m = "the Draco header (byte ";
    m.append(std::to_string(counts_at)).append(" of its ").append(std::to_string(bytes.size()));
    m.append(") claims ").append(std::to_string(faces)).append(" faces and ").append(std::to_string(vertices));
    m.append(" vertices, more than that many bytes can encode");
    return error_in_file(where, m);
  }
  return Status::ok();
}

}  // namespace pare::io::detail
