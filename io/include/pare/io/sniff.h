// What a file's first bytes say it holds, for a check before it is read (the
// daemon refuses a job whose input is none of these before accepting it).
// Knows no file: the caller reads the head and says how big the whole file is.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace pare::io {

// Enough of a file for sniff_format: DICOM's magic sits at byte 128.
inline constexpr std::size_t kSniffBytes = 4096;

// "ply", "stl", "obj", "drc", "pdrc", "glb", "nifti", "nrrd", "dicom", or ""
// when the bytes are none of them. `file_size` is the whole file's size
// (a binary STL is known by its size: 84 + 50 bytes a triangle).
// OBJ has no magic: it is text whose first line that is not blank starts with
// an OBJ statement or a comment; "obj" is given only when `obj_allowed` (the
// readers take OBJ by its extension alone).
std::string_view sniff_format(std::span<const std::byte> head, std::uint64_t file_size, bool obj_allowed = false);

}  // namespace pare::io
