// pare::Mesh <-> draco::Mesh and the single-mesh .drc form.
//
// The draco::Mesh is filled in place (one position attribute with an identity
// point mapping, faces written by index) rather than through
// TriangleSoupMeshBuilder, which copies every corner and deduplicates them
// again: about 16x slower and three times the memory on a 5M-triangle mesh.
#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/core/decoder_buffer.h>
#include <draco/core/encoder_buffer.h>
#include <draco/metadata/geometry_metadata.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "draco_internal.h"

namespace pare::io {
namespace detail {
namespace {

// Float attribute bits; only Float32 is quantized (Draco quantizes nothing else).
// Generic floats stay lossless: pare does not know their scale.
constexpr int kNormalBits = 10;    // octahedral; about 0.1 degree
constexpr int kTexCoordBits = 12;  // 1/4096 of the texture
constexpr int kColorBits = 10;     // finer than 8-bit colour
constexpr const char* kUInt32Entry = "pare:uint32_as_int32";

draco::DataType draco_type(ScalarType t) {
  switch (t) {
    case ScalarType::Int8: return draco::DT_INT8;
    case ScalarType::UInt8: return draco::DT_UINT8;
    case ScalarType::Int16: return draco::DT_INT16;
    case ScalarType::UInt16: return draco::DT_UINT16;
    case ScalarType::Int32: return draco::DT_INT32;
    case ScalarType::UInt32: return draco::DT_UINT32;
    case ScalarType::Float32: return draco::DT_FLOAT32;
    case ScalarType::Float64: return draco::DT_FLOAT64;
  }
  return draco::DT_INVALID;
}

bool scalar_type(draco::DataType t, ScalarType& out) {
  switch (t) {
    case draco::DT_INT8: out = ScalarType::Int8; return true;
    case draco::DT_UINT8: out = ScalarType::UInt8; return true;
    case draco::DT_INT16: out = ScalarType::Int16; return true;
    case draco::DT_UINT16: out = ScalarType::UInt16; return true;
    case draco::DT_INT32: out = ScalarType::Int32; return true;
    case draco::DT_UINT32: out = ScalarType::UInt32; return true;
    case draco::DT_FLOAT32: out = ScalarType::Float32; return true;
    case draco::DT_FLOAT64: out = ScalarType::Float64; return true;
    default: return false;
  }
}

draco::GeometryAttribute::Type draco_semantic(const VertexAttribute& a) {
  switch (a.semantic) {
    case AttributeSemantic::Color: return draco::GeometryAttribute::COLOR;
    // note: Draco's normal coding assumes three float components; anything
    // else called a normal goes in as generic data.
    case AttributeSemantic::Normal:
      return a.components == 3 && a.type == ScalarType::Float32 ? draco::GeometryAttribute::NORMAL
                                                                : draco::GeometryAttribute::GENERIC;
    case AttributeSemantic::TexCoord: return draco::GeometryAttribute::TEX_COORD;
    case AttributeSemantic::Generic: break;
  }
  return draco::GeometryAttribute::GENERIC;
}

int float_bits(const VertexAttribute& a) {
  if (a.type != ScalarType::Float32) return 0;
  switch (a.semantic) {
    case AttributeSemantic::Color: return kColorBits;
    case AttributeSemantic::Normal: return a.components == 3 ? kNormalBits : 0;
    case AttributeSemantic::TexCoord: return kTexCoordBits;
    case AttributeSemantic::Generic: break;
  }
  return 0;
}

std::string join(const std::vector<std::string>& parts) {
  std::string s;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i) s.push_back(',');
    s.append(parts[i]);
  }
  return s;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> parts;
  std::size_t b = 0;
  for (;;) {
    const std::size_t c = s.find(',', b);
    parts.push_back(s.substr(b, c == std::string::npos ? std::string::npos : c - b));
    if (c == std::string::npos) break;
    b = c + 1;
  }
  return parts;
}

int add_attribute(draco::Mesh& dm, draco::GeometryAttribute::Type type, draco::DataType dt, std::uint32_t comps,
                  bool normalized, const void* data, std::size_t n) {
  draco::GeometryAttribute ga;
  const std::size_t stride = draco::DataTypeLength(dt) * comps;
  ga.Init(type, nullptr, static_cast<std::uint8_t>(comps), dt, normalized, static_cast<std::int64_t>(stride), 0);
  const int id = dm.AddAttribute(ga, true, static_cast<draco::AttributeValueIndex::ValueType>(n));
  if (id >= 0 && n > 0) dm.attribute(id)->buffer()->Write(0, data, n * stride);
  return id;
}

void add_name_metadata(draco::Mesh& dm, int att_id, const std::string& name,
                       const std::vector<std::string>& component_names, bool uint32_as_int32) {
  auto md = std::make_unique<draco::AttributeMetadata>();
  md->AddEntryString("name", name);
  if (uint32_as_int32) md->AddEntryInt(kUInt32Entry, 1);
  if (!component_names.empty()) md->AddEntryString("component_names", join(component_names));
  dm.AddAttributeMetadata(att_id, std::move(md));
}

std::string draco_message(const draco::Status& s) {
  return s.error_msg_string().empty() ? std::string("Draco error ") + std::to_string(int(s.code()))
                                      : s.error_msg_string();
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t bytes, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < bytes; ++i) crc = table[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

Bounds grid_bounds_for(const Mesh& mesh, const WriteOptions& options) {
  return options.grid_bounds.empty ? compute_bounds(mesh.positions) : options.grid_bounds;
}

Status check_draco_options(int quantization_bits, int compression_level, std::string_view name) {
  if (quantization_bits != 0 && (quantization_bits < kMinQuantizationBits || quantization_bits > kMaxQuantizationBits))
    return error_in_file(name,
                         "quantization bits must be " + std::to_string(kMinQuantizationBits) + ".." +
                             std::to_string(kMaxQuantizationBits) + " (or 0 for automatic), got " +
                             std::to_string(quantization_bits),
                         ErrorCode::InvalidArgument);
  if (compression_level < 0 || compression_level > 10)
    return error_in_file(name, "compression level must be 0..10, got " + std::to_string(compression_level),
                         ErrorCode::InvalidArgument);
  return Status::ok();
}

Result<std::string> encode_draco(const Mesh& mesh, const DracoEncodeParams& params, std::string_view name,
                                 DracoLayout* layout) {
  const std::size_t n = mesh.vertex_count();
  const std::size_t f = mesh.triangle_count();
  if (!params.global_ids.empty() && params.global_ids.size() != n)
    return error_in_file(
        name,
        "global vertex ids: " + std::to_string(params.global_ids.size()) + " for " + std::to_string(n) + " vertices",
        ErrorCode::InvalidArgument);
  // Outside the grid Draco's quantizer would wrap silently; half a step of slack is exact rounding.
  if (f == 0)
    return error_in_file(name, "Draco cannot store a mesh without triangles (the chunked stream can)",
                         ErrorCode::InvalidArgument);
  const DracoGrid& g = params.grid;
  const double slack = 0.5 * g.step();
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const double d = double(mesh.positions[i]) - double(g.origin[i % 3]);
    if (!(d >= -slack && d <= double(g.range) + slack))
      return error_in_file(name, "vertex " + std::to_string(i / 3) + " lies outside the quantization box",
                           ErrorCode::InvalidArgument);
  }

  draco::Mesh dm;
  dm.set_num_points(static_cast<draco::PointIndex::ValueType>(n));
  const int pos_id =
      add_attribute(dm, draco::GeometryAttribute::POSITION, draco::DT_FLOAT32, 3, false, mesh.positions.data(), n);
  if (pos_id < 0) return error_in_file(name, "Draco refused the position attribute", ErrorCode::Internal);
  std::vector<int> ids;
  for (const VertexAttribute& a : mesh.attributes) {
    if (a.components > 255)
      return error_in_file(name, "attribute '" + a.name + "' has more than 255 components", ErrorCode::Unsupported);
    draco::DataType dt = draco_type(a.type);
    // note: Draco codes integers as int32, so a uint32 above 2^31 - 1 makes the
    // encoder fail; such attributes go in bit-cast to int32 and are cast back on read.
    bool as_int32 = false;
    if (a.type == ScalarType::UInt32)
      for (std::size_t i = 0; i < n * a.components && !as_int32; ++i)
        as_int32 = load<std::uint32_t>(a.data.data() + 4 * i) > 0x7FFFFFFFu;
    if (as_int32) dt = draco::DT_INT32;
    // note: 8- and 16-bit unsigned colours are normalised (0..255 means 0..1),
    // as glTF and every viewer read them.
    const bool normalized =
        a.semantic == AttributeSemantic::Color && (a.type == ScalarType::UInt8 || a.type == ScalarType::UInt16);
    const int id = add_attribute(dm, draco_semantic(a), dt, a.components, normalized, a.data.data(), n);
    if (id < 0) return error_in_file(name, "Draco refused attribute '" + a.name + "'", ErrorCode::Internal);
    if (params.metadata) add_name_metadata(dm, id, a.name, a.component_names, as_int32);
    ids.push_back(id);
  }
  int gid = -1;
  if (!params.global_ids.empty()) {
    gid = add_attribute(dm, draco::GeometryAttribute::GENERIC, draco::DT_UINT32, 1, false, params.global_ids.data(), n);
    if (gid < 0) return error_in_file(name, "Draco refused the global id attribute", ErrorCode::Internal);
    add_name_metadata(dm, gid, std::string(kGlobalIdAttributeName), {}, false);
  }
  dm.SetNumFaces(f);
  for (std::size_t t = 0; t < f; ++t) {
    draco::Mesh::Face face;
    for (int c = 0; c < 3; ++c) face[c] = draco::PointIndex(mesh.triangles[3 * t + c]);
    dm.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(t)), face);
  }

  draco::ExpertEncoder enc(dm);
  const int speed = 10 - params.compression_level;
  enc.SetSpeedOptions(speed, speed);
  enc.SetAttributeExplicitQuantization(pos_id, g.bits, 3, g.origin, g.range);
  for (std::size_t i = 0; i < ids.size(); ++i)
    if (const int bits = float_bits(mesh.attributes[i]); bits > 0) enc.SetAttributeQuantization(ids[i], bits);
  // note: edgebreaker needs faces; a mesh without any is a valid (if odd) output.
  if (f == 0) enc.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer buffer;
  const draco::Status st = enc.EncodeToBuffer(&buffer);
  if (!st.ok()) return error_in_file(name, "Draco encoding failed: " + draco_message(st), ErrorCode::Internal);
  if (layout) {
    layout->position_id = dm.attribute(pos_id)->unique_id();
    layout->attribute_ids.clear();
    for (int id : ids) layout->attribute_ids.push_back(dm.attribute(id)->unique_id());
  }
  return std::string(buffer.data(), buffer.size());
}

