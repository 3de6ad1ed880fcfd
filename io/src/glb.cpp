// glTF 2.0 binary (.glb) with KHR_draco_mesh_compression.
//
// Debian's Draco 1.5.5 is built with its transcoder (draco::GltfEncoder), but
// pare writes the container itself: the file is one mesh, one primitive, one
// buffer view, and writing it directly keeps the bytes deterministic, the
// attribute mapping pare's own (COLOR_0, TEXCOORD_0, NORMAL) and the read side
// free of tinygltf. Spec: glTF 2.0 sections 4.4 (GLB), 5.1 (accessors) and the
// KHR_draco_mesh_compression extension.
//
// Units: glTF means metres; pare meshes are in millimetres (scanner data), so
// the one node scales by 0.001 and the positions stay as written. The reader
// returns the primitive's own coordinates and ignores node transforms.
// Texture v runs downwards in glTF and upwards in PLY/OBJ: flipped both ways.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "draco_internal.h"

namespace pare::io::detail {
namespace {

constexpr std::uint32_t kGlbMagic = 0x46546C67;   // "glTF"
constexpr std::uint32_t kJsonChunk = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kBinChunk = 0x004E4942;   // "BIN\0"
constexpr int kFloat = 5126, kUByte = 5121, kUShort = 5123, kUInt = 5125;
constexpr const char* kDracoExt = "KHR_draco_mesh_compression";

struct GltfAttribute {
  std::string semantic;  // COLOR_0, TEXCOORD_0, NORMAL
  int component_type = kFloat;
  bool normalized = false;
  const char* type = "VEC3";
};

VertexAttribute float_copy(const VertexAttribute& a, std::uint32_t comps, AttributeSemantic semantic) {
  VertexAttribute b;
  b.name = a.name;
  b.semantic = semantic;
  b.type = ScalarType::Float32;
  b.components = comps;
  const std::size_t n = a.stride() ? a.data.size() / a.stride() : 0;
  b.data.resize(n * comps * 4);
  for (std::size_t v = 0; v < n; ++v)
    for (std::uint32_t c = 0; c < comps; ++c) {
      const float f = static_cast<float>(attribute_value(a, v, c));
      std::memcpy(b.data.data() + (v * comps + c) * 4, &f, 4);
    }
  return b;
}

float get_float(const VertexAttribute& a, std::size_t v, std::uint32_t c) {
  float f;
  std::memcpy(&f, a.data.data() + (v * a.components + c) * 4, 4);
  return f;
}
void set_float(VertexAttribute& a, std::size_t v, std::uint32_t c, float f) {
  std::memcpy(a.data.data() + (v * a.components + c) * 4, &f, 4);
}

void flip_v(VertexAttribute& tex) {
  const std::size_t n = tex.data.size() / tex.stride();
  for (std::size_t v = 0; v < n; ++v) set_float(tex, v, 1, 1.0f - get_float(tex, v, 1));
}

// The attributes glTF can carry, converted to the types it allows.
void gltf_attributes(const Mesh& mesh, Mesh& g, std::vector<GltfAttribute>& meta, std::string& dropped) {
  bool have[4] = {false, false, false, false};
  for (const VertexAttribute& a : mesh.attributes) {
    const int s = static_cast<int>(a.semantic);
    if (have[s] || a.semantic == AttributeSemantic::Generic) {
      add_note(dropped, "attribute '" + a.name + "'");
      continue;
    }
    if (a.semantic == AttributeSemantic::Normal && a.components >= 3) {
      VertexAttribute n = float_copy(a, 3, AttributeSemantic::Normal);
      // note: glTF requires unit normals; a zero normal gets +z rather than NaN.
      for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
        const double x = get_float(n, v, 0), y = get_float(n, v, 1), z = get_float(n, v, 2);
        const double len = std::sqrt(x * x + y * y + z * z);
        const bool ok = len > 0 && std::isfinite(len);
        set_float(n, v, 0, ok ? float(x / len) : 0.0f);
        set_float(n, v, 1, ok ? float(y / len) : 0.0f);
        set_float(n, v, 2, ok ? float(z / len) : 1.0f);
      }
      g.attributes.push_back(std::move(n));
      meta.push_back({"NORMAL", kFloat, false, "VEC3"});
    } else if (a.semantic == AttributeSemantic::TexCoord && a.components >= 2) {
      VertexAttribute t = float_copy(a, 2, AttributeSemantic::TexCoord);
      flip_v(t);
      g.attributes.push_back(std::move(t));
      meta.push_back({"TEXCOORD_0", kFloat, false, "VEC2"});
    } else if (a.semantic == AttributeSemantic::Color && (a.components == 3 || a.components == 4)) {
      const char* type = a.components == 3 ? "VEC3" : "VEC4";
      if (a.type == ScalarType::UInt8 || a.type == ScalarType::UInt16) {
        g.attributes.push_back(a);
        meta.push_back({"COLOR_0", a.type == ScalarType::UInt8 ? kUByte : kUShort, true, type});
      } else if (a.type == ScalarType::Float32 || a.type == ScalarType::Float64) {
        g.attributes.push_back(float_copy(a, a.components, AttributeSemantic::Color));
        meta.push_back({"COLOR_0", kFloat, false, type});
      } else {
        add_note(dropped, "attribute '" + a.name + "' (signed colour)");
        continue;
      }
    } else {
      add_note(dropped, "attribute '" + a.name + "'");
      continue;
    }
    have[s] = true;
  }
}

void put_u32(std::string& s, std::uint32_t v) { bytes::append_le(s, v); }
std::uint32_t get_u32(const std::byte* p) { return bytes::load_le<std::uint32_t>(p); }

}  // namespace

