// STL reader and writer.
//
// Spec: 3D Systems, "StereoLithography Interface Specification" (1988/1989),
// summarised at https://www.fabbers.com/tech/STL_Format .
// Binary: 80-byte header, uint32 triangle count, then per triangle 12 float32
// (normal, three corners) and a uint16 "attribute byte count", little endian.
// ASCII: "solid NAME", then "facet normal ni nj nk / outer loop / vertex x y z
// (x3) / endloop / endfacet" repeated, "endsolid NAME".
//
// Detection: many binary files start their header with "solid", so a file is
// binary whenever its size is exactly 84 + 50 * (count at byte 80), otherwise
// ASCII if it starts with "solid", otherwise binary (and then wrong in size).
// Keywords are matched case-insensitively; several solids in one file are
// merged; an "outer loop" with more than three vertices is fan-triangulated.
//
// STL has no shared vertices: corners are welded by exact position (bitwise
// equal floats, -0.0 == 0.0), numbered in first-use order so output is
// deterministic. A triangle whose corners weld together is dropped before any
// of its corners create a vertex, so dropping never leaves unused vertices.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "io_common.h"

namespace pare::io::detail {
namespace {

// Open-addressing map from a canonical position to its vertex index: the
// corner count is known up front, and std::unordered_map's node per entry
// would dominate the read time of a large STL.
class Welder {
 public:
  // At most half full for max_vertices distinct positions, so probing always
  // ends; `grow` starts smaller and doubles when half full instead.
  Welder(Mesh& mesh, std::size_t max_vertices, bool grow = false) : mesh_(mesh), grow_(grow) {
    std::size_t cap = 16;
    while (cap < 2 * (grow ? std::min<std::size_t>(max_vertices, 1 << 16) : max_vertices)) cap *= 2;
    slots_.assign(cap, kInvalidVertex);
    mask_ = cap - 1;
  }

  static void canonical(const float in[3], std::uint32_t out[3]) {
    for (int k = 0; k < 3; ++k) {
      std::memcpy(&out[k], &in[k], 4);
      if (out[k] == 0x80000000u) out[k] = 0;  // -0.0 welds with 0.0
    }
  }

  static std::size_t hash(const std::uint32_t key[3]) {
    std::uint64_t h = (std::uint64_t{key[0]} * 0x9E3779B97F4A7C15ull) ^
                      (std::uint64_t{key[1]} * 0xC2B2AE3D27D4EB4Full) ^ (std::uint64_t{key[2]} * 0x165667B19E3779F9ull);
    h ^= h >> 29;
    return static_cast<std::size_t>(h);
  }

  VertexIndex vertex(const std::uint32_t key[3]) {
    if (grow_ && 2 * (mesh_.vertex_count() + 1) > slots_.size()) rehash();
    std::size_t i = hash(key) & mask_;
    for (;;) {
      const VertexIndex v = slots_[i];
      if (v == kInvalidVertex) break;
      std::uint32_t have[3];
      canonical(&mesh_.positions[3 * std::size_t{v}], have);
      if (have[0] == key[0] && have[1] == key[1] && have[2] == key[2]) return v;
      i = (i + 1) & mask_;
    }
    const auto v = static_cast<VertexIndex>(mesh_.vertex_count());
    float f[3];
    std::memcpy(f, key, 12);
    mesh_.positions.insert(mesh_.positions.end(), f, f + 3);
    slots_[i] = v;
    return v;
  }

 private:
  void rehash() {
    slots_.assign(2 * slots_.size(), kInvalidVertex);
    mask_ = slots_.size() - 1;
    for (std::size_t v = 0; v < mesh_.vertex_count(); ++v) {
      std::uint32_t key[3];
      canonical(&mesh_.positions[3 * v], key);
      std::size_t i = hash(key) & mask_;
      while (slots_[i] != kInvalidVertex) i = (i + 1) & mask_;
      slots_[i] = VertexIndex(v);
    }
  }

