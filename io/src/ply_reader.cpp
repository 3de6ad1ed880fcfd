// PLY reader: the body after the header (ply.cpp), binary or ASCII, into a
// Mesh or a stream of vertex and triangle blocks.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include "ply_format.h"
#include "pare/core/release.h"

namespace pare::io::detail {
namespace {

// ---- vertices ------------------------------------------------------------

// Property-name groups that become one semantic attribute.
struct Group {
  AttributeSemantic semantic;
  std::array<const char*, 4> names;
  int required;
  int optional_extra;
};

constexpr Group kGroups[] = {
    {AttributeSemantic::Color, {"red", "green", "blue", "alpha"}, 3, 1},
    {AttributeSemantic::Color, {"diffuse_red", "diffuse_green", "diffuse_blue", "diffuse_alpha"}, 3, 1},
    {AttributeSemantic::Normal, {"nx", "ny", "nz", nullptr}, 3, 0},
    {AttributeSemantic::Normal, {"normal_x", "normal_y", "normal_z", nullptr}, 3, 0},
    {AttributeSemantic::TexCoord, {"u", "v", nullptr, nullptr}, 2, 0},
    {AttributeSemantic::TexCoord, {"s", "t", nullptr, nullptr}, 2, 0},
    {AttributeSemantic::TexCoord, {"texture_u", "texture_v", nullptr, nullptr}, 2, 0},
    {AttributeSemantic::TexCoord, {"texture_s", "texture_t", nullptr, nullptr}, 2, 0},
};

// How one vertex record becomes a position and attribute values. Scalars are
// first packed in property order (no lists) in host byte order; for a binary
// file without lists in host order that packed record is the file record itself.
struct VertexPlan {
  std::vector<std::size_t> slot;  // per property: offset in the packed record (lists: unused)
  std::size_t packed = 0;
  std::array<std::size_t, 3> off{};
  std::array<ScalarType, 3> type{};
  bool float_xyz_contiguous = false;
  struct Copy {
    std::size_t src;
    std::uint32_t attr;
    std::uint32_t dst;  // byte offset within the attribute's per-vertex value
    std::uint32_t size;
  };
  std::vector<Copy> copies;
  // After the attributes are sized: where each copy writes, and its stride.
  std::vector<std::byte*> dst_base;
  std::vector<std::size_t> dst_stride;
};

Status make_vertex_plan(const Element& e, std::string_view name, std::size_t header_line, VertexPlan& plan, Mesh& mesh,
                        ReadInfo& info) {
  plan.slot.assign(e.props.size(), 0);
  int xyz[3] = {-1, -1, -1};
  std::vector<int> scalar_index;  // props eligible as attributes
  for (std::size_t i = 0; i < e.props.size(); ++i) {
    const Prop& p = e.props[i];
    if (p.list) {
      add_note(info.dropped_attributes, "vertex list property " + quoted(p.name) + " skipped");
      continue;
    }
    plan.slot[i] = plan.packed;
    plan.packed += scalar_size(p.type);
    if (p.name == "x")
      xyz[0] = static_cast<int>(i);
    else if (p.name == "y")
      xyz[1] = static_cast<int>(i);
    else if (p.name == "z")
      xyz[2] = static_cast<int>(i);
    else
      scalar_index.push_back(static_cast<int>(i));
  }
  for (int k = 0; k < 3; ++k) {
    if (xyz[k] < 0)
      return error_at_line(name, header_line, std::string("vertex element has no scalar property '") + "xyz"[k] + "'");
    plan.off[k] = plan.slot[xyz[k]];
    plan.type[k] = e.props[xyz[k]].type;
  }
  plan.float_xyz_contiguous = plan.type[0] == ScalarType::Float32 && plan.type[1] == ScalarType::Float32 &&
                              plan.type[2] == ScalarType::Float32 && plan.off[1] == plan.off[0] + 4 &&
                              plan.off[2] == plan.off[0] + 8;

  auto find = [&](const char* n) -> int {
    for (int i : scalar_index)
      if (e.props[i].name == n) return i;
    return -1;
  };
  std::vector<bool> claimed(e.props.size(), false);
  struct Pending {
    int first;  // property index that orders the attribute
    VertexAttribute attr;
    std::vector<int> props;
  };
  std::vector<Pending> pending;
  bool have_semantic[4] = {false, false, false, false};
  for (const Group& g : kGroups) {
    if (have_semantic[static_cast<int>(g.semantic)]) continue;
    std::vector<int> idx;
    for (int k = 0; k < g.required; ++k) idx.push_back(find(g.names[k]));
    if (std::find(idx.begin(), idx.end(), -1) != idx.end()) continue;
    const ScalarType t = e.props[idx[0]].type;
    bool same = true;
    for (int i : idx) same = same && e.props[i].type == t && !claimed[i];
    if (!same) continue;
    if (g.semantic != AttributeSemantic::Color && is_integer_type(t)) continue;
    for (int k = g.required; k < g.required + g.optional_extra; ++k) {
      const int i = find(g.names[k]);
      if (i >= 0 && e.props[i].type == t && !claimed[i]) idx.push_back(i);
    }
    Pending p;
    p.first = *std::min_element(idx.begin(), idx.end());
    p.attr.name = semantic_attr_name(g.semantic);
    p.attr.semantic = g.semantic;
    p.attr.type = t;
    p.attr.components = static_cast<std::uint32_t>(idx.size());
    for (int i : idx) {
      p.attr.component_names.push_back(e.props[i].name);
      claimed[i] = true;
    }
    p.props = idx;
    pending.push_back(std::move(p));
    have_semantic[static_cast<int>(g.semantic)] = true;
  }
  for (int i : scalar_index) {
    if (claimed[i]) continue;
    Pending p;
    p.first = i;
    p.attr.name = e.props[i].name;
    p.attr.semantic = AttributeSemantic::Generic;
    p.attr.type = e.props[i].type;
    p.attr.components = 1;
    p.attr.component_names = {e.props[i].name};
    p.props = {i};
    pending.push_back(std::move(p));
  }
  // File order, so writing back reproduces the file's property order where the
  // groups allow it.
  std::sort(pending.begin(), pending.end(), [](const Pending& a, const Pending& b) { return a.first < b.first; });
  for (Pending& p : pending) {
    const auto a = static_cast<std::uint32_t>(mesh.attributes.size());
    const std::size_t s = scalar_size(p.attr.type);
    for (std::size_t c = 0; c < p.props.size(); ++c)
      plan.copies.push_back(
          {plan.slot[p.props[c]], a, static_cast<std::uint32_t>(c * s), static_cast<std::uint32_t>(s)});
    mesh.attributes.push_back(std::move(p.attr));
  }
  return Status::ok();
}

constexpr const char* kBadCoordinate = " has a coordinate that is not finite or does not fit in a float";

// Converts one coordinate to float; false when it is not finite or does not fit.
inline bool coord_to_float(const std::byte* p, ScalarType t, float& out) {
  if (t == ScalarType::Float32) {
    out = load<float>(p);
    return std::isfinite(out);
  }
  const double d = scalar_as_double(p, t);
  // A double beyond float range would make the conversion undefined.
  if (!std::isfinite(d) || std::fabs(d) > double(std::numeric_limits<float>::max())) return false;
  out = static_cast<float>(d);
  return true;
}

class VertexStore {
 public:
  VertexStore(const VertexPlan& plan, Mesh& mesh) : plan_(plan), pos_(mesh.positions.data()) {}