bool looks_like_glb(Bytes bytes) { return bytes.size() >= 4 && get_u32(bytes.data()) == kGlbMagic; }

Status encode_glb(const Mesh& mesh, const WriteOptions& options, std::string_view name, OutBuffer& out) {
  PARE_RETURN_IF_ERROR(check_draco_options(options.quantization_bits, options.compression_level, name));
  Mesh g;
  g.positions = mesh.positions;
  g.triangles = mesh.triangles;
  std::vector<GltfAttribute> meta;
  std::string dropped;
  gltf_attributes(mesh, g, meta, dropped);

  DracoEncodeParams params;
  params.grid = make_draco_grid(grid_bounds_for(mesh, options), options.quantization_bits);
  params.compression_level = options.compression_level;
  params.metadata = false;
  DracoLayout layout;
  auto draco = encode_draco(g, params, name, &layout);
  if (!draco) return draco.status();
  // The accessors must describe what a decoder gets (Draco may split or drop
  // vertices and drop faces), and POSITION needs exact min/max: decode once.
  auto decoded = decode_draco(Bytes(reinterpret_cast<const std::byte*>(draco->data()), draco->size()), name);
  if (!decoded) return Status(ErrorCode::Internal, decoded.status().message());
  auto back = from_draco(*decoded.value(), name, nullptr, nullptr);
  if (!back) return Status(ErrorCode::Internal, back.status().message());
  const std::size_t points = back->vertex_count();
  const std::size_t indices = back->triangles.size();
  const Bounds b = compute_bounds(back->positions);

  nlohmann::ordered_json j;
  j["asset"] = {{"version", "2.0"}, {"generator", "pare"}};
  j["extensionsUsed"] = {kDracoExt};
  j["extensionsRequired"] = {kDracoExt};
  j["scene"] = 0;
  j["scenes"] = nlohmann::ordered_json::array({{{"nodes", {0}}}});
  j["nodes"] = nlohmann::ordered_json::array({{{"mesh", 0}, {"scale", {0.001, 0.001, 0.001}}}});
  nlohmann::ordered_json accessors = nlohmann::ordered_json::array();
  accessors.push_back({{"componentType", points > 65535 ? kUInt : kUShort}, {"count", indices}, {"type", "SCALAR"}});
  nlohmann::ordered_json pos = {{"componentType", kFloat}, {"count", points}, {"type", "VEC3"}};
  if (points > 0) {
    pos["min"] = {b.min[0], b.min[1], b.min[2]};
    pos["max"] = {b.max[0], b.max[1], b.max[2]};
  }
  accessors.push_back(pos);
  nlohmann::ordered_json attributes = {{"POSITION", 1}};
  nlohmann::ordered_json draco_attributes = {{"POSITION", layout.position_id}};
  for (std::size_t i = 0; i < meta.size(); ++i) {
    nlohmann::ordered_json acc = {{"componentType", meta[i].component_type}, {"count", points}, {"type", meta[i].type}};
    if (meta[i].normalized) acc["normalized"] = true;
    attributes[meta[i].semantic] = accessors.size();
    draco_attributes[meta[i].semantic] = layout.attribute_ids[i];
    accessors.push_back(acc);
  }
  nlohmann::ordered_json primitive = {{"attributes", attributes}, {"indices", 0}, {"mode", 4}};
  primitive["extensions"][kDracoExt] = {{"bufferView", 0}, {"attributes", draco_attributes}};
  j["meshes"] = nlohmann::ordered_json::array({{{"primitives", {primitive}}}});
  j["accessors"] = accessors;
  j["bufferViews"] = nlohmann::ordered_json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", draco->size()}}});
  j["buffers"] = nlohmann::ordered_json::array({{{"byteLength", draco->size()}}});
  if (!dropped.empty()) j["asset"]["extras"] = {{"pare_dropped", dropped}};

  std::string json = j.dump();
  while (json.size() % 4) json.push_back(' ');
  std::string bin = std::move(draco.value());
  while (bin.size() % 4) bin.push_back('\0');
  const std::uint64_t total = 12 + 8 + json.size() + 8 + bin.size();
  if (total > 0xFFFFFFFFu) return error_in_file(name, "a .glb cannot exceed 4 GiB", ErrorCode::Unsupported);
  std::string head;
  put_u32(head, kGlbMagic);
  put_u32(head, 2);
  put_u32(head, static_cast<std::uint32_t>(total));
  put_u32(head, static_cast<std::uint32_t>(json.size()));
  put_u32(head, kJsonChunk);
  out.put(head);
  out.put(json);
  head.clear();
  put_u32(head, static_cast<std::uint32_t>(bin.size()));
  put_u32(head, kBinChunk);
  out.put(head);
  out.put(bin);
  return Status::ok();
}

