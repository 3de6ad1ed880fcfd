// OBJ reader and writer.
//
// Spec: Wavefront Technologies, "Object Files (.obj)", Advanced Visualizer
// manual, Appendix B1 (version 3.0), as published at
// http://paulbourke.net/dataformats/obj/ . Only polygonal geometry is read:
// "v x y z [w]", "vt u [v [w]]", "vn i j k", "f v[/vt][/vn] ..." with 1-based
// or negative (relative to the elements so far) indices. The common extension
// "v x y z r g b" (vertex colours, as written by MeshLab and ZBrush) is read too.
//
// OBJ indexes positions, texture coordinates and normals separately while the
// Mesh has one index per vertex, so vt/vn survive only when every position uses
// exactly one of them (by index, or by bitwise-equal values) across all faces.
// Otherwise they are dropped and the reason is put in ReadInfo::dropped_attributes;
// splitting vertices instead would change the topology the decimator sees.
//
// Tolerated: CRLF, a missing final newline, runs of spaces and tabs, '#'
// comments anywhere on a line, a UTF-8 byte order mark, '\' line continuation.
// Grouping, material, smoothing, line, point and free-form statements are ignored.
// An unknown statement is an error: that is how a garbage file shows itself.
#include <algorithm>
#include <cmath>

#include "io_common.h"

namespace pare::io::detail {
namespace {

constexpr std::uint32_t kNone = 0xFFFFFFFFu;

bool ignored_keyword(std::string_view k) {
  static constexpr std::string_view kIgnored[] = {
      "g",      "o",      "s",          "usemtl",    "mtllib", "l",     "p",        "vp",       "cstype",
      "deg",    "bmat",   "step",       "curv",      "curv2",  "surf",  "parm",     "trim",     "hole",
      "scrv",   "sp",     "end",        "con",       "mg",     "bevel", "c_interp", "d_interp", "lod",
      "maplib", "usemap", "shadow_obj", "trace_obj", "ctech",  "stech", "call",     "csh"};
  return std::find(std::begin(kIgnored), std::end(kIgnored), k) != std::end(kIgnored);
}

// Follows, for one of vt or vn, which value each position uses.
class Tracker {
 public:
  Tracker(const char* what, std::size_t comps) : what_(what), comps_(comps) {}

  void corner(std::uint32_t v, std::uint32_t t, const std::vector<float>& values) {
    if (!active_) return;
    if (t == kNone) {
      any_without_ = true;
      if (any_with_) stop(std::string("some face corners have ") + what_ + " and some do not");
      return;
    }
    any_with_ = true;
    if (any_without_) {
      stop(std::string("some face corners have ") + what_ + " and some do not");
      return;
    }
    if (of_pos_.size() <= v) of_pos_.resize(std::max<std::size_t>(v + 1, 2 * of_pos_.size()), kNone);
    const std::uint32_t u = of_pos_[v];
    if (u == kNone) {
      of_pos_[v] = t;
    } else if (u != t && std::memcmp(&values[comps_ * u], &values[comps_ * t], comps_ * sizeof(float)) != 0) {
      stop("vertex " + std::to_string(v + 1) + " uses more than one " + what_);
    }
  }

  // The attribute, or nothing (with a note) when the file's values cannot be one per position.
  void finish(Mesh& mesh, const std::vector<float>& values, AttributeSemantic sem, const char* name, ReadInfo& info) {
    if (values.empty()) return;
    if (!active_) {
      add_note(info.dropped_attributes, std::string(what_) + " dropped: " + why_);
      return;
    }
    if (!any_with_) {
      add_note(info.dropped_attributes, std::string(what_) + " dropped: no face uses them");
      return;
    }
    const std::size_t n = mesh.vertex_count();
    VertexAttribute a;
    a.name = name;
    a.semantic = sem;
    a.type = ScalarType::Float32;
    a.components = static_cast<std::uint32_t>(comps_);
    a.data.resize(n * a.stride());
    // Positions no face uses get zeros.
    for (std::size_t v = 0; v < n && v < of_pos_.size(); ++v)
      if (of_pos_[v] != kNone) std::memcpy(a.data.data() + v * a.stride(), &values[comps_ * of_pos_[v]], a.stride());
    mesh.attributes.push_back(std::move(a));
  }

