// NRRD volumes after the NRRD0005 file format definition (teem): a text
// header of "field: value" lines ended by a blank line, then the data, or a
// `data file` naming a detached file (.nhdr).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "volume_common.h"

namespace pare::io::detail {
namespace {

constexpr std::size_t kMaxHeaderBytes = 1 << 20;

// Replays the bytes read past the header's end, then the rest of the source.
class PrefixSource final : public ByteSource {
 public:
  PrefixSource(std::vector<std::byte> prefix, ByteSource& rest, std::uint64_t start)
      : prefix_(std::move(prefix)), rest_(rest), start_(start) {}
  Status read(std::byte* dst, std::size_t n, std::size_t* got) override {
    std::size_t k = std::min(n, prefix_.size() - pos_);
    if (k) std::memcpy(dst, prefix_.data() + pos_, k);
    pos_ += k;
    std::size_t more = 0;
    if (k < n) PARE_RETURN_IF_ERROR(rest_.read(dst + k, n - k, &more));
    *got = k + more;
    delivered_ += *got;
    return Status::ok();
  }
  std::uint64_t bound() const override { return (prefix_.size() - pos_) + rest_.bound(); }
  std::uint64_t offset() const override { return start_ + delivered_; }

 private:
  std::vector<std::byte> prefix_;
  std::size_t pos_ = 0;
  ByteSource& rest_;
  std::uint64_t start_, delivered_ = 0;
};

std::string lower_str(std::string_view s) {
  std::string r(s);
  for (char& c : r)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return r;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (is_space(s.front()) || s.front() == '\n')) s.remove_prefix(1);
  while (!s.empty() && (is_space(s.back()) || s.back() == '\n')) s.remove_suffix(1);
  return s;
}

// NRRD's type names (section "type"): every spelling of the C types it lists.
bool parse_type(std::string_view t, ScalarType& out, bool& too_wide) {
  const std::string s = lower_str(t);
  too_wide = false;
  struct Entry {
    const char* name;
    ScalarType type;
  };
  static const Entry kTypes[] = {
      {"signed char", ScalarType::Int8},
      {"int8", ScalarType::Int8},
      {"int8_t", ScalarType::Int8},
      {"uchar", ScalarType::UInt8},
      {"unsigned char", ScalarType::UInt8},
      {"uint8", ScalarType::UInt8},
      {"uint8_t", ScalarType::UInt8},
      {"short", ScalarType::Int16},
      {"short int", ScalarType::Int16},
      {"signed short", ScalarType::Int16},
      {"signed short int", ScalarType::Int16},
      {"int16", ScalarType::Int16},
      {"int16_t", ScalarType::Int16},
      {"ushort", ScalarType::UInt16},
      {"unsigned short", ScalarType::UInt16},
      {"unsigned short int", ScalarType::UInt16},
      {"uint16", ScalarType::UInt16},
      {"uint16_t", ScalarType::UInt16},
      {"int", ScalarType::Int32},
      {"signed int", ScalarType::Int32},
      {"int32", ScalarType::Int32},
      {"int32_t", ScalarType::Int32},
      {"uint", ScalarType::UInt32},
      {"unsigned int", ScalarType::UInt32},
      {"uint32", ScalarType::UInt32},
      {"uint32_t", ScalarType::UInt32},
      {"float", ScalarType::Float32},
      {"double", ScalarType::Float64},
  };
  for (const auto& e : kTypes)
    if (s == e.name) {
      out = e.type;
      return true;
    }
  too_wide = s.find("long") != std::string::npos || s.find("64") != std::string::npos || s == "block";
  return false;
}

// "(a,b,c)" -> three numbers.
bool parse_vector(std::string_view& s, double out[3]) {
  s = trim(s);
  if (s.empty() || s.front() != '(') return false;
  const std::size_t close = s.find(')');
  if (close == std::string_view::npos) return false;
  std::string_view inner = s.substr(1, close - 1);
  s.remove_prefix(close + 1);
  for (int i = 0; i < 3; ++i) {
    const std::size_t comma = inner.find(',');
    if ((i < 2) != (comma != std::string_view::npos)) return false;
    const std::string_view tok = trim(inner.substr(0, comma));
    if (!parse_float(tok, out[i]) || !std::isfinite(out[i])) return false;
    inner = comma == std::string_view::npos ? std::string_view() : inner.substr(comma + 1);
  }
  return true;
}

struct Header {
  bool has_type = false, has_sizes = false, has_dirs = false, has_origin = false, has_spacings = false;
  bool has_endian = false;
  ScalarType type = ScalarType::UInt8;
  int dimension = 0;
  std::uint64_t sizes[3] = {0, 0, 0};
  std::size_t sizes_line = 0;
  double dirs[3][3] = {};
  double origin[3] = {0, 0, 0};
  double spacings[3] = {1, 1, 1};
  double world_sign[3] = {1, 1, 1};  // to RAS
  enum class Encoding { Raw, Gzip, Ascii } encoding = Encoding::Raw;
  bool big_endian = false;
  std::int64_t byte_skip = 0, line_skip = 0;
  std::string data_file;
  std::size_t data_file_line = 0;
};

Status parse_field(Header& hd, std::string_view key, std::string_view value, std::string_view name, std::size_t ln,
                   VolumeReadInfo& info) {
  auto bad = [&](std::string_view what) { return error_at_line(name, ln, what); };
  auto unsupported = [&](std::string_view what) {
    return Status(ErrorCode::Unsupported, std::string(name) + ":" + std::to_string(ln) + ": " + std::string(what));
  };
  const std::string k = lower_str(key);
  if (k == "type") {
    bool wide = false;
    if (!parse_type(value, hd.type, wide))
      return wide ? unsupported("type " + quoted(value) + " is not supported (at most 32-bit integers, float, double)")
                  : bad("unknown type " + quoted(value));
    hd.has_type = true;
  } else if (k == "dimension") {
    std::int64_t d = 0;
    if (!parse_int(value, d)) return bad("bad dimension " + quoted(value));
    if (d != 3) return unsupported("dimension " + std::to_string(d) + ": only 3-D volumes are supported");
    hd.dimension = 3;
  } else if (k == "sizes") {
    Tokenizer t(value);
    std::string_view tok;
    int n = 0;
    while (t.next(tok)) {
      std::int64_t s = 0;
      if (n >= 3) return bad("more than three sizes");
      if (!parse_int(tok, s) || s < 1) return bad("bad size " + quoted(tok) + " (must be a positive integer)");
      hd.sizes[n++] = std::uint64_t(s);
    }
    if (n != 3) return bad("sizes needs three numbers");
    hd.has_sizes = true;
    hd.sizes_line = ln;
  } else if (k == "encoding") {
    const std::string e = lower_str(trim(value));
    if (e == "raw")
      hd.encoding = Header::Encoding::Raw;
    else if (e == "gzip" || e == "gz")
      hd.encoding = Header::Encoding::Gzip;
    else if (e == "ascii" || e == "text" || e == "txt")
      hd.encoding = Header::Encoding::Ascii;
    else if (e == "bzip2" || e == "bz2" || e == "hex")
      return unsupported("encoding " + quoted(value) + " is not supported");
    else
      return bad("unknown encoding " + quoted(value));
  } else if (k == "endian") {
    const std::string e = lower_str(trim(value));
    if (e == "little")
      hd.big_endian = false;
    else if (e == "big")
      hd.big_endian = true;
    else
      return bad("endian must be little or big, not " + quoted(value));
    hd.has_endian = true;
  } else if (k == "space") {
    const std::string s = lower_str(trim(value));
    if (s == "right-anterior-superior" || s == "ras")
      hd.world_sign[0] = 1, hd.world_sign[1] = 1;
    else if (s == "left-posterior-superior" || s == "lps" || s == "scanner-xyz")
      hd.world_sign[0] = -1, hd.world_sign[1] = -1;
    else if (s == "left-anterior-superior" || s == "las")
      hd.world_sign[0] = -1, hd.world_sign[1] = 1;
    else if (s == "3d-right-handed" || s == "3d-left-handed")
      add_note(info.warnings, "space " + std::string(s) + " taken as RAS");
    else
      return unsupported("space " + quoted(value) + " is not supported (RAS, LPS, LAS, scanner-xyz, 3D-right-handed)");
  } else if (k == "space dimension") {
    std::int64_t d = 0;
    if (!parse_int(trim(value), d) || d != 3) return unsupported("space dimension must be 3");
  } else if (k == "space directions") {
    std::string_view rest = value;
    for (int a = 0; a < 3; ++a) {
      if (trim(rest).substr(0, 4) == "none") return unsupported("a non-spatial axis (space directions 'none')");
      if (!parse_vector(rest, hd.dirs[a]))
        return bad("bad space directions " + quoted(value) + " (three (x,y,z) vectors)");
    }
    if (!trim(rest).empty()) return bad("more than three space directions");
    hd.has_dirs = true;
  } else if (k == "space origin") {
    std::string_view rest = value;
    if (!parse_vector(rest, hd.origin)) return bad("bad space origin " + quoted(value));
    hd.has_origin = true;
  } else if (k == "spacings") {
    Tokenizer t(value);
    std::string_view tok;
    int n = 0;
    while (t.next(tok)) {
      if (n >= 3) return bad("more than three spacings");
      double s = 0;
      if (lower_str(tok) == "nan")
        s = 1;
      else if (!parse_float(tok, s) || !std::isfinite(s) || s == 0)
        return bad("bad spacing " + quoted(tok));
      hd.spacings[n++] = std::fabs(s);
    }
    if (n != 3) return bad("spacings needs three numbers");
    hd.has_spacings = true;
  } else if (k == "byte skip" || k == "byteskip") {
    if (!parse_int(trim(value), hd.byte_skip) || hd.byte_skip < -1) return bad("bad byte skip " + quoted(value));
  } else if (k == "line skip" || k == "lineskip") {
    if (!parse_int(trim(value), hd.line_skip) || hd.line_skip < 0) return bad("bad line skip " + quoted(value));
  } else if (k == "data file" || k == "datafile") {
    const std::string_view f = trim(value);
    if (f.substr(0, 4) == "LIST" || f.find('%') != std::string_view::npos || f.find(' ') != std::string_view::npos)
      return unsupported("data file lists and patterns are not supported (one data file only)");
    hd.data_file = std::string(f);
    hd.data_file_line = ln;
  }
  // Every other field (content, kinds, units, labels, min/max, ...) does not change the voxels.
  return Status::ok();
}

Status skip_lines(ByteSource& src, std::int64_t lines, std::string_view name) {
  std::byte c{};
  while (lines > 0) {
    std::size_t got = 0;
    PARE_RETURN_IF_ERROR(src.read(&c, 1, &got));
    if (got == 0) return error_at_byte(name, src.offset(), "file ends inside the lines to skip (line skip)");
    if (c == std::byte{'\n'}) --lines;
  }
  return Status::ok();
}

Status read_ascii(ByteSource& src, Volume& v, std::string_view name) {
  const std::uint64_t n = v.voxel_count();
  // Each value takes at least one character and one separator.
  if (n > src.bound() / 2 + 1)
    return error_at_byte(name, src.offset(),
                         "the header claims " + std::to_string(n) + " values but only " + std::to_string(src.bound()) +
                             " bytes of text follow (truncated file or wrong sizes)");
  std::string text(src.bound(), '\0');
  std::size_t got = 0;
  PARE_RETURN_IF_ERROR(src.read(reinterpret_cast<std::byte*>(text.data()), text.size(), &got));
  text.resize(got);
  v.data.resize(n * v.voxel_bytes());
  std::size_t pos = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    while (pos < text.size() && (is_space(text[pos]) || text[pos] == '\n' || text[pos] == ',')) ++pos;
    const std::size_t b = pos;
    while (pos < text.size() && !(is_space(text[pos]) || text[pos] == '\n' || text[pos] == ',')) ++pos;
    if (b == pos)
      return error_at_byte(name, b,
                           "text data ends after " + std::to_string(i) + " of " + std::to_string(n) + " values");
    double x = 0;
    if (!parse_float(std::string_view(text).substr(b, pos - b), x) || !std::isfinite(x))
      return error_at_byte(name, b, "bad number " + quoted(std::string_view(text).substr(b, pos - b)));
    std::byte* p = v.data.data() + i * v.voxel_bytes();
    // note: a cast of a double outside the target type's range is undefined.
    bool fits = true;
    auto store = [&](auto typed) {
      using T = decltype(typed);
      if (!(x >= double(std::numeric_limits<T>::lowest()) && x <= double(std::numeric_limits<T>::max()))) {
        fits = false;
        return;
      }
      const T t = static_cast<T>(x);
      std::memcpy(p, &t, sizeof t);
    };
    switch (v.type) {
      case ScalarType::Int8: store(std::int8_t{}); break;
      case ScalarType::UInt8: store(std::uint8_t{}); break;
      case ScalarType::Int16: store(std::int16_t{}); break;
      case ScalarType::UInt16: store(std::uint16_t{}); break;
      case ScalarType::Int32: store(std::int32_t{}); break;
      case ScalarType::UInt32: store(std::uint32_t{}); break;
      case ScalarType::Float32: store(float{}); break;
      case ScalarType::Float64: store(double{}); break;
    }
    if (!fits)
      return error_at_byte(
          name, b, "value " + quoted(std::string_view(text).substr(b, pos - b)) + " does not fit the header's type");
  }
  return Status::ok();
}

}  // namespace

