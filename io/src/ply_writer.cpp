// PLY writer: ASCII or binary, little- or big-endian, every vertex attribute
// as properties.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include "ply_format.h"

namespace pare::io::detail {
namespace {

bool valid_property_name(std::string_view n) {
  if (n.empty()) return false;
  for (char c : n)
    if (static_cast<unsigned char>(c) <= 0x20 || static_cast<unsigned char>(c) >= 0x7f) return false;
  return true;
}

std::vector<std::string> component_names(const VertexAttribute& a) {
  if (a.component_names.size() == a.components) return a.component_names;
  static const char* kColor[] = {"red", "green", "blue", "alpha"};
  static const char* kNormal[] = {"nx", "ny", "nz"};
  static const char* kTex[] = {"u", "v", "w"};
  std::vector<std::string> out;
  for (std::uint32_t c = 0; c < a.components; ++c) {
    if (a.semantic == AttributeSemantic::Color && c < 4)
      out.emplace_back(kColor[c]);
    else if (a.semantic == AttributeSemantic::Normal && c < 3)
      out.emplace_back(kNormal[c]);
    else if (a.semantic == AttributeSemantic::TexCoord && c < 3)
      out.emplace_back(kTex[c]);
    else if (a.components == 1 && !a.name.empty())
      out.push_back(a.name);
    else
      out.push_back((a.name.empty() ? std::string(semantic_attr_name(a.semantic)) : a.name) + "_" + std::to_string(c));
  }
  return out;
}

}  // namespace

Status encode_ply(const Mesh& mesh, Encoding encoding, OutBuffer& out) {
  const std::size_t nv = mesh.vertex_count();
  const std::size_t nt = mesh.triangle_count();
  std::vector<std::string> seen = {"x", "y", "z"};
  std::string props;
  for (const VertexAttribute& a : mesh.attributes) {
    for (const std::string& n : component_names(a)) {
      if (!valid_property_name(n))
        return Status(ErrorCode::InvalidArgument, "PLY: attribute name " + quoted(n) + " is not a valid property name");
      if (std::find(seen.begin(), seen.end(), n) != seen.end())
        return Status(ErrorCode::InvalidArgument, "PLY: two vertex properties would be named " + quoted(n));
      seen.push_back(n);
      props.append("property ").append(type_name(a.type)).append(" ").append(n).append("\n");
    }
  }
  // int indices are what most readers expect; uint only when int cannot hold them.
  const bool uint_index = nv > std::size_t{std::numeric_limits<std::int32_t>::max()};
  const bool big = encoding == Encoding::BinaryBigEndian;
  out.put("ply\nformat ");
  out.put(encoding == Encoding::Ascii ? "ascii" : big ? "binary_big_endian" : "binary_little_endian");
  out.put(" 1.0\ncomment written by pare\nelement vertex ");
  out.put_uint(nv);
  out.put("\nproperty float x\nproperty float y\nproperty float z\n");
  out.put(props);
  out.put("element face ");
  out.put_uint(nt);
  out.put(uint_index ? "\nproperty list uchar uint vertex_indices\nend_header\n"
                     : "\nproperty list uchar int vertex_indices\nend_header\n");

  const float* pos = mesh.positions.data();
  if (encoding == Encoding::Ascii) {
    for (std::size_t v = 0; v < nv; ++v) {
      out.put_float(pos[3 * v]);
      out.put(' ');
      out.put_float(pos[3 * v + 1]);
      out.put(' ');
      out.put_float(pos[3 * v + 2]);
      for (const VertexAttribute& a : mesh.attributes) {
        const std::byte* d = a.data.data() + v * a.stride();
        for (std::uint32_t c = 0; c < a.components; ++c) {
          out.put(' ');
          put_scalar_text(out, d + c * scalar_size(a.type), a.type);
        }
      }
      out.put('\n');
      if (!out.flush_if_full()) return out.status();
    }
    for (std::size_t t = 0; t < nt; ++t) {
      out.put("3 ");
      out.put_uint(mesh.triangles[3 * t]);
      out.put(' ');
      out.put_uint(mesh.triangles[3 * t + 1]);
      out.put(' ');
      out.put_uint(mesh.triangles[3 * t + 2]);
      out.put('\n');
      if (!out.flush_if_full()) return out.status();
    }
    return out.status();
  }

  const bool swap = big != (std::endian::native == std::endian::big);
  std::string& buf = out.buf();
  for (std::size_t v = 0; v < nv; ++v) {
    float xyz[3] = {pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]};
    if (swap)
      for (float& f : xyz) f = byteswap(f);
    buf.append(reinterpret_cast<const char*>(xyz), 12);
    for (const VertexAttribute& a : mesh.attributes) {
      const std::size_t s = scalar_size(a.type);
      const std::byte* d = a.data.data() + v * a.stride();
      if (!swap || s == 1) {
        buf.append(reinterpret_cast<const char*>(d), a.stride());
      } else {
        for (std::uint32_t c = 0; c < a.components; ++c) out.put_scalar_bytes(d + c * s, s, big);
      }
    }
    if (!out.flush_if_full()) return out.status();
  }
  for (std::size_t t = 0; t < nt; ++t) {
    char rec[13];
    rec[0] = 3;
    std::uint32_t idx[3] = {mesh.triangles[3 * t], mesh.triangles[3 * t + 1], mesh.triangles[3 * t + 2]};
    if (swap)
      for (std::uint32_t& i : idx) i = byteswap(i);
    std::memcpy(rec + 1, idx, 12);
    buf.append(rec, 13);
    if (!out.flush_if_full()) return out.status();
  }
  return out.status();
}

}  // namespace pare::io::detail