  // False when the coordinates are not finite float values.
  bool store(const std::byte* rec, std::size_t v) {
    float xyz[3];
    if (plan_.float_xyz_contiguous) {
      std::memcpy(xyz, rec + plan_.off[0], 12);
      if (!(std::isfinite(xyz[0]) && std::isfinite(xyz[1]) && std::isfinite(xyz[2]))) return false;
    } else {
      for (int k = 0; k < 3; ++k)
        if (!coord_to_float(rec + plan_.off[k], plan_.type[k], xyz[k])) return false;
    }
    std::memcpy(pos_ + 3 * v, xyz, 12);
    for (std::size_t c = 0; c < plan_.copies.size(); ++c) {
      const VertexPlan::Copy& cp = plan_.copies[c];
      std::memcpy(plan_.dst_base[c] + v * plan_.dst_stride[c], rec + cp.src, cp.size);
    }
    return true;
  }

 private:
  const VertexPlan& plan_;
  float* pos_;
};

// ---- faces ---------------------------------------------------------------

class FaceBuilder {
 public:
  FaceBuilder(std::vector<VertexIndex>& tris, ReadInfo& info, PlyStream* stream)
      : tris_(tris), info_(info), stream_(stream) {}

  // Polled every few thousand faces: hands a full block to the stream, once
  // the vertices it refers to have been handed over.
  Status poll(std::size_t offset) {
    if (!stream_ || !ready_ || tris_.size() < 3 * stream_->block_triangles) return Status::ok();
    return flush(offset);
  }
  Status flush(std::size_t offset) {
    if (!stream_ || !ready_) return Status::ok();
    if (!tris_.empty()) {
      PARE_RETURN_IF_ERROR(stream_->triangles(tris_));
      tris_.clear();
    }
    if (stream_->release) stream_->release(offset);
    return Status::ok();
  }
  void vertices_ready() { ready_ = true; }
  // True every min(block, kPollEvery) faces: when poll() is due.
  bool due() {
    if (--countdown_ != 0) return false;
    countdown_ =
        stream_ ? std::min<std::uint64_t>(kPollEvery, std::max<std::size_t>(1, stream_->block_triangles)) : kPollEvery;
    return true;
  }