namespace {

using Json = nlohmann::json;

// Raw bytes of an accessor's elements, checked against the buffer view and the BIN chunk.
struct AccessorView {
  const std::byte* base = nullptr;
  std::size_t count = 0, stride = 0, elem = 0;
  int component_type = 0;
  int comps = 0;
};

int type_components(const std::string& t) {
  if (t == "SCALAR") return 1;
  if (t == "VEC2") return 2;
  if (t == "VEC3") return 3;
  if (t == "VEC4") return 4;
  return 0;
}

int component_bytes(int ct) {
  switch (ct) {
    case 5120:
    case kUByte: return 1;
    case 5122:
    case kUShort: return 2;
    case kUInt:
    case kFloat: return 4;
    default: return 0;
  }
}

Status accessor_view(const Json& j, std::size_t index, Bytes bin, std::string_view name, AccessorView& v) {
  const std::string where = std::string(name) + ": accessor " + std::to_string(index);
  if (!j.contains("accessors") || index >= j["accessors"].size()) return error_in_file(where, "does not exist");
  const Json& a = j["accessors"][index];
  if (!a.contains("bufferView")) return error_in_file(where, "has no buffer view", ErrorCode::Unsupported);
  if (a.contains("sparse")) return error_in_file(where, "is sparse", ErrorCode::Unsupported);
  v.component_type = a.at("componentType").get<int>();
  v.comps = type_components(a.at("type").get<std::string>());
  const int cb = component_bytes(v.component_type);
  if (v.comps == 0 || cb == 0) return error_in_file(where, "has an unknown type");
  v.count = a.at("count").get<std::size_t>();
  v.elem = std::size_t(cb) * std::size_t(v.comps);
  const std::size_t bv_index = a["bufferView"].get<std::size_t>();
  if (!j.contains("bufferViews") || bv_index >= j["bufferViews"].size())
    return error_in_file(where, "names a missing buffer view");
  const Json& bv = j["bufferViews"][bv_index];
  if (bv.value("buffer", 0) != 0) return error_in_file(where, "uses an external buffer", ErrorCode::Unsupported);
  const std::size_t bv_off = bv.value("byteOffset", std::size_t{0});
  const std::size_t bv_len = bv.at("byteLength").get<std::size_t>();
  const std::size_t acc_off = a.value("byteOffset", std::size_t{0});
  v.stride = bv.value("byteStride", v.elem);
  if (v.stride < v.elem) return error_in_file(where, "has a stride below its element size");
  if (bv_off > bin.size() || bv_len > bin.size() - bv_off) return error_in_file(where, "buffer view lies outside BIN");
  if (v.count > 0) {
    const std::size_t need = acc_off + (v.count - 1) * v.stride + v.elem;
    if (acc_off > bv_len || v.count > bv_len / v.stride + 1 || need > bv_len)
      return error_in_file(where, "runs past its buffer view");
  }
  v.base = bin.data() + bv_off + acc_off;
  return Status::ok();
}

Result<Mesh> read_plain_primitive(const Json& j, const Json& prim, Bytes bin, std::string_view name) {
  AccessorView pos;
  PARE_RETURN_IF_ERROR(accessor_view(j, prim.at("attributes").at("POSITION").get<std::size_t>(), bin, name, pos));
  if (pos.component_type != kFloat || pos.comps != 3)
    return error_in_file(name, "POSITION is not float VEC3", ErrorCode::Unsupported);
  if (pos.count >= kInvalidVertex) return error_in_file(name, "too many vertices", ErrorCode::Unsupported);
  Mesh m;
  m.positions.resize(3 * pos.count);
  for (std::size_t i = 0; i < pos.count; ++i) {
    std::memcpy(&m.positions[3 * i], pos.base + i * pos.stride, 12);
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(m.positions[3 * i + c]))
        return error_in_file(name, "vertex " + std::to_string(i) + " has a non-finite coordinate");
  }
  if (prim.contains("indices")) {
    AccessorView idx;
    PARE_RETURN_IF_ERROR(accessor_view(j, prim["indices"].get<std::size_t>(), bin, name, idx));
    if (idx.comps != 1 ||
        (idx.component_type != kUByte && idx.component_type != kUShort && idx.component_type != kUInt))
      return error_in_file(name, "indices are not unsigned scalars");
    if (idx.count % 3) return error_in_file(name, "index count is not a multiple of 3");
    m.triangles.resize(idx.count);
    for (std::size_t i = 0; i < idx.count; ++i) {
      const std::byte* p = idx.base + i * idx.stride;
      std::uint32_t v = idx.component_type == kUByte    ? std::uint32_t(load<std::uint8_t>(p))
                        : idx.component_type == kUShort ? std::uint32_t(load<std::uint16_t>(p))
                                                        : load<std::uint32_t>(p);
      if (v >= pos.count)
        return error_in_file(name, "index " + std::to_string(i) + " names vertex " + std::to_string(v) + " of " +
                                       std::to_string(pos.count));
      m.triangles[i] = v;
    }
  } else {
    if (pos.count % 3) return error_in_file(name, "unindexed vertex count is not a multiple of 3");
    m.triangles.resize(pos.count);
    for (std::size_t i = 0; i < pos.count; ++i) m.triangles[i] = static_cast<VertexIndex>(i);
  }
  return m;
}