  Mesh& mesh_;
  bool grow_;
  std::vector<VertexIndex> slots_;
  std::size_t mask_ = 0;
};

class TriangleSink {
 public:
  TriangleSink(Mesh& mesh, std::size_t max_vertices, ReadInfo& info)
      : mesh_(mesh), weld_(mesh, max_vertices), info_(info) {}

  void triangle(const float c0[3], const float c1[3], const float c2[3]) {
    std::uint32_t k[3][3];
    Welder::canonical(c0, k[0]);
    Welder::canonical(c1, k[1]);
    Welder::canonical(c2, k[2]);
    auto same = [](const std::uint32_t* a, const std::uint32_t* b) {
      return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
    };
    if (same(k[0], k[1]) || same(k[1], k[2]) || same(k[0], k[2])) {
      ++info_.dropped_degenerate_faces;
      return;
    }
    for (auto& key : k) mesh_.triangles.push_back(weld_.vertex(key));
  }
  void finish() { info_.welded_vertices = mesh_.triangles.size() - mesh_.vertex_count(); }

 private:
  Mesh& mesh_;
  Welder weld_;
  ReadInfo& info_;
};

bool finite3(const float* p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

std::uint64_t binary_count(Bytes b) { return b.size() >= 84 ? load<std::uint32_t>(b.data() + 80) : 0; }

bool starts_with_solid(Bytes b) {
  const std::string_view t = as_text(b);
  std::size_t i = 0;
  while (i < t.size() && (is_space(t[i]) || t[i] == '\n')) ++i;
  if (t.size() - i < 5) return false;
  for (int k = 0; k < 5; ++k)
    if ((t[i + k] | 0x20) != "solid"[k]) return false;
  return t.size() - i == 5 || is_space(t[i + 5]) || t[i + 5] == '\n';
}

bool is_binary(Bytes b) {
  if (b.size() >= 84 && b.size() == 84 + 50 * binary_count(b)) return true;
  return !starts_with_solid(b);
}

Status check_binary_size(Bytes b, std::string_view name) {
  if (b.size() < 84) return error_at_byte(name, b.size(), "binary STL shorter than its 84-byte header");
  const std::uint64_t n = binary_count(b);
  const std::uint64_t expect = 84 + 50 * n;
  if (b.size() != expect) {
    const std::string what = "binary STL header declares " + std::to_string(n) + " triangles (" +
                             std::to_string(expect) + " bytes), but the file has " + std::to_string(b.size()) +
                             " bytes";
    return error_at_byte(name, b.size() < expect ? b.size() : expect, what);
  }
  return Status::ok();
}

// Every triangle's corners in file order, checked finite: f(t, c) for each;
// `every` bytes it is told the offset reached.
template <typename F>
Status each_binary_triangle(Bytes b, std::string_view name, F&& f,
                            const std::function<void(std::size_t)>& release = {}) {
  const std::uint64_t n = binary_count(b);
  const std::byte* p = b.data() + 84;
  for (std::uint64_t t = 0; t < n; ++t, p += 50) {
    float c[9];
    std::memcpy(c, p + 12, 36);
    if constexpr (std::endian::native == std::endian::big)
      for (float& x : c) x = byteswap(x);
    for (int k = 0; k < 3; ++k)
      if (!finite3(c + 3 * k))
        return error_at_byte(name, 84 + 50 * t + 12 + 12 * k,
                             "triangle " + std::to_string(t) + " has a non-finite coordinate");
    PARE_RETURN_IF_ERROR(f(c));
    if (release && (t & 0xFFFF) == 0xFFFF) release(std::size_t(84 + 50 * (t + 1)));
  }
  if (release) release(b.size());
  return Status::ok();
}

Result<Mesh> read_binary(Bytes b, std::string_view name, ReadInfo& info) {
  PARE_RETURN_IF_ERROR(check_binary_size(b, name));
  const std::uint64_t n = binary_count(b);
  Mesh mesh;
  reserve_for_fill(mesh.triangles, 3 * n);
  TriangleSink sink(mesh, 3 * n, info);
  PARE_RETURN_IF_ERROR(each_binary_triangle(b, name, [&](const float* c) {
    sink.triangle(c, c + 3, c + 6);
    return Status::ok();
  }));
  sink.finish();
  return mesh;
}

bool same_key(const std::uint32_t* a, const std::uint32_t* b) { return a[0] == b[0] && a[1] == b[1] && a[2] == b[2]; }

// Whitespace-separated tokens over the whole text, counting lines for messages.
class TokenStream {
 public:
  explicit TokenStream(std::string_view t) : t_(t) {}
  bool next(std::string_view& tok) {
    while (pos_ < t_.size() && (is_space(t_[pos_]) || t_[pos_] == '\n')) {
      if (t_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= t_.size()) return false;
    const std::size_t b = pos_;
    while (pos_ < t_.size() && !is_space(t_[pos_]) && t_[pos_] != '\n') ++pos_;
    tok = t_.substr(b, pos_ - b);
    return true;
  }
  void skip_line() {
    while (pos_ < t_.size() && t_[pos_] != '\n') ++pos_;
  }
  std::size_t line() const { return line_; }
  std::size_t offset() const { return pos_; }

 private:
  std::string_view t_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

bool keyword(std::string_view tok, std::string_view kw) {
  if (tok.size() != kw.size()) return false;
  for (std::size_t i = 0; i < kw.size(); ++i)
    if ((tok[i] | 0x20) != kw[i]) return false;
  return true;
}

// Every triangle of an ASCII STL in file order (a loop of more than three
// corners fanned from its first), f(corners) for each; the facets dropped for
// fewer than three corners and the triangles a fan adds are counted in
// `counts`. Every so many facets `release` is told the offset reached.
template <typename F>
Status each_ascii_triangle(Bytes b, std::string_view name, ReadInfo& counts, F&& f,
                           const std::function<void(std::size_t)>& release = {}) {
  const std::string_view text = as_text(b);
  TokenStream ts(text);
  const std::uint64_t declared = binary_count(b);
  // Control bytes near the start mean a binary file whose header says "solid".
  bool binary_bytes = false;
  for (std::size_t i = 0; i < std::min<std::size_t>(text.size(), 1024); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    binary_bytes = binary_bytes || c < 0x09 || (c > 0x0d && c < 0x20);
  }
  auto fail = [&](std::string what) -> Status {
    if (b.size() >= 84 && binary_bytes)
      what += " (if this is a binary STL that starts with 'solid', its size does not match its " +
              std::to_string(declared) + " triangles)";
    return error_at_line(name, ts.line(), what);
  };
  std::string_view tok;
  std::vector<float> loop;
  std::size_t solids = 0;
  std::uint64_t facets = 0;
  while (ts.next(tok)) {
    if (!keyword(tok, "solid")) return fail("expected 'solid', found " + quoted(tok));
    ++solids;
    ts.skip_line();  // the solid's name
    for (;;) {
      if (!ts.next(tok)) return fail("file ends inside a solid (no 'endsolid')");
      if (keyword(tok, "endsolid")) {
        ts.skip_line();
        break;
      }
      if (!keyword(tok, "facet")) return fail("expected 'facet' or 'endsolid', found " + quoted(tok));
      if (!ts.next(tok)) return fail("file ends inside a facet");
      if (keyword(tok, "normal")) {
        // The normal is recomputed on write; it only has to be numbers (nan is common).
        for (int k = 0; k < 3; ++k) {
          float f;
          if (!ts.next(tok) || !parse_float(tok, f)) return fail("bad facet normal " + quoted(tok));
        }
        if (!ts.next(tok)) return fail("file ends inside a facet");
      }
      if (!keyword(tok, "outer")) return fail("expected 'outer loop', found " + quoted(tok));
      if (!ts.next(tok) || !keyword(tok, "loop")) return fail("expected 'loop' after 'outer'");
      loop.clear();
      for (;;) {
        if (!ts.next(tok)) return fail("file ends inside a facet");
        if (keyword(tok, "endloop")) break;
        if (!keyword(tok, "vertex")) return fail("expected 'vertex' or 'endloop', found " + quoted(tok));
        for (int k = 0; k < 3; ++k) {
          float f;
          if (!ts.next(tok) || !parse_float(tok, f)) return fail("bad vertex coordinate " + quoted(tok));
          if (!std::isfinite(f)) return fail("non-finite vertex coordinate " + quoted(tok));
          loop.push_back(f);
        }
      }
      if (!ts.next(tok) || !keyword(tok, "endfacet")) return fail("expected 'endfacet'");
      if (release && (++facets & 0xFFFF) == 0) release(ts.offset());
      const std::size_t corners = loop.size() / 3;
      if (corners < 3) {
        ++counts.dropped_degenerate_faces;
        continue;
      }
      counts.extra_triangles_from_polygons += corners - 3;
      for (std::size_t k = 1; k + 1 < corners; ++k) {
        float c[9];
        std::memcpy(c, &loop[0], 12);
        std::memcpy(c + 3, &loop[3 * k], 24);
        PARE_RETURN_IF_ERROR(f(static_cast<const float*>(c)));
      }
    }
  }
  if (solids == 0) return fail("no 'solid' in an ASCII STL");
  if (release) release(b.size());
  return Status::ok();
}

// Every vertex needs "vertex a b c" plus a separator, at least 13 bytes: that
// bounds the distinct positions of an ASCII STL, hence its weld table.
std::size_t ascii_max_vertices(Bytes b) { return b.size() / 13 + 3; }

Result<Mesh> read_ascii(Bytes b, std::string_view name, ReadInfo& info) {
  Mesh mesh;
  TriangleSink sink(mesh, ascii_max_vertices(b), info);
  PARE_RETURN_IF_ERROR(each_ascii_triangle(b, name, info, [&](const float* c) {
    sink.triangle(c, c + 3, c + 6);
    return Status::ok();
  }));
  sink.finish();
  return mesh;
}

// An STL handed over as read_stl reads it, without its triangles in memory:
// `each(f, release, counts)` runs f over the file's triangles (corners, in
// file order) and is called twice. The first pass welds the corners in
// first-use order, as TriangleSink numbers them, and hands the vertices over;
// the second finds every corner again and hands the triangles over in blocks.
template <typename Each>
Status stream_welded(Each&& each, std::size_t max_vertices, ReadInfo& info, const PlyStream& stream) {
  Mesh welded;
  Welder weld(welded, max_vertices, true);
  std::uint64_t kept = 0;
  auto keys = [](const float* c, std::uint32_t k[3][3]) {
    for (int j = 0; j < 3; ++j) Welder::canonical(c + 3 * j, k[j]);
    return !(same_key(k[0], k[1]) || same_key(k[1], k[2]) || same_key(k[0], k[2]));
  };
  PARE_RETURN_IF_ERROR(each(
      [&](const float* c) {
        std::uint32_t k[3][3];
        if (!keys(c, k)) {
          ++info.dropped_degenerate_faces;
          return Status::ok();
        }
        for (auto& key : k) weld.vertex(key);
        ++kept;
        return Status::ok();
      },
      stream.release, info));
  info.welded_vertices = 3 * kept - welded.vertex_count();
  {
    Mesh vertices;
    vertices.positions = welded.positions;  // the welder keeps its own for the second pass
    PARE_RETURN_IF_ERROR(stream.vertices(vertices));
  }
  const std::size_t block = 3 * std::max<std::size_t>(1, stream.block_triangles);
  std::vector<VertexIndex> tris;
  tris.reserve(std::min<std::size_t>(block, 3 * kept));
  ReadInfo again;  // the first pass counted the file already
  PARE_RETURN_IF_ERROR(each(
      [&](const float* c) {
        std::uint32_t k[3][3];
        if (!keys(c, k)) return Status::ok();
        for (auto& key : k) tris.push_back(weld.vertex(key));
        if (tris.size() < block) return Status::ok();
        Status s = stream.triangles(tris);
        tris.clear();
        return s;
      },
      stream.release, again));
  if (!tris.empty()) PARE_RETURN_IF_ERROR(stream.triangles(tris));
  return Status::ok();
}

// The unit normal of a triangle, computed in double; zero when degenerate.
void facet_normal(const float* a, const float* b, const float* c, float n[3]) {
  const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  const double v[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
  double w[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
  const double len = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  for (int k = 0; k < 3; ++k) n[k] = len > 0 && std::isfinite(len) ? static_cast<float>(w[k] / len) : 0.0f;
}

}  // namespace

bool looks_like_stl(Bytes bytes) {
  return (bytes.size() >= 84 && bytes.size() == 84 + 50 * binary_count(bytes)) || starts_with_solid(bytes);
}

Status stream_stl(Bytes b, std::string_view name, ReadInfo& info, const PlyStream& stream) {
  info.binary = is_binary(b);
  if (!info.binary)
    return stream_welded(
        [&](auto&& f, const std::function<void(std::size_t)>& release, ReadInfo& counts) {
          return each_ascii_triangle(b, name, counts, f, release);
        },
        ascii_max_vertices(b), info, stream);
  PARE_RETURN_IF_ERROR(check_binary_size(b, name));
  return stream_welded(
      [&](auto&& f, const std::function<void(std::size_t)>& release, ReadInfo&) {
        return each_binary_triangle(b, name, f, release);
      },
      3 * binary_count(b), info, stream);
}

Result<Mesh> read_stl(Bytes bytes, std::string_view name, ReadInfo& info) {
  info.binary = is_binary(bytes);
  return info.binary ? read_binary(bytes, name, info) : read_ascii(bytes, name, info);
}

Status encode_stl(const Mesh& mesh, Encoding encoding, OutBuffer& out) {
  if (encoding == Encoding::BinaryBigEndian)
    return Status(ErrorCode::InvalidArgument, "STL has no big-endian encoding");
  const std::size_t nt = mesh.triangle_count();
  const float* p = mesh.positions.data();
  const VertexIndex* t = mesh.triangles.data();
  if (encoding == Encoding::Ascii) {
    out.put("solid pare\n");
    for (std::size_t i = 0; i < nt; ++i) {
      const float* c[3] = {p + 3 * std::size_t{t[3 * i]}, p + 3 * std::size_t{t[3 * i + 1]},
                           p + 3 * std::size_t{t[3 * i + 2]}};
      float n[3];
      facet_normal(c[0], c[1], c[2], n);
      out.put("  facet normal ");
      for (int k = 0; k < 3; ++k) {
        if (k) out.put(' ');
        out.put_float(n[k]);
      }
      out.put("\n    outer loop\n");
      for (const float* v : c) {
        out.put("      vertex ");
        out.put_float(v[0]);
        out.put(' ');
        out.put_float(v[1]);
        out.put(' ');
        out.put_float(v[2]);
        out.put('\n');
      }
      out.put("    endloop\n  endfacet\n");
      if (!out.flush_if_full()) return out.status();
    }
    out.put("endsolid pare\n");
    return out.status();
  }
  if (nt > 0xFFFFFFFFu) return Status(ErrorCode::InvalidArgument, "binary STL holds at most 2^32-1 triangles");
  // The header must not start with "solid", or readers that sniff would take it for ASCII.
  std::string header = "binary STL written by pare";
  header.resize(80, ' ');
  out.put(header);
  out.put_binary(static_cast<std::uint32_t>(nt), false);
  std::string& buf = out.buf();
  for (std::size_t i = 0; i < nt; ++i) {
    float rec[12];
    const float* c[3] = {p + 3 * std::size_t{t[3 * i]}, p + 3 * std::size_t{t[3 * i + 1]},
                         p + 3 * std::size_t{t[3 * i + 2]}};
    facet_normal(c[0], c[1], c[2], rec);
    for (int k = 0; k < 3; ++k) std::memcpy(rec + 3 + 3 * k, c[k], 12);
    if constexpr (std::endian::native == std::endian::big)
      for (float& f : rec) f = byteswap(f);
    char bytes[50];
    std::memcpy(bytes, rec, 48);
    bytes[48] = bytes[49] = 0;
    buf.append(bytes, 50);
    if (!out.flush_if_full()) return out.status();
  }
  return out.status();
}

}  // namespace pare::io::detail
