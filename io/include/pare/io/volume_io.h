// Volume files in: NIfTI-1 (.nii, .nii.gz), NRRD (.nrrd with an attached
// header, .nhdr with a detached raw or gzip data file) and DICOM series (a
// directory or a DICOMDIR, pare/io/dicom.h). Knows no algorithm.
//
// Contract:
// - Readers never trust the file: every header field is checked, and an error
//   names the file and the byte offset (NIfTI, binary data) or line (NRRD header).
//   Nothing is allocated before the header's claimed size has been checked
//   against what the file can hold: for raw data its size, for gzip data the
//   largest size deflate can expand it to (1032:1). Decompression stops at the
//   size the header announces, so a gzip bomb costs no more than that.
// - NIfTI: both byte orders; datatypes int8, uint8, int16, uint16, int32, uint32,
//   float32, float64 (others are Unsupported); scl_slope/scl_inter kept as
//   Volume::slope/intercept (slope 0 or non-finite means none); the sform is used
//   when sform_code > 0, else the qform quaternion when qform_code > 0, else the
//   pixdim scaling. More than three dimensions: the first volume is read and
//   VolumeReadInfo::warnings says so. Separate .hdr/.img pairs are Unsupported.
// - NRRD: `type` (all of NRRD's integer and float spellings up to 32 bits, and
//   double), `dimension: 3`, `sizes`, `encoding` raw, gzip or ascii, `endian`,
//   `space directions` + `space origin` (else `spacings`), `space` (LPS and
//   scanner-xyz are converted to RAS, RAS kept), `byte skip`, `line skip`,
//   `data file` (one file, relative to the header's directory).
// - The Volume is RAS+ millimetres as described in core/volume.h.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>

#include "pare/core/status.h"
#include "pare/core/volume.h"
#include "pare/io/dicom.h"

namespace pare::io {

enum class VolumeFormat { Unknown, Nifti, Nrrd, Dicom };

// By extension, case-insensitive: .nii, .nii.gz -> Nifti; .nrrd, .nhdr -> Nrrd;
// a directory or a file named DICOMDIR -> Dicom (the one case that asks the file system).
VolumeFormat volume_format_from_path(std::string_view path);

// True when the path names a volume rather than a mesh (the extensions above).
inline bool is_volume_path(std::string_view path) { return volume_format_from_path(path) != VolumeFormat::Unknown; }

struct VolumeReadInfo {
  VolumeFormat format = VolumeFormat::Unknown;
  bool gzip = false;
  bool big_endian = false;
  std::size_t file_bytes = 0;  // the file as stored (compressed, header file for .nhdr)
  std::size_t data_bytes = 0;  // voxel bytes after decompression
  // Oddities that were tolerated, '; '-separated (first volume of a 4-D file,
  // zero pixdim taken as 1 mm, unknown NRRD fields).
  std::string warnings;
  DicomInfo dicom;  // format Dicom: the series read, the others, what was skipped
};

// Format by extension; an unknown extension is sniffed (NIfTI sizeof_hdr,
// gzip magic, "NRRD" magic). A file that cannot be opened or read is an IoError.
// `dicom` chooses the series of a DICOM folder (default: the one with most slices).
Result<Volume> read_volume(const std::string& path, VolumeReadInfo* info = nullptr,
                           const DicomReadOptions& dicom = {});

// The same parsers over bytes in memory; `name` is used in error messages.
// A gzip stream (magic 1f 8b) is inflated first for NIfTI. An NRRD with a
// detached `data file` needs the file system: Unsupported here. Dicom reads the
// bytes as a folder of one file (read_dicom_from_memory takes several).
Result<Volume> read_volume_from_memory(std::span<const std::byte> bytes, VolumeFormat format, std::string_view name,
                                       VolumeReadInfo* info = nullptr);

}  // namespace pare::io