 private:
  void stop(std::string why) {
    active_ = false;
    why_ = std::move(why);
    std::vector<std::uint32_t>().swap(of_pos_);
  }

  const char* what_;
  std::size_t comps_;
  bool active_ = true;
  bool any_with_ = false;
  bool any_without_ = false;
  std::vector<std::uint32_t> of_pos_;
  std::string why_;
};

struct Corner {
  std::uint32_t v, t, n;
};

// Reads the whole file in one pass (InCore), or in two for streaming: the
// first (Vertices) parses and checks every statement as InCore does but keeps
// no triangle, the second (Faces) only counts v/vt/vn and hands the faces'
// triangles over in blocks. Both streaming passes see the lines exactly as the
// in-core pass does, so the triangles, their order and the errors are its own.
class ObjReader {
 public:
  enum class Pass { InCore, Vertices, Faces };

  // `base`: the offset of `text` in the file (a byte order mark before it).
  ObjReader(std::string_view name, ReadInfo& info, Pass pass = Pass::InCore, const PlyStream* stream = nullptr,
            std::size_t base = 0)
      : name_(name), info_(info), pass_(pass), stream_(stream), base_(base) {}

  Result<Mesh> run(std::string_view text) {
    std::size_t pos = 0;
    std::string joined;
    if (pass_ == Pass::Faces) tris_.reserve(std::min<std::size_t>(block(), text.size() / 4));
    while (pos < text.size()) {
      const std::size_t first_line = ++line_;
      std::string_view line = next_line(text, pos);
      // '\' at the end continues the statement on the next line.
      if (!line.empty() && line.back() == '\\') {
        joined.assign(line.substr(0, line.size() - 1));
        while (pos < text.size()) {
          ++line_;
          std::string_view more = next_line(text, pos);
          const bool cont = !more.empty() && more.back() == '\\';
          joined.push_back(' ');
          joined.append(cont ? more.substr(0, more.size() - 1) : more);
          if (!cont) break;
        }
        line = joined;
      }
      PARE_RETURN_IF_ERROR(pass_ == Pass::Faces ? faces_only(line, first_line) : statement(line, first_line));
      if (stream_ && stream_->release && (line_ & 0xFFFF) == 0) stream_->release(base_ + pos);
    }
    if (stream_ && stream_->release) stream_->release(base_ + text.size());
    if (pass_ == Pass::Faces) {
      if (!tris_.empty()) PARE_RETURN_IF_ERROR(stream_->triangles(tris_));
      return Mesh{};
    }
    if (lines_ignored_ > 0)
      add_note(info_.warnings, std::to_string(lines_ignored_) + " line/point (l/p) statements ignored");
    if (freeform_ignored_ > 0)
      add_note(info_.warnings, std::to_string(freeform_ignored_) + " free-form geometry statements ignored");

    const std::size_t nv = mesh_.vertex_count();
    if (with_color_ > 0 && with_color_ == nv) {
      VertexAttribute a;
      a.name = "color";
      a.semantic = AttributeSemantic::Color;
      a.type = ScalarType::Float32;
      a.components = 3;
      a.data.resize(colors_.size() * sizeof(float));
      std::memcpy(a.data.data(), colors_.data(), a.data.size());
      mesh_.attributes.push_back(std::move(a));
    } else if (with_color_ > 0) {
      add_note(info_.dropped_attributes, "vertex colours dropped: only " + std::to_string(with_color_) + " of " +
                                             std::to_string(nv) + " vertices have them");
    }
    tex_.finish(mesh_, vt_, AttributeSemantic::TexCoord, "texcoord", info_);
    nrm_.finish(mesh_, vn_, AttributeSemantic::Normal, "normal", info_);
    return std::move(mesh_);
  }

 private:
  static std::string_view next_line(std::string_view text, std::size_t& pos) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    std::string_view line = text.substr(pos, end - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    while (!line.empty() && is_space(line.back())) line.remove_suffix(1);
    return line;
  }