  void triangle(VertexIndex a, VertexIndex b, VertexIndex c) {
    if (a == b || b == c || a == c) {
      ++info_.dropped_degenerate_faces;
      return;
    }
    tris_.push_back(a);
    tris_.push_back(b);
    tris_.push_back(c);
  }
  void polygon(const VertexIndex* idx, std::size_t n) {
    if (n < 3) {
      ++info_.dropped_degenerate_faces;
      return;
    }
    info_.extra_triangles_from_polygons += n - 3;
    for (std::size_t k = 1; k + 1 < n; ++k) triangle(idx[0], idx[k], idx[k + 1]);
  }

  static constexpr std::uint64_t kPollEvery = 4096;

 private:
  std::vector<VertexIndex>& tris_;
  ReadInfo& info_;
  PlyStream* stream_;
  bool ready_ = false;
  std::uint64_t countdown_ = 1;
};

std::string index_error(std::uint64_t face, std::int64_t index, std::uint64_t vertex_count) {
  return "face " + std::to_string(face) + ": vertex index " + std::to_string(index) + " out of range (" +
         std::to_string(vertex_count) + " vertices)";
}

int find_index_list(const Element& e) {
  for (std::size_t i = 0; i < e.props.size(); ++i)
    if (e.props[i].list && (e.props[i].name == "vertex_indices" || e.props[i].name == "vertex_index"))
      return static_cast<int>(i);
  return -1;
}

// ---- binary body ---------------------------------------------------------

class BinaryBody {
 public:
  BinaryBody(Bytes bytes, std::size_t pos, bool swap, std::string_view name)
      : base_(bytes.data()), size_(bytes.size()), pos_(pos), swap_(swap), name_(name) {}

  std::size_t pos() const { return pos_; }
  std::size_t left() const { return size_ - pos_; }
  const std::byte* here() const { return base_ + pos_; }

  Status truncated(const Element& e, std::uint64_t record) const {
    return error_at_byte(
        name_, size_, "file ends inside " + e.name + " " + std::to_string(record) + " of " + std::to_string(e.count));
  }

  // Reads a list count at the cursor, checks that its items fit, and advances past the count.
  Status list_count(const Element& e, std::uint64_t record, const Prop& p, std::uint64_t& n) {
    const std::size_t cs = scalar_size(p.count_type);
    if (left() < cs) return truncated(e, record);
    std::byte tmp[8];
    std::memcpy(tmp, here(), cs);
    if (swap_) swap_bytes_inplace(tmp, cs);
    const std::int64_t v = scalar_as_int(tmp, p.count_type);
    if (v < 0)
      return error_at_byte(name_, pos_,
                           e.name + " " + std::to_string(record) + ": negative list count " + std::to_string(v));
    pos_ += cs;
    n = static_cast<std::uint64_t>(v);
    if (n > left() / scalar_size(p.type)) return truncated(e, record);
    return Status::ok();
  }

