// Test data without internet: DICOM series written by GDCM's own writer from a
// pare::Volume (one file per slice, LPS, the volume's orientation, its
// slope/intercept), in any transfer syntax GDCM encodes; and the small edits
// the hostile tests make to a written file. Nothing here is committed as bytes.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "pare/core/volume.h"

namespace pare::test {

enum class DicomSyntax { ExplicitLE, ImplicitLE, BigEndian, Rle, JpegLossless, JpegLs, Jpeg2000Lossless };

struct SeriesOptions {
  DicomSyntax syntax = DicomSyntax::ExplicitLE;
  std::string modality = "CT";
  std::string series_uid;  // empty: a fresh one
  std::string description = "pare test";
  std::string prefix = "IM";  // files are prefix + a scrambled number, so names do not follow positions
};

// The volume (an integer type; raw values are stored, Volume::slope/intercept
// written as RescaleSlope/RescaleIntercept) as one file per k slice in `dir`
// (created). Geometry from Volume::affine (RAS) written in LPS; its first two
// columns must be perpendicular. Returns the paths in slice (k) order.
std::vector<std::string> write_series(const Volume& v, const std::string& dir, const SeriesOptions& o = {});

// Rewrites a DICOM file after editing a string element (VR as DICOM names it, e.g. "DS");
// an empty value with erase = true removes the element.
void set_dicom_string(const std::string& path, unsigned group, unsigned element, const std::string& vr,
                      const std::string& value, bool erase = false);
// Replaces the PixelData with `bytes` bytes of zeros (uncompressed files).
void set_pixel_data_length(const std::string& path, std::size_t bytes);
// Sets a US element (Rows, Columns, ...).
void set_dicom_us(const std::string& path, unsigned group, unsigned element, unsigned value);
// A DICOM object without an image (a Basic Text SR header) at `path`.
void write_non_image(const std::string& path);
// A DICOMDIR beside the files referring to them by relative path.
void write_dicomdir(const std::string& path, const std::vector<std::string>& relative_files);

// The ImagePositionPatient of a file (LPS mm).
std::vector<double> dicom_position(const std::string& path);

// A crop of `v` with a step per axis, keeping its world placement.
Volume sub_volume(const Volume& v, std::array<std::uint64_t, 3> first, std::array<std::uint64_t, 3> count,
                  std::array<std::uint64_t, 3> step);

// The same volume converted to int16 storage with the given rescale (so raw = (value - intercept) / slope).
Volume as_int16(const Volume& v, double slope, double intercept);

// Writes a NIfTI-1 .nii with the volume's affine as sform and its slope/intercept.
void write_nifti(const Volume& v, const std::string& path);

// The world affine turned by `degrees` about the axis (x, y, z) through the world origin.
void rotate_affine(Volume& v, std::array<double, 3> axis, double degrees);

}  // namespace pare::test