Result<std::unique_ptr<draco::Mesh>> decode_draco(Bytes bytes, std::string_view where) {
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
  if (!type.ok()) return error_in_file(where, "not a Draco mesh: " + draco_message(type.status()));
  if (type.value() != draco::TRIANGULAR_MESH)
    return error_in_file(where, "the Draco data is a point cloud, not a triangle mesh", ErrorCode::Unsupported);
  PARE_RETURN_IF_ERROR(check_draco_counts(bytes, where));
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) return error_in_file(where, "Draco decoding failed: " + draco_message(decoded.status()));
  return std::move(decoded).value();
}

Status attribute_from_draco(const draco::PointAttribute& pa, std::size_t n, std::string_view where,
                            VertexAttribute& a) {
  if (!scalar_type(pa.data_type(), a.type) || pa.num_components() == 0)
    return error_in_file(where, "Draco attribute '" + a.name + "' has an unsupported type", ErrorCode::Unsupported);
  a.components = pa.num_components();
  const std::size_t stride = a.stride();
  if (static_cast<std::size_t>(pa.byte_stride()) < stride)
    return error_in_file(where, "Draco attribute '" + a.name + "' is narrower than its components");
  resize_for_fill(a.data, n * stride);
  for (std::size_t p = 0; p < n; ++p) {
    const auto avi = pa.mapped_index(draco::PointIndex(static_cast<std::uint32_t>(p)));
    if (avi.value() >= pa.size())
      return error_in_file(where, "Draco attribute '" + a.name + "' maps a vertex past its values");
    std::memcpy(a.data.data() + p * stride, pa.GetAddress(avi), stride);
  }
  return Status::ok();
}