  // Copies the scalars of one record into `packed` (host order) and skips its lists.
  Status record(const Element& e, std::uint64_t r, const VertexPlan* plan, std::byte* packed) {
    for (std::size_t i = 0; i < e.props.size(); ++i) {
      const Prop& p = e.props[i];
      if (p.list) {
        std::uint64_t n;
        PARE_RETURN_IF_ERROR(list_count(e, r, p, n));
        pos_ += n * scalar_size(p.type);
        continue;
      }
      const std::size_t s = scalar_size(p.type);
      if (left() < s) return truncated(e, r);
      if (plan) {
        std::memcpy(packed + plan->slot[i], here(), s);
        if (swap_) swap_bytes_inplace(packed + plan->slot[i], s);
      }
      pos_ += s;
    }
    return Status::ok();
  }

  Status skip_element(const Element& e) {
    if (e.props.empty()) return Status::ok();
    if (!e.has_list) {
      // Counts were checked against the file size already, but stay safe on overflow.
      if (e.count > left() / e.scalar_bytes) return truncated(e, left() / e.scalar_bytes);
      pos_ += e.count * e.scalar_bytes;
      return Status::ok();
    }
    for (std::uint64_t r = 0; r < e.count; ++r) PARE_RETURN_IF_ERROR(record(e, r, nullptr, nullptr));
    return Status::ok();
  }

  // `release` (streaming) hears every million vertices that the bytes
  // before the cursor are done with.
  Status vertices(const Element& e, const VertexPlan& plan, Mesh& mesh,
                  const std::function<void(std::size_t)>* release = nullptr) {
    VertexStore store(plan, mesh);
    std::vector<std::byte> packed(plan.packed + 8);
    auto bad_coord = [&](std::uint64_t v, std::size_t at) {
      return error_at_byte(name_, at, "vertex " + std::to_string(v) + kBadCoordinate);
    };
    // note: at 136M triangles the vertex records are 800 MB of mapped pages,
    // resident until dropped, beside the 800 MB of positions made from them.
    constexpr std::uint64_t kReleaseEvery = std::uint64_t{1} << 20;
    auto done_with = [&](std::uint64_t v, std::size_t at) {
      if (release && *release && (v + 1) % kReleaseEvery == 0) (*release)(at);
    };
    if (!e.has_list) {
      const std::size_t rs = e.scalar_bytes;
      if (e.count > left() / rs) return truncated(e, left() / rs);
      const std::byte* p = here();
      if (!swap_) {
        for (std::uint64_t v = 0; v < e.count; ++v) {
          if (!store.store(p + v * rs, v)) return bad_coord(v, pos_ + v * rs);
          done_with(v, pos_ + (v + 1) * rs);
        }
      } else {
        std::vector<std::pair<std::size_t, std::size_t>> scalars;  // offset, size
        for (std::size_t i = 0; i < e.props.size(); ++i)
          scalars.emplace_back(plan.slot[i], scalar_size(e.props[i].type));
        for (std::uint64_t v = 0; v < e.count; ++v) {
          std::memcpy(packed.data(), p + v * rs, rs);
          for (const auto& [o, s] : scalars) swap_bytes_inplace(packed.data() + o, s);
          if (!store.store(packed.data(), v)) return bad_coord(v, pos_ + v * rs);
          done_with(v, pos_ + (v + 1) * rs);
        }
      }
      pos_ += e.count * rs;
      return Status::ok();
    }
    for (std::uint64_t v = 0; v < e.count; ++v) {
      const std::size_t at = pos_;
      PARE_RETURN_IF_ERROR(record(e, v, &plan, packed.data()));
      if (!store.store(packed.data(), v)) return bad_coord(v, at);
      done_with(v, pos_);
    }
    return Status::ok();
  }