  Status err(std::size_t line, std::string_view what) const { return error_at_line(name_, line, what); }

  std::size_t block() const { return 3 * std::max<std::size_t>(1, stream_ ? stream_->block_triangles : 1); }

  // The second streaming pass: the first checked every statement, so here a
  // vertex line is only counted (relative indices count the elements so far).
  Status faces_only(std::string_view line, std::size_t ln) {
    Tokenizer tk(line);
    std::string_view kw;
    if (!tk.next(kw)) return Status::ok();
    if (kw == "v")
      ++nv_;
    else if (kw == "vt")
      ++nvt_;
    else if (kw == "vn")
      ++nvn_;
    else if (kw == "f")
      return face(tk, ln);
    return Status::ok();
  }

  // Reads up to `max` numbers; false (with an error) on a bad one.
  Status numbers(Tokenizer& tk, std::size_t line, float* out, std::size_t max, std::size_t& n) {
    n = 0;
    std::string_view tok;
    while (tk.next(tok)) {
      if (n == max) return err(line, "too many numbers, unexpected " + quoted(tok));
      if (!parse_float(tok, out[n])) return err(line, "bad number " + quoted(tok));
      ++n;
    }
    return Status::ok();
  }

  Status statement(std::string_view line, std::size_t ln) {
    Tokenizer tk(line);
    std::string_view kw;
    if (!tk.next(kw)) return Status::ok();
    float f[8];
    std::size_t n = 0;
    if (kw == "v") {
      PARE_RETURN_IF_ERROR(numbers(tk, ln, f, 7, n));
      if (n != 3 && n != 4 && n != 6)
        return err(ln, "'v' takes 3, 4 (x y z w) or 6 (x y z r g b) numbers, found " + std::to_string(n));
      if (!(std::isfinite(f[0]) && std::isfinite(f[1]) && std::isfinite(f[2])))
        return err(ln, "non-finite vertex coordinate");
      if (nv_ >= kInvalidVertex - 1) return err(ln, "more than 2^32-2 vertices are not supported");
      mesh_.positions.insert(mesh_.positions.end(), f, f + 3);
      ++nv_;
      if (n == 6) {
        // Colours are only kept if every vertex has one; pad the gap so indices stay aligned.
        colors_.resize(3 * (mesh_.vertex_count() - 1), 0.0f);
        colors_.insert(colors_.end(), f + 3, f + 6);
        ++with_color_;
      }
      return Status::ok();
    }
    if (kw == "vt") {
      PARE_RETURN_IF_ERROR(numbers(tk, ln, f, 3, n));
      if (n == 0) return err(ln, "'vt' needs at least one number");
      if (n == 1) f[1] = 0.0f;
      vt_.insert(vt_.end(), f, f + 2);
      ++nvt_;
      return Status::ok();
    }
    if (kw == "vn") {
      PARE_RETURN_IF_ERROR(numbers(tk, ln, f, 3, n));
      if (n != 3) return err(ln, "'vn' takes 3 numbers, found " + std::to_string(n));
      vn_.insert(vn_.end(), f, f + 3);
      ++nvn_;
      return Status::ok();
    }
    if (kw == "f") return face(tk, ln);
    if (ignored_keyword(kw)) {
      if (kw == "l" || kw == "p")
        ++lines_ignored_;
      else if (kw.size() > 2 && kw != "usemtl" && kw != "mtllib")
        ++freeform_ignored_;
      return Status::ok();
    }
    if (static_cast<unsigned char>(kw[0]) >= 0x80 || kw[0] == '\0')
      return err(ln, "unknown statement " + quoted(kw) + " (binary data, or not UTF-8/ASCII text?)");
    return err(ln, "unknown statement " + quoted(kw));
  }

  // Resolves a 1-based or negative OBJ index against `count` elements read so far.
  Status index(std::string_view tok, std::string_view part, std::size_t count, const char* what, std::size_t ln,
               std::uint32_t& out) {
    std::int64_t i;
    if (!parse_int(part, i)) return err(ln, "bad " + std::string(what) + " index in " + quoted(tok));
    const auto c = static_cast<std::int64_t>(count);
    if (i == 0) return err(ln, std::string(what) + " index 0 in " + quoted(tok) + " (OBJ indices start at 1)");
    if (i > c || (i < 0 && -i > c))
      return err(ln, std::string(what) + " index " + std::to_string(i) + " out of range (" + std::to_string(count) +
                         " so far)");
    out = static_cast<std::uint32_t>(i > 0 ? i - 1 : c + i);
    return Status::ok();
  }