Result<Mesh> from_draco(const draco::Mesh& dm, std::string_view where, std::vector<VertexIndex>* ids,
                        std::string* dropped) {
  const std::size_t n = dm.num_points();
  const std::size_t f = dm.num_faces();
  if (n >= kInvalidVertex) return error_in_file(where, "too many vertices", ErrorCode::Unsupported);
  const int pos_id = dm.GetNamedAttributeId(draco::GeometryAttribute::POSITION);
  if (pos_id < 0) return error_in_file(where, "the Draco mesh has no positions");
  const draco::PointAttribute* pos = dm.attribute(pos_id);
  if (pos->num_components() < 3) return error_in_file(where, "Draco positions have fewer than 3 components");
  // note: Draco converts any stored type to float, bools by loading them as
  // bool, which is undefined for bytes other than 0 and 1.
  if (pos->data_type() == draco::DT_BOOL || pos->data_type() == draco::DT_INVALID ||
      pos->data_type() >= draco::DT_TYPES_COUNT)
    return error_at_byte(where, 0, "the Draco data's positions have a non-numeric type");

  Mesh mesh;
  resize_for_fill(mesh.positions, 3 * n);
  for (std::size_t p = 0; p < n; ++p) {
    float xyz[3];
    if (!pos->ConvertValue<float>(pos->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(p))), 3, xyz))
      return error_in_file(where, "Draco position " + std::to_string(p) + " cannot be read as float");
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(xyz[c]))
        return error_in_file(where, "vertex " + std::to_string(p) + " has a non-finite coordinate");
      mesh.positions[3 * p + c] = xyz[c];
    }
  }
  resize_for_fill(mesh.triangles, 3 * f);
  for (std::size_t t = 0; t < f; ++t) {
    const draco::Mesh::Face& face = dm.face(draco::FaceIndex(static_cast<std::uint32_t>(t)));
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t v = face[c].value();
      if (v >= n)
        return error_in_file(where, "Draco face " + std::to_string(t) + " uses vertex " + std::to_string(v) + " of " +
                                        std::to_string(n));
      mesh.triangles[3 * t + c] = v;
    }
  }

  bool have_ids = false;
  for (int i = 0; i < dm.num_attributes(); ++i) {
    if (i == pos_id) continue;
    const draco::PointAttribute* pa = dm.attribute(i);
    std::string name;
    std::string component_names;
    std::int32_t uint32_as_int32 = 0;
    if (const draco::AttributeMetadata* md = dm.GetAttributeMetadataByAttributeId(i)) {
      md->GetEntryString("name", &name);
      md->GetEntryString("component_names", &component_names);
      md->GetEntryInt(kUInt32Entry, &uint32_as_int32);
    }
    if (name == kGlobalIdAttributeName && ids) {
      if (pa->data_type() != draco::DT_UINT32 || pa->num_components() != 1)
        return error_in_file(where, "the global id attribute is not one uint32 per vertex");
      ids->resize(n);
      for (std::size_t p = 0; p < n; ++p) {
        const auto avi = pa->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(p)));
        std::memcpy(&(*ids)[p], pa->GetAddress(avi), 4);
      }
      have_ids = true;
      continue;
    }
    VertexAttribute a;
    switch (pa->attribute_type()) {
      case draco::GeometryAttribute::COLOR: a.semantic = AttributeSemantic::Color; break;
      case draco::GeometryAttribute::NORMAL: a.semantic = AttributeSemantic::Normal; break;
      case draco::GeometryAttribute::TEX_COORD: a.semantic = AttributeSemantic::TexCoord; break;
      default: a.semantic = AttributeSemantic::Generic; break;
    }
    if (name.empty()) {
      static constexpr const char* kDefault[] = {"generic", "color", "normal", "texcoord"};
      name = kDefault[static_cast<int>(a.semantic)];
    }
    a.name = name;
    if (Status s = attribute_from_draco(*pa, n, where, a); !s) {
      if (s.code() != ErrorCode::Unsupported) return s;
      if (dropped) add_note(*dropped, "Draco attribute '" + name + "' of an unsupported type");
      continue;
    }
    if (uint32_as_int32 == 1 && a.type == ScalarType::Int32) a.type = ScalarType::UInt32;
    if (!component_names.empty()) {
      a.component_names = split(component_names);
      if (a.component_names.size() != a.components) a.component_names.clear();
    }
    mesh.attributes.push_back(std::move(a));
  }
  if (ids && !have_ids) return error_in_file(where, "the chunk carries no global vertex ids");
  return mesh;
}

