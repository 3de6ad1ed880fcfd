// DICOM series through GDCM (PS3.3 C.7.6.2 Image Plane Module for the
// geometry, C.11.1 Modality LUT for the rescale, PS3.10 for DICOMDIR). GDCM
// parses and decodes, in a separate process (isolated.h), after pare's own
// walk of the bytes; everything it reports is checked here before it is
// trusted, and its exceptions, crashes and overruns become errors naming the file.
#include "pare/io/dicom.h"

#include <gdcmDataSet.h>
#include <gdcmFileMetaInformation.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmReader.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "io_common.h"
#include "isolated.h"

namespace pare::io {
namespace {

namespace fs = std::filesystem;
using detail::add_note;
using detail::error_in_file;
std::string q(std::string_view s) { return detail::quoted(s); }

// Bounds on what a compressed slice may claim before anything is allocated
// (as the gzip readers: deflate-like codecs do not expand past about 1032:1).
constexpr std::uint64_t kMaxCompressionRatio = 1032;
constexpr std::uint64_t kMinCompressedBound = 1 << 20;

// One file of the folder: on disk or in memory.
struct Source {
  std::string name;                  // for messages (the path for files)
  std::span<const std::byte> bytes;  // memory files
  bool in_memory = false;
  std::uint64_t size = 0;
};

// The header fields of one image file that the series is built from. Parse
// problems are kept, not raised: they matter only if the file's series is read.
struct Slice {
  std::size_t source = 0;
  std::string series_uid, modality, description, rescale_type, transfer_syntax;
  bool encapsulated = false, big_endian = false;
  std::array<double, 3> ipp{};
  std::array<double, 6> iop{};
  std::array<double, 2> pixel_spacing{1, 1};  // between rows, between columns (mm)
  double thickness = 0;
  unsigned rows = 0, cols = 0, bits_allocated = 0, bits_stored = 0, pixel_representation = 0, samples = 1;
  long frames = 1;
  double slope = 1, intercept = 0;
  std::string problem;  // empty when the header is usable
  double along = 0;     // position on the slice normal (mm)
};

struct Trace {
  // GDCM prints warnings and errors to stderr; pare reports through its status.
  Trace() {
    gdcm::Trace::SetDebug(false);
    gdcm::Trace::SetWarning(false);
    gdcm::Trace::SetError(false);
  }
};

void quiet_gdcm() { static const Trace t; }

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  std::size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  return s.substr(b);
}

// GDCM runs in a separate process (isolated.h): Debian builds it with its
// asserts on, and a hostile file must not abort or crash pare. The parent
// walks the bytes, sends them, and gets back only facts: the header elements
// below, or the decoded pixels. Everything it is told is checked here.

// The elements the series is built from, sent back raw (GDCM's bytes, untrimmed).
constexpr std::array<std::pair<std::uint16_t, std::uint16_t>, 17> kHeaderTags = {{
    {0x0028, 0x0010}, {0x0028, 0x0011}, {0x0020, 0x000e}, {0x0008, 0x0060}, {0x0008, 0x103e}, {0x0028, 0x1054},
    {0x0028, 0x0100}, {0x0028, 0x0101}, {0x0028, 0x0103}, {0x0028, 0x0002}, {0x0028, 0x0008}, {0x0020, 0x0032},
    {0x0020, 0x0037}, {0x0028, 0x0030}, {0x0018, 0x0050}, {0x0028, 0x1053}, {0x0028, 0x1052},
}};

// An element as GDCM read it: absent, present without a value (a sequence, an
// empty element), or its value's bytes.
struct RawElement {
  bool present = false, has_value = false;
  std::string value;
};

struct Header {
  std::string transfer_syntax;
  bool big_endian = false, encapsulated = false;
  std::array<RawElement, kHeaderTags.size()> elements;
};

const RawElement& element(const Header& h, std::uint16_t g, std::uint16_t e) {
  std::size_t k = 0;
  while (kHeaderTags[k] != std::pair{g, e}) ++k;  // every caller names a listed tag
  return h.elements[k];
}

std::optional<std::string> get_string(const Header& h, std::uint16_t g, std::uint16_t e) {
  const RawElement& el = element(h, g, e);
  if (!el.present) return std::nullopt;
  return trimmed(el.has_value ? el.value : std::string());
}

// A US value. note: GDCM's reader has already swapped the values of a big endian
// dataset into host (little endian) order, so no swap here.
std::optional<unsigned> get_us(const Header& h, std::uint16_t g, std::uint16_t e) {
  const RawElement& el = element(h, g, e);
  if (!el.present || !el.has_value || el.value.size() != 2) return std::nullopt;
  const auto* p = reinterpret_cast<const unsigned char*>(el.value.data());
  return unsigned(p[1]) << 8 | p[0];
}

// Requests and replies between pare and its GDCM process: little-endian
// integers and length-prefixed strings. A reply that does not parse is an error.
struct WireOut {
  std::string s;
  void u8(unsigned v) { s.push_back(char(v)); }
  void u64(std::uint64_t v) {
    for (int k = 0; k < 8; ++k) s.push_back(char(v >> (8 * k) & 0xff));
  }
  void str(std::string_view v) { u64(v.size()), s.append(v); }
};

struct WireIn {
  std::string_view s;
  bool ok = true;
  unsigned u8() {
    if (s.empty()) return ok = false, 0;
    const unsigned v = std::uint8_t(s[0]);
    s.remove_prefix(1);
    return v;
  }
  std::uint64_t u64() {
    if (s.size() < 8) return ok = false, 0;
    std::uint64_t v = 0;
    for (int k = 0; k < 8; ++k) v |= std::uint64_t(std::uint8_t(s[std::size_t(k)])) << (8 * k);
    s.remove_prefix(8);
    return v;
  }
  std::string_view str() {
    const std::uint64_t n = u64();
    if (!ok || n > s.size()) return ok = false, std::string_view();
    const std::string_view v = s.substr(0, n);
    s.remove_prefix(n);
    return v;
  }
};

// GDCM's element as a string (child side), for the DICOMDIR's records.
std::optional<std::string> gdcm_string(const gdcm::DataSet& ds, std::uint16_t g, std::uint16_t e) {
  const gdcm::Tag t(g, e);
  if (!ds.FindDataElement(t)) return std::nullopt;
  const gdcm::ByteValue* bv = ds.GetDataElement(t).GetByteValue();
  if (!bv || !bv->GetPointer()) return std::string();
  return trimmed(std::string(bv->GetPointer(), bv->GetLength()));
}

// A DS or IS value with exactly `n` backslash-separated numbers; nullopt if absent, false in ok if malformed.
template <std::size_t N>
bool parse_numbers(const std::string& s, std::array<double, N>& out) {
  std::size_t at = 0;
  for (std::size_t k = 0; k < N; ++k) {
    const std::size_t end = std::min(s.find('\\', at), s.size());
    std::string_view f(s.data() + at, end - at);
    while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
    while (!f.empty() && f.back() == ' ') f.remove_suffix(1);
    if (!f.empty() && f.front() == '+') f.remove_prefix(1);
    double v = 0;
    const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
    if (f.empty() || r.ec != std::errc() || r.ptr != f.data() + f.size() || !std::isfinite(v)) return false;
    out[k] = v;
    if (k + 1 < N) {
      if (end >= s.size()) return false;
      at = end + 1;
    }
  }
  return true;
}

std::array<double, 3> cross(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
std::array<double, 3> row_dir(const Slice& s) { return {s.iop[0], s.iop[1], s.iop[2]}; }
std::array<double, 3> col_dir(const Slice& s) { return {s.iop[3], s.iop[4], s.iop[5]}; }

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string position_text(const Slice& s) {
  return "(" + fmt(s.ipp[0]) + ", " + fmt(s.ipp[1]) + ", " + fmt(s.ipp[2]) + ")";
}

// GDCM as Debian builds it keeps its asserts, and some of them fire on
// malformed streams (a failed seek, a broken sequence): the bytes are walked
// here first (PS3.10 preamble and meta group, then PS3.5 7.1 data elements,
// 7.5 sequences and items, A.4 encapsulated fragments), so GDCM only ever sees
// a file whose every length fits, whose VRs are valid and whose nesting closes.
constexpr std::string_view kNoMagic = "not a DICOM Part 10 file (no \"DICM\" at byte 128)";

class Walker {
 public:
  Walker(std::string_view b, std::string_view name) : b_(b), name_(name) {}

  Status file() {
    if (b_.size() < 132 || b_.compare(128, 4, "DICM") != 0)
      return fail(0, std::string(kNoMagic));
    std::size_t at = 132;
    bool seen_ts = false;
    while (at + 8 <= b_.size() && u16(at, false) == 0x0002) {
      std::size_t start = at;
      Element e;
      if (Status s = header(at, true, false, e); !s) return s;
      if (e.length == kUndefined) return fail(start, "undefined length in the file meta information");
      if (e.element == 0x0010) {
        ts_ = std::string(b_.substr(at, e.length));
        while (!ts_.empty() && (ts_.back() == '\0' || ts_.back() == ' ')) ts_.pop_back();
        seen_ts = true;
      }
      at += e.length;
    }
    if (!seen_ts) return fail(132, "no TransferSyntaxUID in the file meta information");
    if (ts_ == "1.2.840.10008.1.2.1.99")
      return Status(ErrorCode::Unsupported, std::string(name_) + ": the deflated transfer syntax is not supported");
    // Only syntaxes whose framing the walk knows: GDCM guesses at others.
    static constexpr std::string_view kKnown[] = {
        "1.2.840.10008.1.2",      "1.2.840.10008.1.2.1",    "1.2.840.10008.1.2.2",    "1.2.840.10008.1.2.5",
        "1.2.840.10008.1.2.4.50", "1.2.840.10008.1.2.4.51", "1.2.840.10008.1.2.4.57", "1.2.840.10008.1.2.4.70",
        "1.2.840.10008.1.2.4.80", "1.2.840.10008.1.2.4.81", "1.2.840.10008.1.2.4.90", "1.2.840.10008.1.2.4.91"};
    if (std::find(std::begin(kKnown), std::end(kKnown), ts_) == std::end(kKnown))
      return Status(ErrorCode::Unsupported, std::string(name_) + ": transfer syntax " + q(ts_) + " is not supported");
    explicit_ = ts_ != "1.2.840.10008.1.2";
    big_ = ts_ == "1.2.840.10008.1.2.2";
    return dataset(at, b_.size(), 0);
  }

 private:
  static constexpr std::uint32_t kUndefined = 0xffffffffu;
  struct Element {
    std::uint16_t group = 0, element = 0;
    char vr[2] = {0, 0};
    std::uint32_t length = 0;
  };

  Status fail(std::size_t at, const std::string& what) const { return detail::error_at_byte(name_, at, what); }
  std::uint16_t u16(std::size_t at, bool big) const {
    const auto a = std::uint8_t(b_[at]), c = std::uint8_t(b_[at + 1]);
    return big ? std::uint16_t(a << 8 | c) : std::uint16_t(c << 8 | a);
  }
  std::uint32_t u32(std::size_t at, bool big) const {
    const std::uint32_t lo = u16(at, big), hi = u16(at + 2, big);
    return big ? (lo << 16 | hi) : (hi << 16 | lo);
  }

  // Reads a tag, VR and length at `at` (advanced past them); checks the value fits.
  Status header(std::size_t& at, bool expl, bool big, Element& e) const {
    const std::size_t start = at;
    if (at + 8 > b_.size()) return fail(at, "file ends inside a data element header (truncated)");
    e.group = u16(at, big), e.element = u16(at + 2, big);
    at += 4;
    // Item and delimiter tags never carry a VR.
    if (expl && e.group != 0xfffe) {
      e.vr[0] = b_[at], e.vr[1] = b_[at + 1];
      // note: only PS3.5's VRs: GDCM reads an unknown one with its own length rule.
      static constexpr std::string_view kVrs[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FD", "FL", "IS", "LO",
                                                  "LT", "OB", "OD", "OF", "OL", "OV", "OW", "PN", "SH", "SL", "SQ",
                                                  "SS", "ST", "SV", "TM", "UC", "UI", "UL", "UN", "UR", "US", "UT", "UV"};
      if (std::find(std::begin(kVrs), std::end(kVrs), std::string_view(e.vr, 2)) == std::end(kVrs))
        return fail(start, "invalid VR in element (" + hex(e.group) + "," + hex(e.element) + ")");
      static constexpr std::string_view kLong[] = {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "SV", "UC", "UN", "UR", "UT", "UV"};
      const std::string_view vr(e.vr, 2);
      if (std::find(std::begin(kLong), std::end(kLong), vr) != std::end(kLong)) {
        if (at + 8 > b_.size()) return fail(start, "file ends inside a data element header (truncated)");
        e.length = u32(at + 4, big);
        at += 8;
      } else {
        e.length = u16(at + 2, big);
        at += 4;
      }
    } else {
      e.length = u32(at, big);
      at += 4;
    }
    if (e.length != kUndefined && e.length > b_.size() - at)
      return fail(start, "element (" + hex(e.group) + "," + hex(e.element) + ") claims " + std::to_string(e.length) +
                             " bytes, only " + std::to_string(b_.size() - at) + " are left (truncated file)");
    return Status::ok();
  }

  // The VR of the Image Pixel and Image Plane elements GDCM interprets, or nullptr.
  static const char* image_vr(std::uint16_t g, std::uint16_t e) {
    if (g == 0x0028) {
      switch (e) {
        case 0x0002: case 0x0006: case 0x0010: case 0x0011: case 0x0100: case 0x0101: case 0x0102: case 0x0103:
          return "US";
        case 0x0004: return "CS";
        case 0x0008: return "IS";
        case 0x0030: case 0x1050: case 0x1051: case 0x1052: case 0x1053: return "DS";
        default: return nullptr;
      }
    }
    if (g == 0x0020 && (e == 0x0032 || e == 0x0037)) return "DS";
    if (g == 0x0018 && (e == 0x0050 || e == 0x0088)) return "DS";
    return nullptr;
  }

  static std::string hex(std::uint16_t v) {
    char b[8];
    std::snprintf(b, sizeof b, "%04x", unsigned(v));
    return b;
  }

  // Elements from `at` up to `end`, or up to an item delimiter when `end` is npos-like (item of undefined length).
  Status dataset(std::size_t& at, std::size_t end, int depth, bool until_delimiter = false) {
    if (depth > 16) return fail(at, "sequences nested deeper than 16");
    while (at < end) {
      const std::size_t start = at;
      Element e;
      if (Status s = header(at, explicit_, big_, e); !s) return s;
      if (e.group == 0xfffe) {
        if (until_delimiter && e.element == 0xe00d) return Status::ok();
        return fail(start, "unexpected item or delimiter tag");
      }
      // note: GDCM asserts on a RecognitionCode (retired, ACR-NEMA) that is not ACR-NEMA's.
      if (depth == 0 && e.group == 0x0008 && e.element == 0x0010)
        return Status(ErrorCode::Unsupported, std::string(name_) + ": byte " + std::to_string(start) +
                                                  ": an ACR-NEMA RecognitionCode (0008,0010) is not supported");
      // note: GDCM's image reader asserts that these carry their dictionary VR.
      if (explicit_ && depth == 0)
        if (const char* want = image_vr(e.group, e.element); want && std::string_view(e.vr, 2) != want)
          return fail(start, "element (" + hex(e.group) + "," + hex(e.element) + ") has VR " +
                                 std::string(e.vr, 2) + ", not " + want);
      const bool sq = std::string_view(e.vr, 2) == "SQ" || (!explicit_ && e.length == kUndefined);
      const bool pixels = e.group == 0x7fe0 && e.element == 0x0010 && e.length == kUndefined;
      if (pixels) {
        if (Status s = fragments(at); !s) return s;
      } else if (sq) {
        if (Status s = sequence(at, e.length, depth); !s) return s;
      } else if (e.length == kUndefined) {
        // An undefined-length UN holds implicit little endian data (CP-246): parsed as a sequence.
        if (std::string_view(e.vr, 2) != "UN") return fail(start, "undefined length on a non-sequence element");
        const bool ex = explicit_, bg = big_;
        explicit_ = false, big_ = false;
        Status s = sequence(at, e.length, depth);
        explicit_ = ex, big_ = bg;
        if (!s) return s;
      } else {
        at += e.length;
      }
      if (at > end) return fail(start, "element runs past the end of its item");
    }
    if (until_delimiter) return fail(at, "file ends inside an item (truncated)");
    return Status::ok();
  }

  Status sequence(std::size_t& at, std::uint32_t length, int depth) {
    const std::size_t end = length == kUndefined ? b_.size() : at + length;
    while (at < end) {
      const std::size_t start = at;
      Element e;
      if (Status s = header(at, false, big_, e); !s) return s;
      if (e.group == 0xfffe && e.element == 0xe0dd) {
        if (length != kUndefined) return fail(start, "sequence delimiter in a sequence of defined length");
        return Status::ok();
      }
      if (e.group != 0xfffe || e.element != 0xe000) return fail(start, "a sequence holds something other than items");
      if (e.length == kUndefined) {
        if (Status s = dataset(at, end, depth + 1, true); !s) return s;
      } else {
        const std::size_t item_end = at + e.length;
        if (item_end > end) return fail(start, "item runs past the end of its sequence");
        if (Status s = dataset(at, item_end, depth + 1); !s) return s;
      }
    }
    if (length == kUndefined) return fail(at, "file ends inside a sequence (truncated)");
    return Status::ok();
  }

  Status fragments(std::size_t& at) {
    for (;;) {
      const std::size_t start = at;
      Element e;
      if (Status s = header(at, false, big_, e); !s) return s;
      if (e.group == 0xfffe && e.element == 0xe0dd) return Status::ok();
      if (e.group != 0xfffe || e.element != 0xe000 || e.length == kUndefined)
        return fail(start, "encapsulated pixel data holds something other than fragments");
      at += e.length;
    }
  }

  std::string_view b_, name_;
  std::string ts_;
  bool explicit_ = true, big_ = false;
};

// The bytes of a source, checked by the Walker.
Result<std::string> checked_bytes(const Source& src) {
  std::string bytes;
  if (src.in_memory) {
    bytes.assign(reinterpret_cast<const char*>(src.bytes.data()), src.bytes.size());
  } else {
    std::ifstream f(src.name, std::ios::binary);
    if (!f) return Status(ErrorCode::IoError, src.name + ": cannot open");
    bytes.resize(src.size);
    f.read(bytes.data(), std::streamsize(bytes.size()));
    if (std::size_t(f.gcount()) != bytes.size()) return Status(ErrorCode::IoError, src.name + ": cannot read");
  }
  if (Status s = Walker(bytes, src.name).file(); !s) return s;
  return bytes;
}

// ---- In GDCM's process: one function per request, bytes in, facts out. ----

enum Op : char { kHeaderOp = 'H', kPixelsOp = 'P', kDicomdirOp = 'D' };
enum PixelOutcome : unsigned {
  kPixelsOk,
  kUnreadable,
  kNoPixelData,
  kRawLength,
  kDecodedSize,
  kBufferLength,
  kNoDecode,
  kException,
  kUnknownException
};
enum DicomdirOutcome : unsigned { kDirOk, kDirUnreadable, kNoRecords, kRecordsUnreadable, kDirException };

// Up to the pixel data: 0 (GDCM does not read it as DICOM), or 1, the syntax and kHeaderTags.
std::string serve_header(std::string_view bytes) {
  std::istringstream in{std::string(bytes), std::ios::binary};
  gdcm::Reader r;
  r.SetStream(in);
  WireOut out;
  try {
    if (!r.ReadUpToTag(gdcm::Tag(0x7fe0, 0x0010))) return out.u8(0), out.s;
    const gdcm::File& file = r.GetFile();
    const gdcm::DataSet& ds = file.GetDataSet();
    const gdcm::TransferSyntax& ts = file.GetHeader().GetDataSetTransferSyntax();
    const char* tss = ts.GetString();
    out.u8(1);
    out.str(tss ? tss : "unknown");
    out.u8(ts == gdcm::TransferSyntax::ExplicitVRBigEndian);
    out.u8(ts.IsEncapsulated());
    for (const auto& [g, e] : kHeaderTags) {
      const gdcm::Tag t(g, e);
      if (!ds.FindDataElement(t)) {
        out.u8(0);
        continue;
      }
      const gdcm::ByteValue* bv = ds.GetDataElement(t).GetByteValue();
      if (!bv || !bv->GetPointer()) {
        out.u8(1);
        continue;
      }
      out.u8(2);
      out.str(std::string_view(bv->GetPointer(), bv->GetLength()));
    }
  } catch (...) {
    WireOut no;
    no.u8(0);
    return no.s;
  }
  return out.s;
}

// Request: expected bytes, encapsulated, rows, columns, then the file.
// Reply: an outcome, two numbers, and the pixels (kPixelsOk) or GDCM's message (kException).
std::string serve_pixels(std::string_view request) {
  WireIn in{request};
  const std::uint64_t bytes = in.u64();
  const bool encapsulated = in.u8() != 0;
  const std::uint64_t rows = in.u64(), cols = in.u64();
  std::istringstream file{std::string(in.str()), std::ios::binary};
  WireOut out;
  auto outcome = [&](PixelOutcome o, std::uint64_t a = 0, std::uint64_t b = 0) {
    out.u8(o), out.u64(a), out.u64(b);
    return out.s;
  };
  if (!in.ok) return outcome(kUnreadable);
  gdcm::ImageReader r;
  r.SetStream(file);
  try {
    if (!r.Read()) return outcome(kUnreadable);
    const gdcm::DataSet& ds = r.GetFile().GetDataSet();
    const gdcm::Tag pixel_tag(0x7fe0, 0x0010);
    if (!ds.FindDataElement(pixel_tag)) return outcome(kNoPixelData);
    const gdcm::DataElement& pd = ds.GetDataElement(pixel_tag);
    // note: only raw pixel data has a length to check; DICOM pads odd lengths by one byte.
    if (const gdcm::ByteValue* bv = pd.GetByteValue(); bv && !encapsulated) {
      const std::uint64_t have = bv->GetLength();
      if (have != bytes && have != bytes + 1) return outcome(kRawLength, have);
    }
    const gdcm::Image& img = r.GetImage();
    if (img.GetColumns() != cols || img.GetRows() != rows) return outcome(kDecodedSize, img.GetColumns(), img.GetRows());
    if (img.GetBufferLength() != bytes) return outcome(kBufferLength, img.GetBufferLength());
    outcome(kPixelsOk, bytes);
    const std::size_t at = out.s.size();
    out.s.resize(at + bytes);
    if (!img.GetBuffer(out.s.data() + at)) {
      out.s.clear();
      return outcome(kNoDecode);
    }
    return out.s;
  } catch (const std::exception& e) {
    out.s.clear();
    outcome(kException);
    out.str(std::string_view(e.what()).substr(0, 500));
    return out.s;
  } catch (...) {
    out.s.clear();
    return outcome(kUnknownException);
  }
}

// Reply: an outcome, then (kDirOk) the count and every non-empty ReferencedFileID,
// or (kDirException) GDCM's message.
std::string serve_dicomdir(std::string_view bytes) {
  std::istringstream in{std::string(bytes), std::ios::binary};
  gdcm::Reader r;
  r.SetStream(in);
  WireOut out;
  try {
    if (!r.Read()) return out.u8(kDirUnreadable), out.s;
    const gdcm::DataSet& ds = r.GetFile().GetDataSet();
    const gdcm::Tag records(0x0004, 0x1220);
    if (!ds.FindDataElement(records)) return out.u8(kNoRecords), out.s;
    gdcm::SmartPointer<gdcm::SequenceOfItems> sq = ds.GetDataElement(records).GetValueAsSQ();
    if (!sq) return out.u8(kRecordsUnreadable), out.s;
    std::vector<std::string> ids;
    for (gdcm::SequenceOfItems::SizeType n = 1; n <= sq->GetNumberOfItems(); ++n) {
      auto id = gdcm_string(sq->GetItem(n).GetNestedDataSet(), 0x0004, 0x1500);
      if (id && !id->empty()) ids.push_back(std::move(*id));
    }
    out.u8(kDirOk);
    out.u64(ids.size());
    for (const std::string& id : ids) out.str(id);
  } catch (const std::exception& e) {
    WireOut ex;
    ex.u8(kDirException);
    ex.str(std::string_view(e.what()).substr(0, 500));
    return ex.s;
  }
  return out.s;
}

std::string serve_gdcm(std::string_view request) {
  quiet_gdcm();
  if (request.empty()) return {};
  const std::string_view body = request.substr(1);
  switch (request[0]) {
    case kHeaderOp: return serve_header(body);
    case kPixelsOp: return serve_pixels(body);
    case kDicomdirOp: return serve_dicomdir(body);
    default: return {};
  }
}

// ---- In pare's process. ----

// One GDCM process for all reads, started on first use, restarted after a failure.
Result<std::string> ask_gdcm(char op, std::string_view body, const std::string& file, double timeout_seconds,
                             std::size_t max_reply) {
  static detail::IsolatedWorker worker(serve_gdcm, "GDCM");
  std::string request(1, op);
  request.append(body);
  return worker.call(request, file, timeout_seconds, max_reply);
}

// Room in a reply beyond what it carries from the file: counts, flags, a message.
constexpr std::size_t kReplySlack = 4096;

Status garbled(const std::string& file) {
  return error_in_file(file, "GDCM's process sent a reply pare cannot parse", ErrorCode::Internal);
}

enum class Kind { NotDicom, Broken, NonImage, Image };

// Reads the header of one file (up to the pixel data) into `s`.
// A file with the DICM magic that does not parse is Broken (`broken` says why):
// it is most likely a damaged slice, so it stops the read instead of leaving a gap.
Kind scan_header(const Source& src, Slice& s, Status& broken, const DicomReadOptions& opt) {
  auto bytes = checked_bytes(src);
  if (!bytes) {
    if (bytes.status().message().find(kNoMagic) != std::string::npos) return Kind::NotDicom;
    broken = bytes.status();
    return Kind::Broken;
  }
  auto reply = ask_gdcm(kHeaderOp, bytes.value(), src.name, opt.file_timeout_seconds,
                        bytes.value().size() + kReplySlack);
  if (!reply) {
    broken = reply.status();
    return Kind::Broken;
  }
  WireIn in{reply.value()};
  if (in.u8() == 0) {
    if (in.ok) return Kind::NotDicom;
    broken = garbled(src.name);
    return Kind::Broken;
  }
  Header h;
  h.transfer_syntax = std::string(in.str());
  h.big_endian = in.u8() != 0;
  h.encapsulated = in.u8() != 0;
  for (RawElement& el : h.elements) {
    const unsigned state = in.u8();
    el.present = state >= 1, el.has_value = state == 2;
    if (el.has_value) el.value = std::string(in.str());
  }
  if (!in.ok || !in.s.empty()) {
    broken = garbled(src.name);
    return Kind::Broken;
  }
  s.big_endian = h.big_endian;
  s.encapsulated = h.encapsulated;
  s.transfer_syntax = h.transfer_syntax;
  const auto rows = get_us(h, 0x0028, 0x0010), cols = get_us(h, 0x0028, 0x0011);
  if (!rows && !cols) return Kind::NonImage;
  s.series_uid = get_string(h, 0x0020, 0x000e).value_or("");
  s.modality = get_string(h, 0x0008, 0x0060).value_or("");
  s.description = get_string(h, 0x0008, 0x103e).value_or("");
  s.rescale_type = get_string(h, 0x0028, 0x1054).value_or("");
  auto fail = [&](std::string what) {
    if (s.problem.empty()) s.problem = std::move(what);
  };
  if (!rows || !cols || *rows == 0 || *cols == 0) fail("Rows or Columns is missing or 0");
  s.rows = rows.value_or(0), s.cols = cols.value_or(0);
  s.bits_allocated = get_us(h, 0x0028, 0x0100).value_or(0);
  s.bits_stored = get_us(h, 0x0028, 0x0101).value_or(s.bits_allocated);
  s.pixel_representation = get_us(h, 0x0028, 0x0103).value_or(0);
  s.samples = get_us(h, 0x0028, 0x0002).value_or(1);
  if (s.bits_allocated != 8 && s.bits_allocated != 16 && s.bits_allocated != 32)
    fail("BitsAllocated " + std::to_string(s.bits_allocated) + " is not 8, 16 or 32");
  if (s.bits_stored == 0 || s.bits_stored > s.bits_allocated)
    fail("BitsStored " + std::to_string(s.bits_stored) + " does not fit BitsAllocated " +
         std::to_string(s.bits_allocated));
  if (s.pixel_representation > 1) fail("PixelRepresentation " + std::to_string(s.pixel_representation) + " is not 0 or 1");
  if (auto nf = get_string(h, 0x0028, 0x0008); nf && !nf->empty()) {
    std::array<double, 1> f{};
    if (!parse_numbers(*nf, f) || f[0] < 1 || f[0] > 1e6) fail("NumberOfFrames " + q(*nf) + " is not a count");
    else s.frames = long(f[0]);
  }
  const auto ipp = get_string(h, 0x0020, 0x0032), iop = get_string(h, 0x0020, 0x0037);
  if (!ipp || !parse_numbers(*ipp, s.ipp))
    fail(ipp ? "ImagePositionPatient " + q(*ipp) + " is not three numbers" : "no ImagePositionPatient");
  if (!iop || !parse_numbers(*iop, s.iop))
    fail(iop ? "ImageOrientationPatient " + q(*iop) + " is not six numbers" : "no ImageOrientationPatient");
  if (auto ps = get_string(h, 0x0028, 0x0030)) {
    if (!parse_numbers(*ps, s.pixel_spacing) || !(s.pixel_spacing[0] > 0) || !(s.pixel_spacing[1] > 0) ||
        s.pixel_spacing[0] > 1e5 || s.pixel_spacing[1] > 1e5)
      fail("PixelSpacing " + q(*ps) + " is not two positive numbers");
  } else {
    fail("no PixelSpacing");
  }
  if (auto t = get_string(h, 0x0018, 0x0050); t && !t->empty()) {
    std::array<double, 1> v{};
    if (parse_numbers(*t, v) && v[0] > 0 && v[0] < 1e5) s.thickness = v[0];
  }
  if (auto sl = get_string(h, 0x0028, 0x1053); sl && !sl->empty()) {
    std::array<double, 1> v{};
    if (!parse_numbers(*sl, v) || v[0] == 0) fail("RescaleSlope " + q(*sl) + " is not a non-zero number");
    else s.slope = v[0];
  }
  if (auto ic = get_string(h, 0x0028, 0x1052); ic && !ic->empty()) {
    std::array<double, 1> v{};
    if (!parse_numbers(*ic, v)) fail("RescaleIntercept " + q(*ic) + " is not a number");
    else s.intercept = v[0];
  }
  // The orientation's two directions: unit length and perpendicular (to DS precision).
  if (s.problem.empty()) {
    auto r = row_dir(s), c = col_dir(s);
    const double lr = std::sqrt(dot(r, r)), lc = std::sqrt(dot(c, c));
    if (std::fabs(lr - 1) > 1e-3 || std::fabs(lc - 1) > 1e-3 || std::fabs(dot(r, c)) > 1e-3)
      fail("ImageOrientationPatient " + q(*iop) + " is not two perpendicular unit vectors");
    else
      for (int k = 0; k < 3; ++k) s.iop[std::size_t(k)] /= lr, s.iop[std::size_t(k) + 3] /= lc;
  }
  return Kind::Image;
}

std::string ts_name(const std::string& uid) {
  static const std::map<std::string, std::string, std::less<>> kNames = {
      {"1.2.840.10008.1.2", "Implicit VR Little Endian"},
      {"1.2.840.10008.1.2.1", "Explicit VR Little Endian"},
      {"1.2.840.10008.1.2.2", "Explicit VR Big Endian"},
      {"1.2.840.10008.1.2.5", "RLE Lossless"},
      {"1.2.840.10008.1.2.4.50", "JPEG Baseline"},
      {"1.2.840.10008.1.2.4.51", "JPEG Extended"},
      {"1.2.840.10008.1.2.4.57", "JPEG Lossless"},
      {"1.2.840.10008.1.2.4.70", "JPEG Lossless SV1"},
      {"1.2.840.10008.1.2.4.80", "JPEG-LS Lossless"},
      {"1.2.840.10008.1.2.4.81", "JPEG-LS Near-lossless"},
      {"1.2.840.10008.1.2.4.90", "JPEG 2000 Lossless"},
      {"1.2.840.10008.1.2.4.91", "JPEG 2000"},
  };
  const auto it = kNames.find(uid);
  return it == kNames.end() ? uid : uid + " (" + it->second + ")";
}

// Decodes one slice's pixels into `dst` (rows * cols * bits / 8 bytes).
Status decode_slice(const Source& src, const Slice& s, std::byte* dst, std::uint64_t bytes,
                    const DicomReadOptions& opt) {
  auto file = checked_bytes(src);
  if (!file) return file.status();
  WireOut req;
  req.u64(bytes), req.u8(s.encapsulated), req.u64(s.rows), req.u64(s.cols), req.str(file.value());
  auto reply = ask_gdcm(kPixelsOp, req.s, src.name, opt.file_timeout_seconds, bytes + kReplySlack);
  if (!reply) return reply.status();
  WireIn in{reply.value()};
  const unsigned outcome = in.u8();
  const std::uint64_t a = in.u64(), b = in.u64();
  if (!in.ok) return garbled(src.name);
  switch (outcome) {
    case kPixelsOk:
      if (a != bytes || in.s.size() != bytes) return garbled(src.name);
      std::memcpy(dst, in.s.data(), bytes);
      return Status::ok();
    case kUnreadable: return error_in_file(src.name, "GDCM cannot read the image (damaged or truncated file)");
    case kNoPixelData: return error_in_file(src.name, "no PixelData");
    case kRawLength:
      return error_in_file(src.name, "PixelData holds " + std::to_string(a) + " bytes, but Rows x Columns x " +
                                         "BitsAllocated / 8 = " + std::to_string(s.rows) + " x " +
                                         std::to_string(s.cols) + " x " + std::to_string(s.bits_allocated / 8) +
                                         " needs " + std::to_string(bytes));
    case kDecodedSize:
      return error_in_file(src.name, "the decoded image is " + std::to_string(a) + " x " + std::to_string(b) +
                                         ", the header says " + std::to_string(s.cols) + " x " +
                                         std::to_string(s.rows));
    case kBufferLength:
      return error_in_file(src.name, "the decoded pixels are " + std::to_string(a) +
                                         " bytes, Rows x Columns x BitsAllocated / 8 needs " + std::to_string(bytes));
    case kNoDecode:
      return error_in_file(src.name, "GDCM cannot decode the pixel data (" + ts_name(s.transfer_syntax) + ")");
    case kException: {
      const std::string_view what = in.str();
      if (!in.ok) return garbled(src.name);
      return error_in_file(src.name, "GDCM failed: " + std::string(what));
    }
    case kUnknownException: return error_in_file(src.name, "GDCM failed on the pixel data");
    default: return garbled(src.name);
  }
}

// Keeps the BitsStored low bits: masked when unsigned, sign-extended when signed
// (old scanners put overlays in the unused high bits).
template <typename T>
void fix_stored_bits(std::byte* p, std::size_t count, unsigned stored, bool is_signed) {
  constexpr unsigned kBits = sizeof(T) * 8;
  if (stored >= kBits) return;
  using U = std::make_unsigned_t<T>;
  const U mask = U((U(1) << stored) - 1);
  for (std::size_t n = 0; n < count; ++n) {
    U u;
    std::memcpy(&u, p + n * sizeof(T), sizeof(T));
    u = U(u & mask);
    if (is_signed && (u >> (stored - 1)) & 1u) u = U(u | U(~mask));
    std::memcpy(p + n * sizeof(T), &u, sizeof(T));
  }
}

ScalarType scalar_type(unsigned bits, bool is_signed) {
  if (bits == 8) return is_signed ? ScalarType::Int8 : ScalarType::UInt8;
  if (bits == 16) return is_signed ? ScalarType::Int16 : ScalarType::UInt16;
  return is_signed ? ScalarType::Int32 : ScalarType::UInt32;
}

// Checks that a series' slices agree with the first and form one regular stack;
// sorts them along the normal. `folder` names the series when no file is at fault.
Status order_slices(std::vector<Slice>& sl, const std::vector<Source>& src, const DicomReadOptions& opt) {
  const Slice& f = sl.front();
  for (const Slice& s : sl) {
    const std::string& n = src[s.source].name;
    if (!s.problem.empty()) return error_in_file(n, s.problem);
    if (s.samples != 1)
      return error_in_file(n, "SamplesPerPixel " + std::to_string(s.samples) + ": colour images are not supported",
                           ErrorCode::Unsupported);
    if (s.frames != 1)
      return error_in_file(n, "NumberOfFrames " + std::to_string(s.frames) +
                                  ": multi-frame (enhanced) images are not supported",
                           ErrorCode::Unsupported);
    if (s.rows != f.rows || s.cols != f.cols)
      return error_in_file(n, "the slice is " + std::to_string(s.cols) + " x " + std::to_string(s.rows) + ", " +
                                  src[f.source].name + " is " + std::to_string(f.cols) + " x " +
                                  std::to_string(f.rows) + ": mixed sizes in one series");
    if (s.bits_allocated != f.bits_allocated || s.bits_stored != f.bits_stored ||
        s.pixel_representation != f.pixel_representation)
      return error_in_file(n, "BitsAllocated/BitsStored/PixelRepresentation differ from " + src[f.source].name +
                                  "'s: mixed pixel formats in one series");
    for (std::size_t k = 0; k < 6; ++k)
      if (std::fabs(s.iop[k] - f.iop[k]) > 1e-4)
        return error_in_file(n, "ImageOrientationPatient differs from " + src[f.source].name +
                                    "'s: mixed orientations in one series (a localizer?)");
    for (std::size_t k = 0; k < 2; ++k)
      if (std::fabs(s.pixel_spacing[k] - f.pixel_spacing[k]) > 1e-4 * f.pixel_spacing[k])
        return error_in_file(n, "PixelSpacing differs from " + src[f.source].name + "'s: mixed spacing in one series");
  }
  const auto normal = cross(row_dir(f), col_dir(f));
  for (Slice& s : sl) s.along = dot(s.ipp, normal);
  std::stable_sort(sl.begin(), sl.end(), [](const Slice& a, const Slice& b) { return a.along < b.along; });
  if (sl.size() < 2) return Status::ok();

  std::vector<double> gaps;
  for (std::size_t k = 1; k < sl.size(); ++k) gaps.push_back(sl[k].along - sl[k - 1].along);
  std::vector<double> sorted = gaps;
  std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double tol = std::max(0.01, opt.gap_tolerance * median);
  for (std::size_t k = 0; k < gaps.size(); ++k) {
    const Slice &a = sl[k], &b = sl[k + 1];
    const std::string pair = src[a.source].name + " at " + position_text(a) + " and " + src[b.source].name + " at " +
                             position_text(b);
    if (gaps[k] <= tol)
      return error_in_file(src[b.source].name, "duplicated slice: " + pair + " are " + fmt(gaps[k]) +
                                                   " mm apart along the slice normal");
    if (std::fabs(gaps[k] - median) > tol) {
      const double m = gaps[k] / median;
      if (m > 1.5 && std::fabs(m - std::round(m)) * median <= tol)
        return error_in_file(src[b.source].name, std::to_string(long(std::round(m)) - 1) +
                                                     " slice(s) missing between " + pair + ": the gap is " +
                                                     fmt(gaps[k]) + " mm, the series' step is " + fmt(median) + " mm");
      return error_in_file(src[b.source].name, "uneven slice spacing between " + pair + ": the gap is " +
                                                   fmt(gaps[k]) + " mm, the series' step is " + fmt(median) +
                                                   " mm (tolerance " + fmt(tol) + " mm)");
    }
    // Positions must step along the normal; a sideways step is a sheared (tilted) stack.
    std::array<double, 3> d{b.ipp[0] - a.ipp[0], b.ipp[1] - a.ipp[1], b.ipp[2] - a.ipp[2]};
    const double side = std::sqrt(std::max(0.0, dot(d, d) - gaps[k] * gaps[k]));
    if (side > tol) {
      const double deg = std::atan2(side, gaps[k]) * 180.0 / 3.14159265358979323846;
      return error_in_file(src[b.source].name,
                           "the slices are sheared (gantry tilt of " + fmt(deg) + " degrees): " + pair +
                               " are offset " + fmt(side) + " mm across the slice normal; pare does not resample "
                               "tilted series (reslice it first, e.g. with dcm2niix or 3D Slicer)",
                           ErrorCode::Unsupported);
    }
  }
  return Status::ok();
}

Result<Volume> read_sources(const std::vector<Source>& sources, const std::string& folder,
                            const DicomReadOptions& opt, DicomInfo& info) {
  info.files = sources.size();
  std::map<std::string, std::vector<Slice>> series;
  for (std::size_t n = 0; n < sources.size(); ++n) {
    Slice s;
    s.source = n;
    Status broken;
    const Kind k = scan_header(sources[n], s, broken, opt);
    if (k == Kind::Broken) return broken;
    if (k == Kind::NotDicom) ++info.not_dicom;
    else if (k == Kind::NonImage) ++info.non_image;
    else series[s.series_uid].push_back(std::move(s));
  }
  const std::string skipped = std::to_string(info.files) + " files: " + std::to_string(info.not_dicom) +
                              " not DICOM, " + std::to_string(info.non_image) + " DICOM without an image";
  if (series.empty()) return error_in_file(folder, "no DICOM image series (" + skipped + ")");

  std::vector<DicomSeriesSummary> all;
  for (const auto& [uid, slices] : series)
    all.push_back({uid, slices.front().modality, slices.front().description, slices.size()});
  std::stable_sort(all.begin(), all.end(), [](const auto& a, const auto& b) { return a.slices > b.slices; });
  std::string chosen = all.front().uid;
  if (!opt.series_uid.empty()) {
    if (!series.count(opt.series_uid)) {
      std::string list;
      for (const auto& s : all) add_note(list, s.uid + " (" + std::to_string(s.slices) + " slices)");
      return error_in_file(folder, "no series " + q(opt.series_uid) + " here; the series are: " + list,
                           ErrorCode::InvalidArgument);
    }
    chosen = opt.series_uid;
  }
  for (const auto& s : all) {
    if (s.uid == chosen) info.series = s;
    else info.other_series.push_back(s);
  }
  if (info.not_dicom || info.non_image) add_note(info.warnings, "skipped " + std::to_string(info.not_dicom + info.non_image) + " of " + skipped);
  for (const auto& s : info.other_series)
    add_note(info.warnings, "also series " + s.uid + " (" + s.modality + ", " + std::to_string(s.slices) +
                                " slices" + (s.description.empty() ? "" : ", " + q(s.description)) +
                                "): choose it with --series");

  std::vector<Slice>& sl = series[chosen];
  if (Status s = order_slices(sl, sources, opt); !s) return s;
  const Slice& f = sl.front();
  info.transfer_syntax = ts_name(f.transfer_syntax);

  Volume v;
  v.dims = {f.cols, f.rows, sl.size()};
  const bool is_signed = f.pixel_representation == 1;
  const ScalarType stored = scalar_type(f.bits_allocated, is_signed);
  const std::uint64_t slice_voxels = std::uint64_t(f.rows) * f.cols;
  const std::uint64_t slice_bytes = slice_voxels * (f.bits_allocated / 8);
  for (const Slice& s : sl) {
    const Source& src = sources[s.source];
    const std::uint64_t bound = s.encapsulated ? std::max(src.size * kMaxCompressionRatio, kMinCompressedBound) : src.size;
    if (slice_bytes > bound)
      return error_in_file(src.name, "Rows x Columns x BitsAllocated / 8 = " + std::to_string(slice_bytes) +
                                         " bytes, more than a " + std::to_string(src.size) + "-byte file can hold" +
                                         (s.encapsulated ? " compressed" : "") + " (absurd dimensions or truncated file)");
  }
  for (const Slice& s : sl)
    if (s.slope != f.slope || s.intercept != f.intercept) info.rescale_per_slice = true;
  v.type = info.rescale_per_slice ? ScalarType::Float32 : stored;
  v.slope = info.rescale_per_slice ? 1.0 : f.slope;
  v.intercept = info.rescale_per_slice ? 0.0 : f.intercept;
  v.data.resize(slice_voxels * sl.size() * v.voxel_bytes());
  std::vector<std::byte> one(info.rescale_per_slice ? slice_bytes : 0);
  for (std::size_t k = 0; k < sl.size(); ++k) {
    const Slice& s = sl[k];
    std::byte* dst = info.rescale_per_slice ? one.data() : v.data.data() + k * slice_bytes;
    if (Status st = decode_slice(sources[s.source], s, dst, slice_bytes, opt); !st) return st;
    switch (f.bits_allocated) {
      case 8: fix_stored_bits<std::int8_t>(dst, slice_voxels, f.bits_stored, is_signed); break;
      case 16: fix_stored_bits<std::int16_t>(dst, slice_voxels, f.bits_stored, is_signed); break;
      default: fix_stored_bits<std::int32_t>(dst, slice_voxels, f.bits_stored, is_signed); break;
    }
    if (info.rescale_per_slice) {
      Volume tmp;
      tmp.type = stored;
      tmp.data = std::move(one);
      for (std::uint64_t n = 0; n < slice_voxels; ++n) {
        const float x = float(tmp.raw(n) * s.slope + s.intercept);
        std::memcpy(v.data.data() + (k * slice_voxels + n) * sizeof(float), &x, sizeof x);
      }
      one = std::move(tmp.data);
    }
  }

  // LPS (DICOM) to RAS (pare's world, as NIfTI's): x and y change sign.
  const auto r = row_dir(f), c = col_dir(f);
  std::array<double, 3> step;
  if (sl.size() > 1) {
    const Slice& l = sl.back();
    for (std::size_t a = 0; a < 3; ++a) step[a] = (l.ipp[a] - f.ipp[a]) / double(sl.size() - 1);
  } else {
    const auto nrm = cross(r, c);
    const double t = f.thickness > 0 ? f.thickness : 1.0;
    for (std::size_t a = 0; a < 3; ++a) step[a] = nrm[a] * t;
    add_note(info.warnings, "a single slice: its thickness is " + (f.thickness > 0 ? fmt(t) + " mm (SliceThickness)" : std::string("unknown, taken as 1 mm")));
  }
  for (std::size_t a = 0; a < 3; ++a) {
    const double sign = a < 2 ? -1.0 : 1.0;
    v.affine[4 * a + 0] = sign * r[a] * f.pixel_spacing[1];
    v.affine[4 * a + 1] = sign * c[a] * f.pixel_spacing[0];
    v.affine[4 * a + 2] = sign * step[a];
    v.affine[4 * a + 3] = sign * f.ipp[a];
  }
  v.update_spacing();
  v.modality = f.modality;
  // note: the CT Image module defines the rescaled values as HU (PS3.3 C.11.1.1.2); writers
  // (GDCM's among them) often put "US", unspecified, which is taken as HU for CT too.
  v.hounsfield = f.modality == "CT" && (f.rescale_type.empty() || f.rescale_type == "HU" || f.rescale_type == "US");
  return v;
}

// The files a DICOMDIR refers to (ReferencedFileID, relative to its folder).
Result<std::vector<Source>> dicomdir_sources(const std::string& path, const DicomReadOptions& opt) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status(ErrorCode::IoError, path + ": cannot open");
  std::ostringstream all;
  all << f.rdbuf();
  if (f.bad()) return Status(ErrorCode::IoError, path + ": cannot read");
  const std::string bytes = std::move(all).str();
  auto reply = ask_gdcm(kDicomdirOp, bytes, path, opt.file_timeout_seconds, 2 * bytes.size() + kReplySlack);
  if (!reply) return reply.status();
  WireIn in{reply.value()};
  switch (in.u8()) {
    case kDirOk: break;
    case kDirUnreadable: return error_in_file(path, "not a DICOM file (GDCM cannot read it as a DICOMDIR)");
    case kNoRecords: return error_in_file(path, "no DirectoryRecordSequence: not a DICOMDIR");
    case kRecordsUnreadable: return error_in_file(path, "the DirectoryRecordSequence cannot be read");
    case kDirException: {
      const std::string_view what = in.str();
      if (!in.ok) return garbled(path);
      return error_in_file(path, "GDCM failed on the DICOMDIR: " + std::string(what));
    }
    default: return garbled(path);
  }
  const std::uint64_t count = in.u64();
  if (!in.ok || count > in.s.size() / 8) return garbled(path);
  std::vector<Source> out;
  const fs::path dir = fs::path(path).parent_path();
  for (std::uint64_t n = 0; n < count; ++n) {
    std::string id(in.str());
    if (!in.ok) return garbled(path);
    std::replace(id.begin(), id.end(), '\\', '/');
    Source s;
    s.name = (dir / id).string();
    std::error_code ec;
    s.size = fs::file_size(s.name, ec);
    if (ec) return error_in_file(path, "refers to " + s.name + ", which cannot be read: " + ec.message(), ErrorCode::IoError);
    out.push_back(std::move(s));
  }
  if (out.empty()) return error_in_file(path, "the DICOMDIR refers to no files");
  return out;
}

bool named_dicomdir(std::string_view path) {
  const std::string base = fs::path(path).filename().string();
  if (base.size() != 8) return false;
  for (std::size_t k = 0; k < 8; ++k)
    if (std::toupper(static_cast<unsigned char>(base[k])) != "DICOMDIR"[k]) return false;
  return true;
}

}  // namespace