  // The common layout: one list property, uchar count, int or uint indices.
  template <bool kSwap>
  Status faces_fast(const Element& e, bool signed_index, std::uint64_t vertex_count, FaceBuilder& out) {
    const std::byte* const end = base_ + size_;
    const std::byte* p = here();
    std::vector<VertexIndex> poly;
    // Sign bit set means negative for int, >= 2^31 for uint; neither is a valid
    // index when vertex_count <= 2^31, and for uint the range check covers it.
    for (std::uint64_t f = 0; f < e.count; ++f) {
      if (out.due()) [[unlikely]] {
        PARE_RETURN_IF_ERROR(out.poll(static_cast<std::size_t>(p - base_)));
      }
      if (p == end) {
        pos_ = static_cast<std::size_t>(p - base_);
        return truncated(e, f);
      }
      const auto n = static_cast<std::size_t>(std::to_integer<std::uint8_t>(*p));
      if (static_cast<std::size_t>(end - p - 1) / 4 < n) {
        pos_ = static_cast<std::size_t>(p - base_);
        return truncated(e, f);
      }
      if (n == 3) {
        std::uint32_t t[3];
        std::memcpy(t, p + 1, 12);
        if constexpr (kSwap) {
          t[0] = byteswap(t[0]);
          t[1] = byteswap(t[1]);
          t[2] = byteswap(t[2]);
        }
        if (t[0] >= vertex_count || t[1] >= vertex_count || t[2] >= vertex_count) [[unlikely]] {
          for (int k = 0; k < 3; ++k)
            if (t[k] >= vertex_count) {
              const std::int64_t shown = signed_index ? std::int64_t{static_cast<std::int32_t>(t[k])} : t[k];
              return error_at_byte(name_, static_cast<std::size_t>(p - base_) + 1 + 4 * k,
                                   index_error(f, shown, vertex_count));
            }
        }
        out.triangle(t[0], t[1], t[2]);
        p += 13;
        continue;
      }
      poly.resize(n);
      for (std::size_t k = 0; k < n; ++k) {
        std::uint32_t t = load<std::uint32_t>(p + 1 + 4 * k);
        if constexpr (kSwap) t = byteswap(t);
        if (t >= vertex_count) {
          const std::int64_t shown = signed_index ? std::int64_t{static_cast<std::int32_t>(t)} : t;
          return error_at_byte(name_, static_cast<std::size_t>(p - base_) + 1 + 4 * k,
                               index_error(f, shown, vertex_count));
        }
        poly[k] = t;
      }
      out.polygon(poly.data(), n);
      p += 1 + 4 * n;
    }
    pos_ = static_cast<std::size_t>(p - base_);
    return Status::ok();
  }

  Status faces(const Element& e, int list_prop, std::uint64_t vertex_count, FaceBuilder& out) {
    const Prop& lp = e.props[list_prop];
    if (e.props.size() == 1 && lp.count_type == ScalarType::UInt8 &&
        (lp.type == ScalarType::Int32 || lp.type == ScalarType::UInt32)) {
      const bool is_signed = lp.type == ScalarType::Int32;
      return swap_ ? faces_fast<true>(e, is_signed, vertex_count, out)
                   : faces_fast<false>(e, is_signed, vertex_count, out);
    }
    if (!is_integer_type(lp.type)) return error_at_line(name_, 0, "");  // unreachable: checked by the caller
    std::vector<VertexIndex> poly;
    const std::size_t is = scalar_size(lp.type);
    for (std::uint64_t f = 0; f < e.count; ++f) {
      if (out.due()) [[unlikely]] {
        PARE_RETURN_IF_ERROR(out.poll(pos_));
      }
      for (std::size_t i = 0; i < e.props.size(); ++i) {
        const Prop& p = e.props[i];
        if (!p.list) {
          const std::size_t s = scalar_size(p.type);
          if (left() < s) return truncated(e, f);
          pos_ += s;
          continue;
        }
        std::uint64_t n;
        PARE_RETURN_IF_ERROR(list_count(e, f, p, n));
        if (static_cast<int>(i) != list_prop) {
          pos_ += n * scalar_size(p.type);
          continue;
        }
        poly.resize(n);
        for (std::uint64_t k = 0; k < n; ++k) {
          std::byte tmp[8];
          std::memcpy(tmp, here(), is);
          if (swap_) swap_bytes_inplace(tmp, is);
          const std::int64_t v = scalar_as_int(tmp, lp.type);
          if (v < 0 || static_cast<std::uint64_t>(v) >= vertex_count)
            return error_at_byte(name_, pos_, index_error(f, v, vertex_count));
          poly[k] = static_cast<VertexIndex>(v);
          pos_ += is;
        }
        out.polygon(poly.data(), n);
      }
    }
    return Status::ok();
  }

