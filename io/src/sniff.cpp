#include "pare/io/sniff.h"

#include <cstring>
#include <string>

#include "draco_internal.h"
#include "io_common.h"
#include "volume_common.h"

namespace pare::io {
namespace {

bool has_at(detail::Bytes b, std::size_t offset, std::string_view magic) {
  return b.size() >= offset + magic.size() && std::memcmp(b.data() + offset, magic.data(), magic.size()) == 0;
}

bool binary_stl_by_size(detail::Bytes head, std::uint64_t file_size) {
  if (head.size() < 84 || file_size < 84) return false;
  std::uint32_t count = 0;
  std::memcpy(&count, head.data() + 80, 4);  // little-endian on every platform pare builds for
  return file_size == 84 + 50 * std::uint64_t(count);
}

// As the STL reader decides ASCII: "solid" after any blanks, in any case.
bool starts_with_solid(std::string_view t) {
  const std::size_t i = t.find_first_not_of(" \t\r\n");
  if (i == std::string_view::npos || t.size() - i < 5) return false;
  for (std::size_t k = 0; k < 5; ++k)
    if ((t[i + k] | 0x20) != "solid"[k]) return false;
  return true;
}

bool nifti_header_size(detail::Bytes head) {
  if (head.size() < 4) return false;
  const auto b = [&](int i) { return std::uint32_t(std::to_integer<unsigned char>(head[std::size_t(i)])); };
  const std::uint32_t le = b(0) | b(1) << 8 | b(2) << 16 | b(3) << 24;
  const std::uint32_t be = b(3) | b(2) << 8 | b(1) << 16 | b(0) << 24;
  return le == 348 || be == 348;
}

// The statements an OBJ file's first line may hold (wavefront's list).
bool looks_like_obj(std::string_view t) {
  if (t.find('\0') != std::string_view::npos) return false;
  if (t.substr(0, 3) == "\xEF\xBB\xBF") t.remove_prefix(3);
  std::size_t i = t.find_first_not_of(" \t\r\n");
  if (i == std::string_view::npos) return t.size() < kSniffBytes;  // blank so far; the reader decides
  t.remove_prefix(i);
  const std::string_view word = t.substr(0, t.find_first_of(" \t\r\n"));
  if (!word.empty() && word[0] == '#') return true;
  for (std::string_view k :
       {"v", "vt", "vn", "vp", "f", "l", "p", "o", "g", "s", "mtllib", "usemtl", "cstype", "deg", "curv", "surf", "mg"})
    if (word == k) return true;
  return false;
}

}  // namespace

std::string_view sniff_format(std::span<const std::byte> head, std::uint64_t file_size, bool obj_allowed) {
  if (detail::looks_like_ply(head)) return "ply";
  if (detail::looks_like_drc(head)) return "drc";
  if (detail::looks_like_draco_stream(head)) return "pdrc";
  if (detail::looks_like_glb(head)) return "glb";
  if (binary_stl_by_size(head, file_size) || starts_with_solid(detail::as_text(head))) return "stl";
  if (has_at(head, 0, "NRRD")) return "nrrd";
  if (has_at(head, 128, "DICM")) return "dicom";
  if (detail::is_gzip(head) || nifti_header_size(head)) return "nifti";
  if (obj_allowed && looks_like_obj(detail::as_text(head))) return "obj";
  return "";
}

}  // namespace pare::io