bool is_dicom_path(std::string_view path) {
  if (path.empty()) return false;
  if (named_dicomdir(path)) return true;
  std::error_code ec;
  return fs::is_directory(fs::path(path), ec);
}

Result<Volume> read_dicom_series(const std::string& path, const DicomReadOptions& options, DicomInfo* info) {
  DicomInfo local;
  DicomInfo& inf = info ? *info : local;
  inf = DicomInfo{};
  std::error_code ec;
  std::vector<Source> sources;
  if (fs::is_directory(path, ec)) {
    fs::recursive_directory_iterator it(path, fs::directory_options::skip_permission_denied, ec), end;
    if (ec) return Status(ErrorCode::IoError, path + ": cannot list: " + ec.message());
    for (; it != end; it.increment(ec)) {
      if (ec) return Status(ErrorCode::IoError, path + ": cannot list: " + ec.message());
      if (!it->is_regular_file(ec)) continue;
      Source s;
      s.name = it->path().string();
      s.size = it->file_size(ec);
      if (ec) continue;
      sources.push_back(std::move(s));
    }
    // Sorted names only make the scan (and its messages) reproducible; slices are ordered by position.
    std::sort(sources.begin(), sources.end(), [](const Source& a, const Source& b) { return a.name < b.name; });
  } else {
    auto d = dicomdir_sources(path, options);
    if (!d) return d.status();
    sources = std::move(d.value());
  }
  return read_sources(sources, path, options, inf);
}

Result<Volume> read_dicom_from_memory(std::span<const DicomMemoryFile> files, std::string_view folder_name,
                                      const DicomReadOptions& options, DicomInfo* info) {
  DicomInfo local;
  DicomInfo& inf = info ? *info : local;
  inf = DicomInfo{};
  std::vector<Source> sources;
  for (const DicomMemoryFile& f : files) {
    Source s;
    s.name = f.name;
    s.bytes = f.bytes;
    s.in_memory = true;
    s.size = f.bytes.size();
    sources.push_back(std::move(s));
  }
  return read_sources(sources, std::string(folder_name), options, inf);
}

}  // namespace pare::io