 private:
  const std::byte* base_;
  std::size_t size_;
  std::size_t pos_;
  bool swap_;
  std::string_view name_;
};

// ---- ASCII body ----------------------------------------------------------

class AsciiBody {
 public:
  AsciiBody(std::string_view text, std::size_t pos, std::size_t first_line, std::string_view name)
      : text_(text), pos_(pos), line_no_(first_line - 1), name_(name) {}

  // The next line holding anything but whitespace.
  bool next_line(std::string_view& line) {
    while (pos_ < text_.size()) {
      const std::size_t nl = text_.find('\n', pos_);
      const std::size_t end = nl == std::string_view::npos ? text_.size() : nl;
      line = text_.substr(pos_, end - pos_);
      pos_ = nl == std::string_view::npos ? text_.size() : nl + 1;
      ++line_no_;
      if (!Tokenizer(line).rest().empty()) return true;
    }
    return false;
  }
  std::size_t line_no() const { return line_no_; }
  bool at_end() {
    std::string_view l;
    const std::size_t p = pos_, n = line_no_;
    const bool more = next_line(l);
    pos_ = p;
    line_no_ = n;
    return !more;
  }

  Status err(std::string_view what) const { return error_at_line(name_, line_no_, what); }
  Status eof(const Element& e, std::uint64_t r) const {
    return error_at_line(name_, line_no_,
                         "file ends before " + e.name + " " + std::to_string(r) + " of " + std::to_string(e.count));
  }
  Status missing(const Element& e, std::uint64_t r, const Prop& p) const {
    return err(e.name + " " + std::to_string(r) + ": missing value for " + quoted(p.name));
  }
  Status bad(const Element& e, std::uint64_t r, const Prop& p, std::string_view tok) const {
    return err(e.name + " " + std::to_string(r) + ": bad " + type_name(p.type) + " value " + quoted(tok) + " for " +
               quoted(p.name));
  }
  Status extra(const Element& e, std::uint64_t r, std::string_view tok) const {
    return err(e.name + " " + std::to_string(r) + ": unexpected extra value " + quoted(tok));
  }

  Status list_count(const Element& e, std::uint64_t r, const Prop& p, Tokenizer& tk, std::uint64_t& n) {
    std::string_view tok;
    if (!tk.next(tok)) return missing(e, r, p);
    std::int64_t v;
    if (!parse_int(tok, v) || v < type_min(p.count_type) || v > type_max(p.count_type))
      return err(e.name + " " + std::to_string(r) + ": bad list count " + quoted(tok) + " for " + quoted(p.name));
    if (v < 0) return err(e.name + " " + std::to_string(r) + ": negative list count " + quoted(tok));
    n = static_cast<std::uint64_t>(v);
    return Status::ok();
  }

  Status skip_element(const Element& e) {
    if (e.props.empty()) return Status::ok();
    std::string_view line;
    for (std::uint64_t r = 0; r < e.count; ++r)
      if (!next_line(line)) return eof(e, r);
    return Status::ok();
  }

  Status vertices(const Element& e, const VertexPlan& plan, Mesh& mesh) {
    VertexStore store(plan, mesh);
    std::vector<std::byte> packed(plan.packed + 8);
    std::string_view line, tok;
    for (std::uint64_t v = 0; v < e.count; ++v) {
      if (!next_line(line)) return eof(e, v);
      Tokenizer tk(line);
      for (std::size_t i = 0; i < e.props.size(); ++i) {
        const Prop& p = e.props[i];
        if (p.list) {
          std::uint64_t n;
          PARE_RETURN_IF_ERROR(list_count(e, v, p, tk, n));
          for (std::uint64_t k = 0; k < n; ++k) {
            std::byte tmp[8];
            if (!tk.next(tok)) return missing(e, v, p);
            if (!parse_ascii_scalar(tok, p.type, tmp)) return bad(e, v, p, tok);
          }
          continue;
        }
        if (!tk.next(tok)) return missing(e, v, p);
        if (!parse_ascii_scalar(tok, p.type, packed.data() + plan.slot[i])) return bad(e, v, p, tok);
      }
      if (tk.next(tok)) return extra(e, v, tok);
      if (!store.store(packed.data(), v)) return err("vertex " + std::to_string(v) + kBadCoordinate);
    }
    return Status::ok();
  }

