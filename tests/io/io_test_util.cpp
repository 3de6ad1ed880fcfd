#include "io/io_test_util.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace pare::test {

std::string read_file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void write_file_bytes(const std::string& path, std::string_view bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

Result<Mesh> read_bytes(std::string_view bytes, io::Format format, io::ReadInfo* info, std::string_view name) {
  return io::read_mesh_from_memory(as_bytes(bytes), format, name, info);
}

::testing::AssertionResult is_located_error(const Status& s, std::string_view name) {
  if (s.is_ok()) return ::testing::AssertionFailure() << "expected an error, got success";
  if (s.code() != ErrorCode::InvalidInput)
    return ::testing::AssertionFailure() << "expected InvalidInput, got code " << int(s.code()) << ": " << s.message();
  const std::string& m = s.message();
  if (m.rfind(std::string(name), 0) != 0)
    return ::testing::AssertionFailure() << "message does not start with '" << name << "': " << m;
  // After the name: ": byte N: what" or ":N: what".
  std::string_view rest = std::string_view(m).substr(name.size());
  const std::string_view byte_tag = ": byte ";
  if (rest.substr(0, byte_tag.size()) == byte_tag)
    rest.remove_prefix(byte_tag.size());
  else if (!rest.empty() && rest[0] == ':')
    rest.remove_prefix(1);
  else
    rest = {};
  std::size_t digits = 0;
  while (digits < rest.size() && rest[digits] >= '0' && rest[digits] <= '9') ++digits;
  if (digits == 0 || rest.substr(digits, 2) != ": " || rest.size() == digits + 2)
    return ::testing::AssertionFailure() << "message names no byte offset or line: " << m;
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult same_mesh(const Mesh& a, const Mesh& b, bool names) {
  if (a.positions.size() != b.positions.size())
    return ::testing::AssertionFailure() << "vertex counts " << a.vertex_count() << " vs " << b.vertex_count();
  if (std::memcmp(a.positions.data(), b.positions.data(), a.positions.size() * sizeof(float)) != 0) {
    for (std::size_t i = 0; i < a.positions.size(); ++i)
      if (std::memcmp(&a.positions[i], &b.positions[i], sizeof(float)) != 0)
        return ::testing::AssertionFailure()
               << "position component " << i << ": " << a.positions[i] << " vs " << b.positions[i];
  }
  if (a.triangles != b.triangles) {
    if (a.triangles.size() != b.triangles.size())
      return ::testing::AssertionFailure() << "triangle counts " << a.triangle_count() << " vs " << b.triangle_count();
    for (std::size_t i = 0; i < a.triangles.size(); ++i)
      if (a.triangles[i] != b.triangles[i])
        return ::testing::AssertionFailure()
               << "triangle index " << i << ": " << a.triangles[i] << " vs " << b.triangles[i];
  }
  if (a.attributes.size() != b.attributes.size())
    return ::testing::AssertionFailure() << "attribute counts " << a.attributes.size() << " vs " << b.attributes.size();
  for (std::size_t i = 0; i < a.attributes.size(); ++i) {
    const VertexAttribute& x = a.attributes[i];
    const VertexAttribute& y = b.attributes[i];
    if (x.name != y.name || x.semantic != y.semantic || x.type != y.type || x.components != y.components)
      return ::testing::AssertionFailure()
             << "attribute " << i << " differs: '" << x.name << "' sem " << int(x.semantic) << " type " << int(x.type)
             << " x" << x.components << " vs '" << y.name << "' sem " << int(y.semantic) << " type " << int(y.type)
             << " x" << y.components;
    if (names && x.component_names != y.component_names)
      return ::testing::AssertionFailure() << "attribute '" << x.name << "' component names differ";
    if (x.data != y.data) return ::testing::AssertionFailure() << "attribute '" << x.name << "' bytes differ";
  }
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult well_formed(const Mesh& m) {
  if (m.positions.size() % 3 || m.triangles.size() % 3)
    return ::testing::AssertionFailure() << "array sizes not multiples of 3";
  for (float f : m.positions)
    if (!std::isfinite(f)) return ::testing::AssertionFailure() << "non-finite position";
  for (VertexIndex i : m.triangles)
    if (i >= m.vertex_count()) return ::testing::AssertionFailure() << "index " << i << " out of range";
  for (const VertexAttribute& a : m.attributes)
    if (a.components == 0 || a.data.size() != m.vertex_count() * a.stride())
      return ::testing::AssertionFailure() << "attribute '" << a.name << "' has the wrong size";
  return ::testing::AssertionSuccess();
}

Mesh with_all_attribute_kinds(Mesh m) {
  const std::size_t n = m.vertex_count();
  std::vector<std::uint8_t> rgba;
  std::vector<float> normal, uv;
  std::vector<double> quality;
  std::vector<std::int16_t> label;
  std::vector<std::uint32_t> id;
  std::vector<std::int8_t> flag;
  std::vector<std::uint16_t> level;
  std::vector<std::int32_t> segment;
  for (std::size_t v = 0; v < n; ++v) {
    for (int k = 0; k < 4; ++k) rgba.push_back(static_cast<std::uint8_t>((v * 37 + k * 101) & 0xff));
    const float* p = &m.positions[3 * v];
    const double len = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]) + 1e-3;
    for (int k = 0; k < 3; ++k) normal.push_back(static_cast<float>(p[k] / len));
    uv.push_back(static_cast<float>(v) / 7.0f);
    uv.push_back(1.0f / static_cast<float>(v + 3));
    quality.push_back(1.0 / (static_cast<double>(v) + 0.1));  // not representable in float
    label.push_back(static_cast<std::int16_t>(static_cast<int>(v % 1000) - 500));
    id.push_back(static_cast<std::uint32_t>(0xF0000000u + v));
    flag.push_back(static_cast<std::int8_t>(static_cast<int>(v % 256) - 128));
    level.push_back(static_cast<std::uint16_t>(65535 - v % 65536));
    segment.push_back(-static_cast<std::int32_t>(v) - 1000000);
  }
  m.attributes.push_back(make_attribute("color", AttributeSemantic::Color, ScalarType::UInt8, 4, rgba));
  m.attributes.push_back(make_attribute("normal", AttributeSemantic::Normal, ScalarType::Float32, 3, normal));
  m.attributes.push_back(make_attribute("texcoord", AttributeSemantic::TexCoord, ScalarType::Float32, 2, uv));
  m.attributes.push_back(make_attribute("quality", AttributeSemantic::Generic, ScalarType::Float64, 1, quality));
  m.attributes.push_back(make_attribute("label", AttributeSemantic::Generic, ScalarType::Int16, 1, label));
  m.attributes.push_back(make_attribute("id", AttributeSemantic::Generic, ScalarType::UInt32, 1, id));
  m.attributes.push_back(make_attribute("flag", AttributeSemantic::Generic, ScalarType::Int8, 1, flag));
  m.attributes.push_back(make_attribute("level", AttributeSemantic::Generic, ScalarType::UInt16, 1, level));
  m.attributes.push_back(make_attribute("segment", AttributeSemantic::Generic, ScalarType::Int32, 1, segment));
  return m;
}

}  // namespace pare::test