bool looks_like_drc(Bytes bytes) { return bytes.size() >= 5 && std::memcmp(bytes.data(), "DRACO", 5) == 0; }

Result<Mesh> read_drc(Bytes bytes, std::string_view name, ReadInfo& info) {
  info.binary = true;
  auto dm = decode_draco(bytes, std::string(name) + ": byte 0");
  if (!dm) return dm.status();
  return from_draco(*dm.value(), name, nullptr, &info.dropped_attributes);
}

Status encode_drc(const Mesh& mesh, const WriteOptions& options, std::string_view name, OutBuffer& out) {
  PARE_RETURN_IF_ERROR(check_draco_options(options.quantization_bits, options.compression_level, name));
  DracoEncodeParams params;
  params.grid = make_draco_grid(grid_bounds_for(mesh, options), options.quantization_bits);
  params.compression_level = options.compression_level;
  auto bytes = encode_draco(mesh, params, name);
  if (!bytes) return bytes.status();
  out.put(bytes.value());
  return Status::ok();
}

}  // namespace detail

int quantization_bits_for_error(const Bounds& bounds, double max_error) {
  const double range = bounds.empty ? 0.0 : bounds.longest_side();
  if (!(range > 0)) return kMinQuantizationBits;
  if (!(max_error > 0)) return kMaxQuantizationBits;
  for (int bits = kMinQuantizationBits; bits < kMaxQuantizationBits; ++bits) {
    const double step = range / double((std::uint64_t{1} << bits) - 1);
    if (0.5 * std::sqrt(3.0) * step <= max_error) return bits;
  }
  return kMaxQuantizationBits;
}

DracoGrid make_draco_grid(const Bounds& bounds, int bits) {
  DracoGrid g;
  if (!bounds.empty)
    for (int c = 0; c < 3; ++c) g.origin[c] = bounds.min[c];
  const double side = bounds.empty ? 0.0 : bounds.longest_side();
  // note: rounded up so origin + range still reaches the far corner in float.
  const float range = std::nextafter(static_cast<float>(side * (1 + 1e-7)), std::numeric_limits<float>::infinity());
  g.range = side > 0 && std::isfinite(range) ? range : 1.0f;
  g.bits = bits != 0 ? bits : quantization_bits_for_error(bounds, kAutoQuantizationErrorFraction * bounds.diagonal());
  return g;
}

}  // namespace pare::io
