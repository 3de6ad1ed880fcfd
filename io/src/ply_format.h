// PLY internals shared by the header parser (ply.cpp), the reader
// (ply_reader.cpp) and the writer (ply_writer.cpp). Internal to io.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "io_common.h"

namespace pare::io::detail {

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

struct Prop {
  std::string name;
  bool list = false;
  ScalarType type = ScalarType::Float32;      // value type; for a list the item type
  ScalarType count_type = ScalarType::UInt8;  // list only
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Prop> props;
  std::size_t line = 0;  // header line, for messages
  bool has_list = false;
  std::size_t scalar_bytes = 0;  // the packed size of the scalar properties
  std::size_t min_binary = 0;    // a record's smallest binary size (lists empty)
};

struct Header {
  PlyFormat format = PlyFormat::Ascii;
  std::vector<Element> elements;
  std::size_t body_offset = 0;
  std::size_t body_line = 0;  // the first body line (ASCII messages)
};

std::optional<ScalarType> parse_type(std::string_view t);
const char* type_name(ScalarType t);
std::int64_t type_min(ScalarType t);
std::int64_t type_max(ScalarType t);
// Parses one ASCII value of `type` into dst (host order). False on a bad token
// or a value outside the type's range.
bool parse_ascii_scalar(std::string_view tok, ScalarType type, std::byte* dst);
// The attribute name a semantic group gets when it has none of its own.
const char* semantic_attr_name(AttributeSemantic s);
Result<Header> parse_header(Bytes bytes, std::string_view name, ReadInfo& info);

}  // namespace pare::io::detail