  Status face(Tokenizer& tk, std::size_t ln) {
    corners_.clear();
    std::string_view tok;
    while (tk.next(tok)) {
      Corner c{kNone, kNone, kNone};
      const std::size_t s1 = tok.find('/');
      const std::string_view pv = tok.substr(0, s1);
      std::string_view pt, pn;
      if (s1 != std::string_view::npos) {
        const std::size_t s2 = tok.find('/', s1 + 1);
        pt = tok.substr(s1 + 1, s2 == std::string_view::npos ? std::string_view::npos : s2 - s1 - 1);
        if (s2 != std::string_view::npos) {
          pn = tok.substr(s2 + 1);
          if (pn.find('/') != std::string_view::npos) return err(ln, "bad face corner " + quoted(tok));
          if (pn.empty()) return err(ln, "bad face corner " + quoted(tok));
        }
      }
      PARE_RETURN_IF_ERROR(index(tok, pv, nv_, "vertex", ln, c.v));
      if (!pt.empty()) PARE_RETURN_IF_ERROR(index(tok, pt, nvt_, "texture coordinate", ln, c.t));
      if (!pn.empty()) PARE_RETURN_IF_ERROR(index(tok, pn, nvn_, "normal", ln, c.n));
      corners_.push_back(c);
    }
    if (corners_.empty()) return err(ln, "'f' with no vertices");
    // The second streaming pass keeps the triangles and nothing else: the
    // first one counted and tracked this face already.
    const bool count = pass_ != Pass::Faces;
    if (count)
      for (const Corner& c : corners_) {
        tex_.corner(c.v, c.t, vt_);
        nrm_.corner(c.v, c.n, vn_);
      }
    const std::size_t n = corners_.size();
    if (n < 3) {
      if (count) ++info_.dropped_degenerate_faces;
      return Status::ok();
    }
    if (count) info_.extra_triangles_from_polygons += n - 3;
    std::vector<VertexIndex>* out = pass_ == Pass::InCore ? &mesh_.triangles : pass_ == Pass::Faces ? &tris_ : nullptr;
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const std::uint32_t a = corners_[0].v, b = corners_[k].v, c = corners_[k + 1].v;
      if (a == b || b == c || a == c) {
        if (count) ++info_.dropped_degenerate_faces;
        continue;
      }
      if (!out) continue;
      out->push_back(a);
      out->push_back(b);
      out->push_back(c);
    }
    if (pass_ == Pass::Faces && tris_.size() >= block()) {
      Status s = stream_->triangles(tris_);
      tris_.clear();
      return s;
    }
    return Status::ok();
  }

  std::string_view name_;
  ReadInfo& info_;
  Pass pass_;
  const PlyStream* stream_;
  std::size_t base_;
  Mesh mesh_;
  std::size_t nv_ = 0, nvt_ = 0, nvn_ = 0;  // v, vt and vn statements so far
  std::vector<VertexIndex> tris_;           // the Faces pass's block being filled
  std::size_t line_ = 0;
  std::vector<float> colors_, vt_, vn_;
  std::size_t with_color_ = 0;
  std::size_t lines_ignored_ = 0, freeform_ignored_ = 0;
  std::vector<Corner> corners_;
  Tracker tex_{"texture coordinates (vt)", 2};
  Tracker nrm_{"normals (vn)", 3};
};

// A colour component as OBJ writes it: floats in [0,1] by convention.
float color_value(const VertexAttribute& a, std::size_t v, std::uint32_t c) {
  const double x = attribute_value(a, v, c);
  switch (a.type) {
    case ScalarType::UInt8: return static_cast<float>(x / 255.0);
    case ScalarType::UInt16: return static_cast<float>(x / 65535.0);
    default: return static_cast<float>(x);
  }
}

// The file as text, after a UTF-8 byte order mark.
Result<std::string_view> obj_text(Bytes bytes, std::string_view name, ReadInfo& info) {
  std::string_view text = as_text(bytes);
  if (text.size() >= 2 && ((text[0] == '\xfe' && text[1] == '\xff') || (text[0] == '\xff' && text[1] == '\xfe')))
    return error_at_line(name, 1, "UTF-16 encoded OBJ is not supported (convert it to UTF-8)");
  if (text.substr(0, 3) == "\xef\xbb\xbf") text.remove_prefix(3);
  info.binary = false;
  return text;
}

}  // namespace

