// Shared by the io tests: a byte builder for hand-made binary files, a scratch
// directory, exact mesh comparison, the error-message contract, and a watch on
// the largest single allocation (alloc_watch.cpp replaces operator new).
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/core/status.h"
#include "pare/io/mesh_io.h"

namespace pare::test {

inline std::span<const std::byte> as_bytes(std::string_view s) {
  return {reinterpret_cast<const std::byte*>(s.data()), s.size()};
}

// Appends scalars in a chosen byte order, so tests can draw binary files field by field.
class ByteWriter {
 public:
  explicit ByteWriter(bool big_endian = false) : big_(big_endian) {}
  ByteWriter& text(std::string_view s) {
    out_.append(s);
    return *this;
  }
  template <typename T>
  ByteWriter& put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big_ != (std::endian::native == std::endian::big))
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    out_.append(b, sizeof(T));
    return *this;
  }
  // One value stored as the PLY type named by `type` ("uchar", "int", "double", ...).
  ByteWriter& put_as(std::string_view type, double v);
  const std::string& str() const { return out_; }
  std::size_t size() const { return out_.size(); }

 private:
  bool big_;
  std::string out_;
};

inline ByteWriter& ByteWriter::put_as(std::string_view type, double v) {
  if (type == "int8") type = "char";
  if (type == "uint8") type = "uchar";
  if (type == "int16") type = "short";
  if (type == "uint16") type = "ushort";
  if (type == "int32") type = "int";
  if (type == "uint32") type = "uint";
  if (type == "float32") type = "float";
  if (type == "float64") type = "double";
  if (type == "char") return put(static_cast<std::int8_t>(v));
  if (type == "uchar") return put(static_cast<std::uint8_t>(v));
  if (type == "short") return put(static_cast<std::int16_t>(v));
  if (type == "ushort") return put(static_cast<std::uint16_t>(v));
  if (type == "int") return put(static_cast<std::int32_t>(v));
  if (type == "uint") return put(static_cast<std::uint32_t>(v));
  if (type == "float") return put(static_cast<float>(v));
  if (type == "double") return put(v);
  ADD_FAILURE() << "unknown PLY type " << type;
  return *this;
}

// A fresh directory under the system temp dir, removed with its contents.
class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string leaf = std::string("pare_io_") + (info ? info->test_suite_name() : "x") + "_" +
                       (info ? info->name() : "y") + "_" + std::to_string(::getpid());
    for (char& c : leaf)
      if (c == '/') c = '_';
    path_ = std::filesystem::temp_directory_path() / leaf;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(std::string_view name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }
  // Every entry in the directory, sorted.
  std::vector<std::string> entries() const {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(path_)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  std::filesystem::path path_;
};

std::string read_file_bytes(const std::string& path);
void write_file_bytes(const std::string& path, std::string_view bytes);

// Reads `bytes` as `format` under the name "input.<ext>".
Result<Mesh> read_bytes(std::string_view bytes, io::Format format, io::ReadInfo* info = nullptr,
                        std::string_view name = "input");

// The contract for bad data: InvalidInput, and a message that starts with the
// file's name followed by a place in it (": byte N: " or ":LINE: ").
::testing::AssertionResult is_located_error(const Status& s, std::string_view name);

// Whether the message places the error at this byte offset / line.
inline bool at_byte(const Status& s, std::size_t offset) {
  return s.message().find(": byte " + std::to_string(offset) + ": ") != std::string::npos;
}
inline bool at_line(const Status& s, std::string_view name, std::size_t line) {
  return s.message().rfind(std::string(name) + ":" + std::to_string(line) + ": ", 0) == 0;
}

// Exact equality of positions, triangles and attributes (name, semantic, type,
// components, bytes; component names only when `names` is set).
::testing::AssertionResult same_mesh(const Mesh& a, const Mesh& b, bool names = true);

// A mesh that can come out of a reader: indices in range, attribute sizes
// right, coordinates finite.
::testing::AssertionResult well_formed(const Mesh& m);

// A mesh with one attribute of every kind the PLY writer knows, deterministic values.
Mesh with_all_attribute_kinds(Mesh m);

// Builds an attribute from typed values.
template <typename T>
VertexAttribute make_attribute(std::string name, AttributeSemantic sem, ScalarType type, std::uint32_t comps,
                               const std::vector<T>& values) {
  VertexAttribute a;
  a.name = std::move(name);
  a.semantic = sem;
  a.type = type;
  a.components = comps;
  a.data.resize(values.size() * sizeof(T));
  std::memcpy(a.data.data(), values.data(), a.data.size());
  return a;
}

// The largest single operator new request made while a watch is alive.
class AllocationWatch {
 public:
  AllocationWatch();
  ~AllocationWatch();
  AllocationWatch(const AllocationWatch&) = delete;
  AllocationWatch& operator=(const AllocationWatch&) = delete;
  std::size_t largest() const;
};

}  // namespace pare::test