  Status faces(const Element& e, int list_prop, std::uint64_t vertex_count, FaceBuilder& out) {
    std::vector<VertexIndex> poly;
    std::string_view line, tok;
    for (std::uint64_t f = 0; f < e.count; ++f) {
      if (out.due()) [[unlikely]] {
        PARE_RETURN_IF_ERROR(out.poll(pos_));
      }
      if (!next_line(line)) return eof(e, f);
      Tokenizer tk(line);
      for (std::size_t i = 0; i < e.props.size(); ++i) {
        const Prop& p = e.props[i];
        std::byte tmp[8];
        if (!p.list) {
          if (!tk.next(tok)) return missing(e, f, p);
          if (!parse_ascii_scalar(tok, p.type, tmp)) return bad(e, f, p, tok);
          continue;
        }
        std::uint64_t n;
        PARE_RETURN_IF_ERROR(list_count(e, f, p, tk, n));
        const bool is_index = static_cast<int>(i) == list_prop;
        // A count can claim more items than the line holds: grow as items arrive.
        if (is_index) poly.clear();
        for (std::uint64_t k = 0; k < n; ++k) {
          if (!tk.next(tok)) return missing(e, f, p);
          if (!parse_ascii_scalar(tok, p.type, tmp)) return bad(e, f, p, tok);
          if (!is_index) continue;
          const std::int64_t v = scalar_as_int(tmp, p.type);
          if (v < 0 || static_cast<std::uint64_t>(v) >= vertex_count) return err(index_error(f, v, vertex_count));
          poly.push_back(static_cast<VertexIndex>(v));
        }
        if (is_index) out.polygon(poly.data(), poly.size());
      }
      if (tk.next(tok)) return extra(e, f, tok);
    }
    return Status::ok();
  }