// `bin_at`: the BIN data's offset in the file, for messages.
Result<Mesh> read_draco_primitive(const Json& j, const Json& ext, Bytes bin, std::size_t bin_at,
                                  std::string_view name) {
  // The JSON is checked before the (possibly slow) Draco decode, not after.
  if (!ext.is_object() || !ext.contains("attributes") || !ext["attributes"].is_object())
    return error_at_byte(name, 20, "in the JSON chunk: the Draco extension has no \"attributes\" object");
  const std::size_t bv_index = ext.at("bufferView").get<std::size_t>();
  if (!j.contains("bufferViews") || bv_index >= j["bufferViews"].size())
    return error_in_file(name, "the Draco extension names a missing buffer view");
  const Json& bv = j["bufferViews"][bv_index];
  const std::size_t off = bv.value("byteOffset", std::size_t{0});
  const std::size_t len = bv.at("byteLength").get<std::size_t>();
  if (off > bin.size() || len > bin.size() - off)
    return error_at_byte(name, bin_at + std::min(off, bin.size()),
                         "the Draco buffer view (" + std::to_string(len) + " bytes) lies outside the BIN chunk");
  // Offsets in messages count from the start of the file: 12-byte header,
  // the JSON chunk, then the BIN chunk's own 8-byte header.
  auto dm = decode_draco(bin.subspan(off, len), std::string(name) + ": Draco buffer view " + std::to_string(bv_index));
  if (!dm) return dm.status();
  // Attributes by the extension's unique ids, so a file whose Draco types and
  // glTF semantics differ still lands in the right slots.
  auto full = from_draco(*dm.value(), name, nullptr, nullptr);
  if (!full) return full.status();
  Mesh m;
  m.positions = std::move(full->positions);
  m.triangles = std::move(full->triangles);
  const Json& attrs = ext.at("attributes");
  static constexpr std::pair<const char*, AttributeSemantic> kSlots[] = {{"COLOR_0", AttributeSemantic::Color},
                                                                         {"TEXCOORD_0", AttributeSemantic::TexCoord},
                                                                         {"NORMAL", AttributeSemantic::Normal}};
  for (const auto& [semantic, sem] : kSlots) {
    if (!attrs.contains(semantic)) continue;
    const draco::PointAttribute* pa = dm.value()->GetAttributeByUniqueId(attrs[semantic].get<std::uint32_t>());
    if (!pa) return error_in_file(name, std::string("the Draco data has no attribute for ") + semantic);
    VertexAttribute a;
    a.name = semantic;
    PARE_RETURN_IF_ERROR(attribute_from_draco(*pa, m.vertex_count(), name, a));
    a.semantic = sem;
    a.name = sem == AttributeSemantic::Color ? "color" : sem == AttributeSemantic::Normal ? "normal" : "texcoord";
    if (sem == AttributeSemantic::TexCoord) {
      if (a.type != ScalarType::Float32 || a.components < 2) continue;
      flip_v(a);
    }
    m.attributes.push_back(std::move(a));
  }
  return m;
}

}  // namespace

