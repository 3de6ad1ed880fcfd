// PLY: the header (this file), the reader (ply_reader.cpp) and the writer
// (ply_writer.cpp).
//
// Spec: Greg Turk, "The PLY Polygon File Format" (1994), as published at
// http://paulbourke.net/dataformats/ply/ . Header: "ply", "format ascii|
// binary_little_endian|binary_big_endian 1.0", "comment"/"obj_info" lines,
// "element NAME COUNT" each followed by "property TYPE NAME" or "property list
// COUNT_TYPE ITEM_TYPE NAME", then "end_header". The body holds the elements in
// header order; binary records are packed with no padding.
//
// Choices beyond the spec (documented in mesh_io.h):
// - Unknown header lines (e.g. Blender 2.4x's bare "Created by ..." line) are
//   tolerated as comments and reported in ReadInfo::warnings.
// - ASCII bodies hold one record per line (every writer we know does this); it
//   lets a missing or extra value be reported on the line where it happens.
// - Per-vertex scalar properties that are not x/y/z and not a colour, normal or
//   texture coordinate group become one Generic attribute each.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "ply_format.h"

namespace pare::io::detail {

std::optional<ScalarType> parse_type(std::string_view t) {
  if (t == "char" || t == "int8") return ScalarType::Int8;
  if (t == "uchar" || t == "uint8") return ScalarType::UInt8;
  if (t == "short" || t == "int16") return ScalarType::Int16;
  if (t == "ushort" || t == "uint16") return ScalarType::UInt16;
  if (t == "int" || t == "int32") return ScalarType::Int32;
  if (t == "uint" || t == "uint32") return ScalarType::UInt32;
  if (t == "float" || t == "float32") return ScalarType::Float32;
  if (t == "double" || t == "float64") return ScalarType::Float64;
  return std::nullopt;
}

const char* type_name(ScalarType t) {
  switch (t) {
    case ScalarType::Int8: return "char";
    case ScalarType::UInt8: return "uchar";
    case ScalarType::Int16: return "short";
    case ScalarType::UInt16: return "ushort";
    case ScalarType::Int32: return "int";
    case ScalarType::UInt32: return "uint";
    case ScalarType::Float32: return "float";
    case ScalarType::Float64: return "double";
  }
  return "?";
}

std::int64_t type_min(ScalarType t) {
  switch (t) {
    case ScalarType::Int8: return std::numeric_limits<std::int8_t>::min();
    case ScalarType::Int16: return std::numeric_limits<std::int16_t>::min();
    case ScalarType::Int32: return std::numeric_limits<std::int32_t>::min();
    default: return 0;
  }
}

std::int64_t type_max(ScalarType t) {
  switch (t) {
    case ScalarType::Int8: return std::numeric_limits<std::int8_t>::max();
    case ScalarType::UInt8: return std::numeric_limits<std::uint8_t>::max();
    case ScalarType::Int16: return std::numeric_limits<std::int16_t>::max();
    case ScalarType::UInt16: return std::numeric_limits<std::uint16_t>::max();
    case ScalarType::Int32: return std::numeric_limits<std::int32_t>::max();
    case ScalarType::UInt32: return std::numeric_limits<std::uint32_t>::max();
    default: return 0;
  }
}

bool parse_ascii_scalar(std::string_view tok, ScalarType type, std::byte* dst) {
  switch (type) {
    case ScalarType::Float32: {
      float f;
      if (!parse_float(tok, f)) return false;
      std::memcpy(dst, &f, 4);
      return true;
    }
    case ScalarType::Float64: {
      double d;
      if (!parse_float(tok, d)) return false;
      std::memcpy(dst, &d, 8);
      return true;
    }
    default: break;
  }
  std::int64_t v;
  if (!parse_int(tok, v) || v < type_min(type) || v > type_max(type)) return false;
  switch (type) {
    case ScalarType::Int8: {
      const auto x = static_cast<std::int8_t>(v);
      std::memcpy(dst, &x, 1);
      break;
    }
    case ScalarType::UInt8: {
      const auto x = static_cast<std::uint8_t>(v);
      std::memcpy(dst, &x, 1);
      break;
    }
    case ScalarType::Int16: {
      const auto x = static_cast<std::int16_t>(v);
      std::memcpy(dst, &x, 2);
      break;
    }
    case ScalarType::UInt16: {
      const auto x = static_cast<std::uint16_t>(v);
      std::memcpy(dst, &x, 2);
      break;
    }
    case ScalarType::Int32: {
      const auto x = static_cast<std::int32_t>(v);
      std::memcpy(dst, &x, 4);
      break;
    }
    case ScalarType::UInt32: {
      const auto x = static_cast<std::uint32_t>(v);
      std::memcpy(dst, &x, 4);
      break;
    }
    default: return false;
  }
  return true;
}

// ---- header --------------------------------------------------------------

Result<Header> parse_header(Bytes bytes, std::string_view name, ReadInfo& info) {
  const std::string_view text = as_text(bytes);
  LineReader lines(text);
  std::string_view line;
  if (!lines.next(line) || line.substr(0, 3) != "ply" || !Tokenizer(line.substr(3)).rest().empty())
    return error_at_line(name, 1, "not a PLY file (the first line is not 'ply')");

  Header h;
  bool have_format = false;
  for (;;) {
    if (!lines.next(line))
      return error_at_line(name, lines.line_no(), "file ends inside the header (no 'end_header' line)");
    const std::size_t ln = lines.line_no();
    Tokenizer tk(line);
    std::string_view kw;
    if (!tk.next(kw)) continue;  // blank line
    if (kw == "end_header") {
      if (!tk.rest().empty()) return error_at_line(name, ln, "text after 'end_header'");
      break;
    }
    if (kw == "comment" || kw == "obj_info") continue;
    if (kw == "format") {
      std::string_view f, ver;
      if (have_format) return error_at_line(name, ln, "second 'format' line");
      if (!tk.next(f) || !tk.next(ver) || !tk.rest().empty())
        return error_at_line(name, ln, "expected 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
      if (f == "ascii")
        h.format = PlyFormat::Ascii;
      else if (f == "binary_little_endian")
        h.format = PlyFormat::BinaryLittle;
      else if (f == "binary_big_endian")
        h.format = PlyFormat::BinaryBig;
      else
        return error_at_line(name, ln, "unknown PLY format " + quoted(f));
      if (ver != "1.0") return error_at_line(name, ln, "unsupported PLY version " + quoted(ver));
      have_format = true;
      continue;
    }
    if (kw == "element") {
      std::string_view en, cnt;
      if (!tk.next(en) || !tk.next(cnt) || !tk.rest().empty())
        return error_at_line(name, ln, "expected 'element <name> <count>'");
      if (!cnt.empty() && cnt[0] == '-') return error_at_line(name, ln, "negative element count " + quoted(cnt));
      std::uint64_t count = 0;
      const auto r = std::from_chars(cnt.data(), cnt.data() + cnt.size(), count);
      if (r.ec != std::errc() || r.ptr != cnt.data() + cnt.size())
        return error_at_line(name, ln, "bad element count " + quoted(cnt));
      for (const Element& e : h.elements)
        if (e.name == en) return error_at_line(name, ln, "second element named " + quoted(en));
      Element e;
      e.name = std::string(en);
      e.count = count;
      e.line = ln;
      h.elements.push_back(std::move(e));
      continue;
    }
    if (kw == "property") {
      if (h.elements.empty()) return error_at_line(name, ln, "'property' before any 'element'");
      Element& e = h.elements.back();
      Prop p;
      std::string_view t, pn;
      if (!tk.next(t)) return error_at_line(name, ln, "expected a property type");
      if (t == "list") {
        std::string_view ct, it;
        if (!tk.next(ct) || !tk.next(it) || !tk.next(pn) || !tk.rest().empty())
          return error_at_line(name, ln, "expected 'property list <count type> <item type> <name>'");
        const auto c = parse_type(ct);
        const auto i = parse_type(it);
        if (!c) return error_at_line(name, ln, "unknown type " + quoted(ct));
        if (!i) return error_at_line(name, ln, "unknown type " + quoted(it));
        if (!is_integer_type(*c)) return error_at_line(name, ln, "list count type must be an integer type");
        p.list = true;
        p.count_type = *c;
        p.type = *i;
        e.has_list = true;
        e.min_binary += scalar_size(*c);
      } else {
        if (!tk.next(pn) || !tk.rest().empty()) return error_at_line(name, ln, "expected 'property <type> <name>'");
        const auto s = parse_type(t);
        if (!s) return error_at_line(name, ln, "unknown type " + quoted(t));
        p.type = *s;
        e.scalar_bytes += scalar_size(*s);
        e.min_binary += scalar_size(*s);
      }
      for (const Prop& q : e.props)
        if (q.name == pn) return error_at_line(name, ln, "second property named " + quoted(pn));
      p.name = std::string(pn);
      e.props.push_back(std::move(p));
      continue;
    }
    add_note(info.warnings, "line " + std::to_string(ln) + ": unknown header line " + quoted(line) + " ignored");
  }
  if (!have_format) return error_at_line(name, lines.line_no(), "PLY header has no 'format' line");
  h.body_offset = lines.offset();
  h.body_line = lines.line_no() + 1;
  return h;
}

const char* semantic_attr_name(AttributeSemantic s) {
  switch (s) {
    case AttributeSemantic::Color: return "color";
    case AttributeSemantic::Normal: return "normal";
    case AttributeSemantic::TexCoord: return "texcoord";
    case AttributeSemantic::Generic: break;
  }
  return "";
}

}  // namespace pare::io::detail
