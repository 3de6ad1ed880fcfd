#include "volume_info.h"

#include <spdlog/spdlog.h>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pare/extract/iso_names.h"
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

// The values (raw x slope + intercept) in 256 equal bins from the lowest to
// the highest: the histogram `pare info` shows and Otsu's thresholds.
struct Values {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  std::array<std::uint64_t, 256> bins{};
  double width() const { return hi > lo ? (hi - lo) / 256.0 : 1.0; }
  // The value between bin b and bin b + 1.
  double edge(std::size_t b) const { return lo + double(b + 1) * width(); }
};

Values summarize(const Volume& v) {
  Values s;
  const std::uint64_t n = v.voxel_count();
  for (std::uint64_t i = 0; i < n; ++i) {
    const double x = v.raw(i) * v.slope + v.intercept;
    if (std::isfinite(x)) s.lo = std::min(s.lo, x), s.hi = std::max(s.hi, x);
  }
  if (!(s.lo <= s.hi)) return s;
  for (std::uint64_t i = 0; i < n; ++i) {
    const double x = v.raw(i) * v.slope + v.intercept;
    if (!std::isfinite(x)) continue;
    const auto b = std::size_t(std::min(255.0, std::floor((x - s.lo) / s.width())));
    ++s.bins[b];
  }
  return s;
}

// Otsu's threshold over bins [from, 256): the bin after which splitting the
// voxels in two makes the between-class variance largest; 256 when there is
// nothing to split.
std::size_t otsu(const Values& s, std::size_t from) {
  double total = 0, sum = 0;
  for (std::size_t b = from; b < 256; ++b) total += double(s.bins[b]), sum += double(b) * double(s.bins[b]);
  double w0 = 0, sum0 = 0, best = -1;
  std::size_t at = 256;
  for (std::size_t b = from; b + 1 < 256; ++b) {
    w0 += double(s.bins[b]);
    sum0 += double(b) * double(s.bins[b]);
    const double w1 = total - w0;
    if (w0 == 0 || w1 == 0) continue;
    const double d = sum0 / w0 - (sum - sum0) / w1;
    const double between = w0 * w1 * d * d;
    if (between > best) best = between, at = b;
  }
  return at;
}

struct Suggestion {
  std::string name;
  double value;
  std::string meaning;
};

// Isovalues to start from: Otsu between the background and the rest (the
// outer surface: skin), then Otsu within the rest (brighter tissue: bone in
// CT); for CT in HU the named values, and for HU-like values without units
// (a CT saved as NIfTI) the same numbers.
std::vector<Suggestion> suggest_isovalues(const Volume& v, const Values& s) {
  std::vector<Suggestion> out;
  if (!(s.lo < s.hi)) return out;
  const std::size_t t1 = otsu(s, 0);
  if (t1 < 256) {
    out.push_back({"otsu", s.edge(t1), "Otsu: background against the rest, the outer surface (skin)"});
    const std::size_t t2 = otsu(s, t1 + 1);
    if (t2 < 256)
      out.push_back({"otsu-bright", s.edge(t2),
                     "Otsu within the rest: the brighter tissue (bone in CT, white matter in a T1 MRI)"});
  }
  const bool hu_like = !v.hounsfield && s.lo <= -900 && s.hi >= 1000;
  if (v.hounsfield || hu_like)
    for (const extract::NamedIso& n : extract::named_isovalues())
      out.push_back({std::string(n.name), n.hu,
                     std::string(n.meaning) + (v.hounsfield ? " (--iso " + std::string(n.name) + ")"
                                                            : " (the values look like HU; give the number)")});
  return out;
}

// Which way each voxel axis (i, j, k) runs in the world: "RAS" when i runs
// to the right, j to anterior, k to superior (the affine's dominant axis).
std::string orientation(const Volume& v) {
  std::string code;
  for (int c = 0; c < 3; ++c) {
    int axis = 0;
    double best = 0;
    for (int r = 0; r < 3; ++r) {
      const double x = v.affine[4 * std::size_t(r) + std::size_t(c)];
      if (std::abs(x) > std::abs(best)) best = x, axis = r;
    }
    code += best >= 0 ? "RAS"[axis] : "LPI"[axis];
  }
  return code;
}

// 16 bins of 16 fine ones each, for display.
std::array<std::uint64_t, 16> coarse(const Values& s) {
  std::array<std::uint64_t, 16> c{};
  for (std::size_t b = 0; b < 256; ++b) c[b / 16] += s.bins[b];
  return c;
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
  const Values values = summarize(v);
  const double lo = values.lo, hi = values.hi;
  const std::vector<Suggestion> isos = suggest_isovalues(v, values);
  const std::array<std::uint64_t, 16> hist = coarse(values);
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
    j["orientation"] = orientation(v);
    j["histogram"] = {{"min", lo}, {"max", hi}, {"counts", hist}};
    nlohmann::ordered_json sj = nlohmann::ordered_json::array();
    for (const Suggestion& x : isos) sj.push_back({{"name", x.name}, {"value", x.value}, {"meaning", x.meaning}});
    j["suggested_iso"] = sj;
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
                v.affine[4 * std::size_t(r)], v.affine[4 * std::size_t(r) + 1], v.affine[4 * std::size_t(r) + 2],
                v.affine[4 * std::size_t(r) + 3]);
  std::printf("  orientation           %s (the way voxel axes i, j, k run)\n", orientation(v).c_str());
  std::uint64_t most = 1;
  for (std::uint64_t c : hist) most = std::max(most, c);
  std::printf("  histogram             voxels per value range (bar: log scale)\n");
  for (std::size_t b = 0; b < hist.size() && lo < hi; ++b) {
    const double from = lo + double(16 * b) * values.width(), to = lo + double(16 * (b + 1)) * values.width();
    const int bar = hist[b] ? 1 + int(39.0 * std::log1p(double(hist[b])) / std::log1p(double(most))) : 0;
    std::printf("    %10.4g .. %-10.4g %11llu  %s\n", from, to, (unsigned long long)hist[b],
                std::string(std::size_t(bar), '#').c_str());
  }
  for (const Suggestion& x : isos)
    std::printf("  suggested --iso       %-8.5g %s: %s\n", x.value, x.name.c_str(), x.meaning.c_str());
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
