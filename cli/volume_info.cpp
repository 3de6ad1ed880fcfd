#include "volume_info.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "pare/io/volume_io.h"

namespace pare::cli {
namespace {

const char* format_name(io::VolumeFormat f) {
  switch (f) {
    case io::VolumeFormat::Nifti: return "NIfTI-1";
    case io::VolumeFormat::Nrrd: return "NRRD";
    case io::VolumeFormat::Dicom: return "DICOM series";
    default: return "unknown";
  }
}

const char* type_name(ScalarType t) {
  switch (t) {
    case ScalarType::Int8: return "int8";
    case ScalarType::UInt8: return "uint8";
    case ScalarType::Int16: return "int16";
    case ScalarType::UInt16: return "uint16";
    case ScalarType::Int32: return "int32";
    case ScalarType::UInt32: return "uint32";
    case ScalarType::Float32: return "float32";
    case ScalarType::Float64: return "float64";
  }
  return "?";
}

}  // namespace

int run_volume_info(const std::string& path, bool json, const std::string& series_uid) {
  io::VolumeReadInfo info;
  io::DicomReadOptions dicom;
  dicom.series_uid = series_uid;
  auto r = io::read_volume(path, &info, dicom);
  if (!r) {
    spdlog::error("{}", r.status().message());
    return 1;
  }
  const Volume& v = r.value();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::uint64_t n = 0, N = v.voxel_count(); n < N; ++n) {
    const double x = v.raw(n) * v.slope + v.intercept;
    if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
  }
  // The world box of the voxel centres: the eight corners of the grid.
  double bmin[3] = {1e300, 1e300, 1e300}, bmax[3] = {-1e300, -1e300, -1e300};
  for (int c = 0; c < 8; ++c) {
    const auto p = v.to_world(c & 1 ? double(v.dims[0] - 1) : 0, c & 2 ? double(v.dims[1] - 1) : 0,
                              c & 4 ? double(v.dims[2] - 1) : 0);
    for (int a = 0; a < 3; ++a) bmin[a] = std::min(bmin[a], p[std::size_t(a)]), bmax[a] = std::max(bmax[a], p[std::size_t(a)]);
  }
  const io::DicomInfo& d = info.dicom;
  if (json) {
    nlohmann::ordered_json j;
    j["file"] = path;
    j["format"] = format_name(info.format);
    j["dims"] = v.dims;
    j["spacing_mm"] = v.spacing;
    j["type"] = type_name(v.type);
    j["slope"] = v.slope;
    j["intercept"] = v.intercept;
    j["value_min"] = lo;
    j["value_max"] = hi;
    j["modality"] = v.modality;
    j["hounsfield"] = v.hounsfield;
    j["affine_ras_mm"] = v.affine;
    j["bounds_min_ras_mm"] = {bmin[0], bmin[1], bmin[2]};
    j["bounds_max_ras_mm"] = {bmax[0], bmax[1], bmax[2]};
    if (info.format == io::VolumeFormat::Dicom) {
      j["series_uid"] = d.series.uid;
      j["series_description"] = d.series.description;
      j["slices"] = d.series.slices;
      j["transfer_syntax"] = d.transfer_syntax;
      j["files"] = d.files;
      j["skipped_not_dicom"] = d.not_dicom;
      j["skipped_non_image"] = d.non_image;
      j["rescale_per_slice"] = d.rescale_per_slice;
      nlohmann::ordered_json others = nlohmann::ordered_json::array();
      for (const auto& s : d.other_series)
        others.push_back({{"uid", s.uid}, {"modality", s.modality}, {"description", s.description}, {"slices", s.slices}});
      j["other_series"] = others;
    }
    if (!info.warnings.empty()) j["warnings"] = info.warnings;
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s (%s)\n", path.c_str(), format_name(info.format));
  std::printf("  grid                  %llu x %llu x %llu voxels, %s\n", (unsigned long long)v.dims[0],
              (unsigned long long)v.dims[1], (unsigned long long)v.dims[2], type_name(v.type));
  std::printf("  spacing               %g x %g x %g mm\n", v.spacing[0], v.spacing[1], v.spacing[2]);
  std::printf("  values                %g .. %g (raw x %g + %g)%s\n", lo, hi, v.slope, v.intercept,
              v.hounsfield ? " HU" : "");
  if (!v.modality.empty()) std::printf("  modality              %s\n", v.modality.c_str());
  std::printf("  voxel centres (RAS)   [%g, %g, %g] .. [%g, %g, %g] mm\n", bmin[0], bmin[1], bmin[2], bmax[0], bmax[1],
              bmax[2]);
  for (int r = 0; r < 3; ++r)
    std::printf("  %s [%9.4f %9.4f %9.4f %10.4f]\n", r == 0 ? "affine (RAS, mm)     " : "                     ",
                v.affine[std::size_t(4 * r)], v.affine[std::size_t(4 * r + 1)], v.affine[std::size_t(4 * r + 2)],
                v.affine[std::size_t(4 * r + 3)]);
  if (info.format == io::VolumeFormat::Dicom) {
    std::printf("  series                %s (%zu slices%s%s)\n", d.series.uid.c_str(), d.series.slices,
                d.series.description.empty() ? "" : ", ", d.series.description.c_str());
    std::printf("  transfer syntax       %s\n", d.transfer_syntax.c_str());
    std::printf("  files                 %zu (skipped: %zu not DICOM, %zu without an image)\n", d.files, d.not_dicom,
                d.non_image);
    for (const auto& s : d.other_series)
      std::printf("  other series          %s (%s, %zu slices%s%s): --series %s\n", s.uid.c_str(), s.modality.c_str(),
                  s.slices, s.description.empty() ? "" : ", ", s.description.c_str(), s.uid.c_str());
  } else if (!info.warnings.empty()) {
    std::printf("  warnings              %s\n", info.warnings.c_str());
  }
  return 0;
}

}  // namespace pare::cli