Result<Mesh> read_obj(Bytes bytes, std::string_view name, ReadInfo& info) {
  PARE_ASSIGN_OR_RETURN(const std::string_view text, obj_text(bytes, name, info));
  ObjReader r(name, info);
  return r.run(text);
}

Status stream_obj(Bytes bytes, std::string_view name, ReadInfo& info, const PlyStream& stream) {
  PARE_ASSIGN_OR_RETURN(const std::string_view text, obj_text(bytes, name, info));
  const std::size_t base = bytes.size() - text.size();
  {
    // The vertices' own scope: once handed over (or moved out) they are not kept.
    ObjReader first(name, info, ObjReader::Pass::Vertices, &stream, base);
    PARE_ASSIGN_OR_RETURN(Mesh vertices, first.run(text));
    PARE_RETURN_IF_ERROR(stream.vertices(vertices));
  }
  ObjReader second(name, info, ObjReader::Pass::Faces, &stream, base);
  return second.run(text).status();
}

Status encode_obj(const Mesh& mesh, OutBuffer& out) {
  const std::size_t nv = mesh.vertex_count();
  const VertexAttribute* color = find_attribute(mesh, AttributeSemantic::Color);
  const VertexAttribute* tex = find_attribute(mesh, AttributeSemantic::TexCoord);
  const VertexAttribute* nrm = find_attribute(mesh, AttributeSemantic::Normal);
  if (color && color->components < 3) color = nullptr;
  if (nrm && nrm->components != 3) nrm = nullptr;
  out.put("# written by pare\n");
  const float* p = mesh.positions.data();
  for (std::size_t v = 0; v < nv; ++v) {
    out.put("v ");
    out.put_float(p[3 * v]);
    out.put(' ');
    out.put_float(p[3 * v + 1]);
    out.put(' ');
    out.put_float(p[3 * v + 2]);
    if (color)
      for (std::uint32_t c = 0; c < 3; ++c) {
        out.put(' ');
        if (color->type == ScalarType::Float64)
          out.put_double(attribute_value(*color, v, c));
        else
          out.put_float(color_value(*color, v, c));
      }
    out.put('\n');
    if (!out.flush_if_full()) return out.status();
  }
  auto put_attr = [&](const char* kw, const VertexAttribute& a, std::uint32_t comps) {
    const std::size_t s = scalar_size(a.type);
    for (std::size_t v = 0; v < nv; ++v) {
      out.put(kw);
      const std::byte* d = a.data.data() + v * a.stride();
      for (std::uint32_t c = 0; c < comps; ++c) {
        out.put(' ');
        put_scalar_text(out, d + c * s, a.type);
      }
      out.put('\n');
      if (!out.flush_if_full()) return false;
    }
    return true;
  };
  if (tex && !put_attr("vt", *tex, std::min<std::uint32_t>(tex->components, 2))) return out.status();
  if (nrm && !put_attr("vn", *nrm, 3)) return out.status();
  const std::size_t nt = mesh.triangle_count();
  for (std::size_t t = 0; t < nt; ++t) {
    out.put('f');
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t i = std::uint64_t{mesh.triangles[3 * t + k]} + 1;
      out.put(' ');
      out.put_uint(i);
      if (tex || nrm) {
        out.put('/');
        if (tex) out.put_uint(i);
        if (nrm) {
          out.put('/');
          out.put_uint(i);
        }
      }
    }
    out.put('\n');
    if (!out.flush_if_full()) return out.status();
  }
  return out.status();
}

}  // namespace pare::io::detail
