// DICOM image series in: a folder of one file per slice (searched
// recursively), or a DICOMDIR, decoded by GDCM (every transfer syntax it
// decodes: uncompressed little and big endian, RLE, JPEG lossless and lossy,
// JPEG-LS, JPEG 2000). No GDCM type appears here.
//
// Contract:
// - Files are grouped by SeriesInstanceUID. Without DicomReadOptions::series_uid
//   the series with the most slices is read (ties: the smallest UID) and the
//   others are listed in DicomInfo::other_series and in the warnings.
// - Files that are not DICOM, and DICOM objects without an image (a DICOMDIR, a
//   structured report, a presentation state), are skipped and counted.
// - Slices are sorted by ImagePositionPatient projected on the slice normal
//   (row direction x column direction of ImageOrientationPatient), never by file
//   name or InstanceNumber. The slice step is the mean step between the first
//   and last positions; SliceThickness is not used (except for a single slice).
// - Refused, with the file named: a gap that differs from the median gap by
//   more than max(0.01 mm, gap_tolerance x median): "missing slice" when it is a
//   multiple of the median, "duplicated" when two positions coincide, "uneven"
//   otherwise; slices sheared sideways (gantry tilt) by more than the same
//   tolerance; Rows, Columns, PixelSpacing, ImageOrientationPatient, bits or
//   pixel representation that change within the series; multi-frame and colour
//   images (Unsupported); pixel data whose length does not match Rows x Columns
//   x BitsAllocated / 8; a claimed image larger than the file could hold (raw:
//   the file size; compressed: 1032 times it, at least 1 MiB); a folder with no
//   image series.
// - Isolation: GDCM (Debian builds it with its asserts on) parses and decodes in
//   a child process forked on first use and kept for later reads; pare walks each
//   file's element structure first and sends GDCM the bytes it walked. A file on
//   which GDCM aborts, crashes or takes longer than file_timeout_seconds is an
//   error naming it ("GDCM crashed on it (signal 6, Aborted) ..."); pare's own
//   process is never at risk, and the next read starts a fresh GDCM process.
// - Values: the stored integers (BitsStored sign-extended or masked) and, when
//   RescaleSlope/RescaleIntercept are the same on every slice, Volume::slope and
//   intercept; when they differ per slice, the rescaled values as float32.
//   Volume::modality is the DICOM Modality; Volume::hounsfield is true for CT
//   whose RescaleType is absent, "HU", or "US" (unspecified; CT's rescale is HU by definition).
// - Geometry: DICOM patient coordinates are LPS+; Volume::affine is RAS+ mm like
//   the NIfTI reader's, so x and y are negated. Voxel (i, j, k) is column i,
//   row j of the k-th slice in sorted order:
//     LPS = IPP_0 + i * PixelSpacing[1] * row_dir + j * PixelSpacing[0] * col_dir
//           + k * (IPP_last - IPP_0) / (n - 1).
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/status.h"
#include "pare/core/volume.h"

namespace pare::io {

struct DicomReadOptions {
  std::string series_uid;       // empty: the series with the most slices
  double gap_tolerance = 0.05;  // fraction of the median slice gap (see the contract)
  double file_timeout_seconds = 60;  // GDCM's time for one file's header, or one slice's pixels
};

struct DicomSeriesSummary {
  std::string uid, modality, description;
  std::size_t slices = 0;
};

struct DicomInfo {
  DicomSeriesSummary series;                      // the series read
  std::vector<DicomSeriesSummary> other_series;   // the others found, most slices first
  std::size_t files = 0;                          // files looked at
  std::size_t not_dicom = 0;                      // skipped: not DICOM at all
  std::size_t non_image = 0;                      // skipped: DICOM without an image
  std::string transfer_syntax;                    // the first slice's, e.g. "1.2.840.10008.1.2.5 (RLE Lossless)"
  bool rescale_per_slice = false;                 // slope/intercept differ: values stored as float32
  std::string warnings;                           // '; '-separated, as VolumeReadInfo::warnings
};

// A DICOM file in memory; `name` is what errors call it.
struct DicomMemoryFile {
  std::string name;
  std::span<const std::byte> bytes;
};

// True for a directory or a file named DICOMDIR (any case).
bool is_dicom_path(std::string_view path);

// `path` is a directory or a DICOMDIR (its referenced files are read).
Result<Volume> read_dicom_series(const std::string& path, const DicomReadOptions& options = {},
                                 DicomInfo* info = nullptr);

// The same over files in memory, as one folder called `folder_name`.
Result<Volume> read_dicom_from_memory(std::span<const DicomMemoryFile> files, std::string_view folder_name,
                                      const DicomReadOptions& options = {}, DicomInfo* info = nullptr);

}  // namespace pare::io