Result<Volume> parse_nrrd(ByteSource& src, std::string_view name, const std::string& header_dir, VolumeReadInfo& info) {
  info.format = VolumeFormat::Nrrd;
  // Read the header up to its blank line, in blocks; what follows is data.
  std::string head;
  std::size_t end = std::string::npos, data_start = 0;
  {
    char buf[4096];
    while (end == std::string::npos) {
      std::size_t got = 0;
      PARE_RETURN_IF_ERROR(src.read(reinterpret_cast<std::byte*>(buf), sizeof buf, &got));
      if (got == 0) break;
      const std::size_t from = head.size() > 3 ? head.size() - 3 : 0;
      head.append(buf, got);
      for (std::size_t i = from; i + 1 < head.size(); ++i) {
        if (head[i] == '\n' && head[i + 1] == '\n') {
          end = i + 1, data_start = i + 2;
          break;
        }
        if (head[i] == '\n' && head[i + 1] == '\r' && i + 2 < head.size() && head[i + 2] == '\n') {
          end = i + 1, data_start = i + 3;
          break;
        }
      }
      if (end == std::string::npos && head.size() > kMaxHeaderBytes)
        return error_at_byte(name, kMaxHeaderBytes, "no end of the NRRD header in the first 1 MiB");
    }
  }
  if (head.substr(0, 4) != "NRRD") return error_at_byte(name, 0, "not an NRRD file (no \"NRRD\" magic)");
  const bool attached_end = end != std::string::npos;
  std::vector<std::byte> leftover;
  if (attached_end) {
    leftover.assign(reinterpret_cast<const std::byte*>(head.data()) + data_start,
                    reinterpret_cast<const std::byte*>(head.data()) + head.size());
    head.resize(end);
  }

  Header hd;
  std::size_t ln = 0, pos = 0;
  while (pos < head.size()) {
    std::size_t nl = head.find('\n', pos);
    if (nl == std::string::npos) nl = head.size();
    std::string_view line(head.data() + pos, nl - pos);
    pos = nl + 1;
    ++ln;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (ln == 1) {
      if (line.size() != 8 || line.substr(0, 7) != "NRRD000" || line[7] < '1' || line[7] > '5')
        return error_at_line(name, 1, "bad magic " + quoted(line) + " (expected NRRD0001 to NRRD0005)");
      continue;
    }
    if (line.empty() || line.front() == '#') continue;
    if (line.find(":=") != std::string_view::npos) continue;  // key/value pairs carry no geometry
    const std::size_t colon = line.find(": ");
    if (colon == std::string_view::npos) return error_at_line(name, ln, "not a 'field: value' line: " + quoted(line));
    PARE_RETURN_IF_ERROR(parse_field(hd, line.substr(0, colon), line.substr(colon + 2), name, ln, info));
  }
  // note: a missing field is reported at the header's last line, the
  // latest place it could have been.
  const std::size_t header_lines = std::max<std::size_t>(1, ln);
  if (!hd.has_type) return error_at_line(name, header_lines, "the header has no 'type' field");
  if (hd.dimension != 3) return error_at_line(name, header_lines, "the header has no 'dimension: 3' field");
  if (!hd.has_sizes) return error_at_line(name, header_lines, "the header has no 'sizes' field");
  if (scalar_size(hd.type) > 1 && hd.encoding != Header::Encoding::Ascii && !hd.has_endian)
    return error_at_line(name, header_lines, "multi-byte data needs an 'endian' field");

  Volume v;
  v.type = hd.type;
  for (int a = 0; a < 3; ++a) v.dims[std::size_t(a)] = hd.sizes[a];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c)
      v.affine[std::size_t(4 * r + c)] =
          hd.has_dirs ? hd.world_sign[r] * hd.dirs[c][r] : (r == c ? hd.spacings[c] : 0.0);
    v.affine[std::size_t(4 * r + 3)] = hd.has_origin ? hd.world_sign[r] * hd.origin[r] : 0.0;
  }
  v.update_spacing();
  if (!(std::fabs(v.determinant()) > 0)) return error_at_line(name, header_lines, "the space directions are singular");

  // The data: attached after the blank line, or in the named file.
  std::unique_ptr<FileSource> file;
  std::unique_ptr<PrefixSource> prefix;
  ByteSource* raw = nullptr;
  if (!hd.data_file.empty()) {
    if (header_dir.empty())
      return with_code(error_at_line(name, hd.data_file_line, "a detached data file cannot be read from memory"),
                       ErrorCode::Unsupported);
    std::filesystem::path p(hd.data_file);
    if (p.is_relative()) p = std::filesystem::path(header_dir) / p;
    auto opened = FileSource::open(p.string());
    if (!opened) return opened.status();
    file = std::move(opened.value());
    raw = file.get();
  } else {
    if (!attached_end)
      return error_at_line(name, header_lines, "the header has no blank line before the data and no 'data file'");
    prefix = std::make_unique<PrefixSource>(std::move(leftover), src, data_start);
    raw = prefix.get();
  }
  const std::string data_name = file ? (std::filesystem::path(header_dir) / hd.data_file).string() : std::string(name);
  PARE_RETURN_IF_ERROR(skip_lines(*raw, hd.line_skip, data_name));

  std::uint64_t bytes = 0;
  if (!checked_volume_bytes(v.dims, v.voxel_bytes(), bytes))
    return error_at_line(name, hd.sizes_line, "the sizes' product overflows (hostile header)");
  std::unique_ptr<GzipSource> gz;
  ByteSource* data = raw;
  if (hd.encoding == Header::Encoding::Gzip) {
    info.gzip = true;
    if (hd.byte_skip < 0) return error_at_line(name, header_lines, "byte skip -1 is only allowed with raw encoding");
    gz = std::make_unique<GzipSource>(*raw, data_name);
    data = gz.get();
  }
  if (hd.byte_skip == -1) {
    if (raw->bound() < bytes)
      return error_at_byte(data_name, raw->offset(),
                           "the header claims " + std::to_string(bytes) + " bytes of data, but only " +
                               std::to_string(raw->bound()) + " are there (truncated file or wrong sizes)");
    PARE_RETURN_IF_ERROR(skip_bytes(*raw, raw->bound() - bytes, data_name, "the bytes before the data"));
  } else if (hd.byte_skip > 0) {
    PARE_RETURN_IF_ERROR(check_claim(*data, std::uint64_t(hd.byte_skip), data_name, "byte skip"));
    PARE_RETURN_IF_ERROR(skip_bytes(*data, std::uint64_t(hd.byte_skip), data_name, "the bytes to skip (byte skip)"));
  }
  info.big_endian = hd.big_endian;
  if (hd.encoding == Header::Encoding::Ascii) {
    if (bytes == 0) return error_at_line(name, header_lines, "the volume has no voxels");
    PARE_RETURN_IF_ERROR(read_ascii(*data, v, data_name));
  } else if (Status s = read_voxels(*data, v, hd.big_endian, data_name); !s) {
    return s;
  }
  info.data_bytes = v.data.size();
  return v;
}

}  // namespace pare::io::detail