 private:
  std::string_view text_;
  std::size_t pos_;
  std::size_t line_no_;
  std::string_view name_;
};

}  // namespace

bool looks_like_ply(Bytes bytes) {
  const std::string_view t = as_text(bytes);
  return t.size() >= 4 && t.substr(0, 3) == "ply" && (t[3] == '\n' || t[3] == '\r');
}

Result<Mesh> read_ply(Bytes bytes, std::string_view name, ReadInfo& info, PlyStream* stream) {
  Result<Header> hr = parse_header(bytes, name, info);
  if (!hr) return hr.status();
  const Header& h = *hr;
  const bool binary = h.format != PlyFormat::Ascii;
  info.binary = binary;
  info.big_endian = h.format == PlyFormat::BinaryBig;
  const bool swap = binary && ((h.format == PlyFormat::BinaryBig) != (std::endian::native == std::endian::big));

  // Before reserving anything, every count must fit in the bytes that follow:
  // a binary record takes at least min_binary bytes, an ASCII record at least
  // one character and a separator per property.
  const std::uint64_t body = bytes.size() - h.body_offset;
  // note: the last ASCII record may lack its final newline, hence one byte of slack.
  const std::uint64_t room = binary ? body : body + 1;
  std::uint64_t need = 0;
  for (const Element& e : h.elements) {
    const std::uint64_t min = binary ? e.min_binary : 2 * e.props.size();
    if (min == 0) continue;
    if (e.count > (room - need) / min) {
      const std::string what = "header declares " + std::to_string(e.count) + " " + quoted(e.name) +
                               " elements of at least " + std::to_string(min) + " bytes, but only " +
                               std::to_string(body) + " bytes follow the header";
      return binary ? error_at_byte(name, h.body_offset, what) : error_at_line(name, e.line, what);
    }
    need += e.count * min;
  }

  Mesh mesh;
  const Element* vertex_el = nullptr;
  const Element* face_el = nullptr;
  int list_prop = -1;
  VertexPlan plan;
  for (const Element& e : h.elements) {
    if (e.name == "vertex") {
      vertex_el = &e;
      if (e.count >= kInvalidVertex) return error_at_line(name, e.line, "more than 2^32-2 vertices are not supported");
      PARE_RETURN_IF_ERROR(make_vertex_plan(e, name, e.line, plan, mesh, info));
    } else if (e.name == "face") {
      face_el = &e;
      list_prop = find_index_list(e);
      if (list_prop < 0)
        return error_at_line(name, e.line, "face element has no 'vertex_indices' or 'vertex_index' list");
      if (!is_integer_type(e.props[list_prop].type))
        return error_at_line(name, e.line, "face vertex indices must have an integer type");
      for (std::size_t i = 0; i < e.props.size(); ++i)
        if (static_cast<int>(i) != list_prop)
          add_note(info.dropped_attributes, "face property " + quoted(e.props[i].name) + " skipped");
    } else {
      add_note(info.dropped_attributes, "element " + quoted(e.name) + " (" + std::to_string(e.count) + ") skipped");
    }
  }
  const std::uint64_t vertex_count = vertex_el ? vertex_el->count : 0;
  resize_for_fill(mesh.positions, 3 * vertex_count);
  for (VertexAttribute& a : mesh.attributes) resize_for_fill(a.data, vertex_count * a.stride());
  for (const VertexPlan::Copy& c : plan.copies) {
    if (vertex_count == 0) break;  // no data to point into
    VertexAttribute& a = mesh.attributes[c.attr];
    plan.dst_base.push_back(a.data.data() + c.dst);
    plan.dst_stride.push_back(a.stride());
  }
  if (face_el) {
    // Reserve what the bytes can hold as triangles, not what the header claims:
    // a file of empty faces must not reserve 12 bytes per claimed face.
    const std::uint64_t tri_bytes = binary ? face_el->min_binary + 3 * scalar_size(face_el->props[list_prop].type) : 8;
    std::uint64_t room_for = std::min<std::uint64_t>(face_el->count, body / tri_bytes);
    // A stream holds one block at a time (plus a polygon's fan beyond it).
    if (stream) room_for = std::min<std::uint64_t>(room_for, stream->block_triangles + 256);
    reserve_for_fill(mesh.triangles, 3 * room_for);
  }
  FaceBuilder faces(mesh.triangles, info, stream);
  // Hands the vertices over once they are read (a file without a vertex
  // element has none), so triangles can follow.
  auto after_element = [&](const Element* e, std::size_t offset) -> Status {
    if (!stream || (e != vertex_el && !(vertex_el == nullptr && e == &h.elements.front()))) return Status::ok();
    // Faces read before the vertices wait in the builder's buffer, which is
    // mesh.triangles: keep them out of the hand-over and stream them after.
    std::vector<VertexIndex> held = std::move(mesh.triangles);
    release(mesh.triangles);
    PARE_RETURN_IF_ERROR(stream->vertices(mesh));
    mesh.triangles = std::move(held);
    faces.vertices_ready();
    return faces.flush(offset);
  };
  if (stream && h.elements.empty()) {
    PARE_RETURN_IF_ERROR(stream->vertices(mesh));
    faces.vertices_ready();
  }

  if (binary) {
    BinaryBody b(bytes, h.body_offset, swap, name);
    for (const Element& e : h.elements) {
      Status s = &e == vertex_el ? b.vertices(e, plan, mesh, stream ? &stream->release : nullptr)
                 : &e == face_el ? b.faces(e, list_prop, vertex_count, faces)
                                 : b.skip_element(e);
      if (!s) return s;
      if (s = after_element(&e, b.pos()); !s) return s;
    }
    PARE_RETURN_IF_ERROR(faces.flush(b.pos()));
    if (b.left() > 0) add_note(info.warnings, std::to_string(b.left()) + " bytes after the last element ignored");
  } else {
    AsciiBody a(as_text(bytes), h.body_offset, h.body_line, name);
    for (const Element& e : h.elements) {
      Status s = &e == vertex_el ? a.vertices(e, plan, mesh)
                 : &e == face_el ? a.faces(e, list_prop, vertex_count, faces)
                                 : a.skip_element(e);
      if (!s) return s;
      if (s = after_element(&e, 0); !s) return s;
    }
    PARE_RETURN_IF_ERROR(faces.flush(0));
    if (!a.at_end()) add_note(info.warnings, "text after the last element ignored");
  }
  return mesh;
}

}  // namespace pare::io::detail