Result<Mesh> read_glb(Bytes bytes, std::string_view name, ReadInfo& info) {
  info.binary = true;
  if (bytes.size() < 20) return error_at_byte(name, bytes.size(), "truncated GLB header");
  if (get_u32(bytes.data()) != kGlbMagic) return error_at_byte(name, 0, "not a GLB file");
  if (get_u32(bytes.data() + 4) != 2)
    return error_at_byte(name, 4, "unsupported glTF version " + std::to_string(get_u32(bytes.data() + 4)));
  const std::uint32_t length = get_u32(bytes.data() + 8);
  if (length > bytes.size())
    return error_at_byte(
        name, 8,
        "GLB says " + std::to_string(length) + " bytes, the file has " + std::to_string(bytes.size()) + " (truncated)");
  if (length < 20) return error_at_byte(name, 8, "GLB says " + std::to_string(length) + " bytes, less than its header");
  if (length < bytes.size()) add_note(info.warnings, std::to_string(bytes.size() - length) + " bytes after the GLB");
  bytes = bytes.first(length);
  const std::uint32_t json_len = get_u32(bytes.data() + 12);
  if (get_u32(bytes.data() + 16) != kJsonChunk) return error_at_byte(name, 16, "the first GLB chunk is not JSON");
  if (json_len > bytes.size() - 20) return error_at_byte(name, 12, "the JSON chunk runs past the file (truncated)");
  Bytes bin;
  std::size_t bin_at = 0;
  std::size_t at = 20 + std::size_t{json_len};
  at = (at + 3) & ~std::size_t{3};
  if (at + 8 <= bytes.size()) {
    const std::uint32_t bin_len = get_u32(bytes.data() + at);
    if (get_u32(bytes.data() + at + 4) == kBinChunk) {
      if (bin_len > bytes.size() - at - 8)
        return error_at_byte(name, at, "the BIN chunk runs past the file (truncated)");
      bin = bytes.subspan(at + 8, bin_len);
      bin_at = at + 8;
    }
  }
  const Json j = Json::parse(as_text(bytes.subspan(20, json_len)), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return error_at_byte(name, 20, "the JSON chunk is not valid JSON");
  std::string where = "the document";  // the JSON being read, for a message
  try {
    if (!j.contains("meshes") || !j["meshes"].is_array() || j["meshes"].empty())
      return error_in_file(name, "the glTF holds no mesh");
    Mesh out;
    std::size_t primitives = 0, mesh_index = 0;
    for (const Json& mesh : j["meshes"]) {
      std::size_t prim_index = 0;
      where = "meshes[" + std::to_string(mesh_index++) + "]";
      for (const Json& prim : mesh.at("primitives")) {
        where = "meshes[" + std::to_string(mesh_index - 1) + "].primitives[" + std::to_string(prim_index++) + "]";
        if (prim.value("mode", 4) != 4) {
          add_note(info.dropped_attributes, "a primitive that is not triangles");
          continue;
        }
        Result<Mesh> part = Status();
        if (prim.contains("extensions") && prim["extensions"].contains(kDracoExt))
          part = read_draco_primitive(j, prim["extensions"][kDracoExt], bin, bin_at, name);
        else
          part = read_plain_primitive(j, prim, bin, name);
        if (!part) return part.status();
        ++primitives;
        if (primitives == 1) {
          out = std::move(part.value());
          continue;
        }
        // Several primitives: one mesh of positions and triangles only.
        if (!out.attributes.empty()) {
          add_note(info.dropped_attributes, "vertex attributes (the file holds several primitives)");
          out.attributes.clear();
        }
        const std::size_t base = out.vertex_count();
        if (base + part->vertex_count() >= kInvalidVertex)
          return error_in_file(name, "too many vertices", ErrorCode::Unsupported);
        out.positions.insert(out.positions.end(), part->positions.begin(), part->positions.end());
        for (VertexIndex v : part->triangles) out.triangles.push_back(static_cast<VertexIndex>(base + v));
      }
    }
    return out;
  } catch (const nlohmann::json::exception& e) {
    return error_at_byte(name, 20, "malformed glTF JSON in the JSON chunk, at " + where + ": " + e.what());
  }
}

}  // namespace pare::io::detail
