#include "pare/pipeline/options.h"

#include <unistd.h>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "pare/core/errno_text.h"
#include "pare/extract/iso_names.h"
#include "pare/io/draco_io.h"

namespace pare::pipeline {
namespace {

constexpr double kNoLimit = std::numeric_limits<double>::infinity();

using V = OptionValue;

// note: the ranges refuse what the engine reads as "not set" (a negative
// distance), so neither a user nor a client reaches an unset state by sending
// an odd number; the default is the absent option.
constexpr std::array kOptions = {
    // note: above 1: a ratio of 1 or less asks for as many triangles as the
    // input has, or more, which vertex decimation cannot make.
    OptionInfo{"ratio", OptionType::Number, "", "none", 1, kNoLimit, true,
               "Target: input/output triangle ratio, e.g. 8.5", true,
               [](DecimateJob& j, const V& v) { j.spec.ratio = v.number; }},
    OptionInfo{"target-triangles", OptionType::Integer, "triangles", "none", 1, 1e18, false,
               "Target: output triangle count", true,
               [](DecimateJob& j, const V& v) { j.spec.target_triangles = std::uint64_t(v.integer); }},
    OptionInfo{"quality", OptionType::Integer, "", "3", 1, 5, false,
               "OVERALL QUALITY LEVEL, 1 (coarsest) to 5 (finest)", true,
               [](DecimateJob& j, const V& v) { j.spec.quality = int(v.integer); }},
    OptionInfo{"distance-to-plane", OptionType::Number, "mm", "from --quality", 0, kNoLimit, false,
               "DISTANCE TO PLANE: SIMPLE vertices farther from their average plane stay", true,
               [](DecimateJob& j, const V& v) { j.spec.distance_to_plane = v.number; }},
    OptionInfo{"distance-to-edge", OptionType::Number, "mm", "from --quality", 0, kNoLimit, false,
               "DISTANCE TO EDGE: INTERIOR_EDGE/BOUNDARY vertices farther from their edge stay", true,
               [](DecimateJob& j, const V& v) { j.spec.distance_to_edge = v.number; }},
    OptionInfo{"feature-angle", OptionType::Number, "degrees", "from --quality", 0, 180, false,
               "FEATURE EDGE ANGLE: a dihedral angle above it is a feature edge", true,
               [](DecimateJob& j, const V& v) { j.spec.feature_angle = v.number; }},
    OptionInfo{"aspect-ratio", OptionType::Number, "", "from --quality", 0, kNoLimit, true,
               "TRIANGLE ASPECT RATIO: splits worse than split length / min distance = this are refused", true,
               [](DecimateJob& j, const V& v) { j.spec.aspect_ratio = v.number; }},
    OptionInfo{"normal-variation", OptionType::Number, "degrees", "from --quality", 0, 180, false,
               "NORMAL VARIATION ANGLE: a vertex whose normal differs more from a neighbour's stays "
               "(target mode: a fill whose triangles turn past half of it costs more)",
               true,
               [](DecimateJob& j, const V& v) { j.spec.normal_variation = v.number; }},
    OptionInfo{"iterations", OptionType::Integer, "", "from --quality", 1, 100000, false,
               "NUMBER OF ITERATIONS: sweeps over all vertices", true,
               [](DecimateJob& j, const V& v) { j.spec.iterations = int(v.integer); }},
    OptionInfo{"no-normal-criterion", OptionType::Flag, "", "false", 0, 0, false,
               "Turn off the normal variation test (Schroeder's original)", true,
               [](DecimateJob& j, const V& v) { j.spec.normal_criterion = !v.flag; }},
    OptionInfo{"no-edge-flips", OptionType::Flag, "", "false", 0, 0, false,
               "Target mode: no edge swaps towards the removed vertices after each level", true,
               [](DecimateJob& j, const V& v) { j.spec.flip_edges = !v.flag; }},
    OptionInfo{"relative", OptionType::Flag, "", "false", 0, 0, false,
               "Distances are fractions of the bounding-box diagonal, not mm", true,
               [](DecimateJob& j, const V& v) { j.spec.relative = v.flag; }},
    OptionInfo{"initial-error", OptionType::Number, "mm", "0.0005 x diagonal", 0, kNoLimit, false,
               "Target mode: first threshold", true,
               [](DecimateJob& j, const V& v) { j.spec.initial_error = v.number; }},
    OptionInfo{"error-increment", OptionType::Number, "mm", "0.0005 x diagonal", 0, kNoLimit, false,
               "Target mode: threshold step", true,
               [](DecimateJob& j, const V& v) { j.spec.error_increment = v.number; }},
    OptionInfo{"max-error", OptionType::Number, "mm", "--distance-to-plane if given, else the diagonal", 0, kNoLimit,
               false, "Target mode: largest threshold", true,
               [](DecimateJob& j, const V& v) { j.spec.max_error = v.number; }},
    OptionInfo{"threads", OptionType::Integer, "", "0", 0, 1024, false, "Worker threads (0 = all cores)", true,
               [](DecimateJob& j, const V& v) { j.threads = int(v.integer); }},
    OptionInfo{"memory", OptionType::Size, "bytes", "no limit", 0, 0, false,
               "Memory budget, e.g. 1G or 512M: caps the chunk size", true,
               [](DecimateJob& j, const V& v) { j.memory_bytes = v.bytes; }},
    OptionInfo{"chunk-triangles", OptionType::Integer, "triangles", "-1", -1, 1e18, false,
               "Triangles per spatial chunk (-1 = automatic: one chunk under 1M triangles, else chunks of "
               "250k, capped by --memory, never from --threads; 0 = one chunk)",
               true, [](DecimateJob& j, const V& v) { j.chunk_triangles = v.integer; }},
    OptionInfo{"iso", OptionType::Isovalue, "", "none", -kNoLimit, kNoLimit, false,
               "Volume inputs (.nii, .nii.gz, .nrrd, .nhdr, a DICOM folder or DICOMDIR): the isovalue of the "
               "surface to decimate, in the volume's units; CT in HU also takes a name (bone, skin, soft-tissue)",
               true,
               [](DecimateJob& j, const V& v) {
                 if (v.text.empty()) {
                   j.iso = v.number;
                   j.iso_name.clear();
                 } else {
                   j.iso.reset();
                   j.iso_name = v.text;
                 }
               }},
    OptionInfo{"series", OptionType::Text, "", "the series with the most slices", 0, 0, false,
               "DICOM folder: the SeriesInstanceUID to read", false,
               [](DecimateJob& j, const V& v) { j.dicom_series = v.text; }},
    OptionInfo{"smooth", OptionType::Number, "mm", "0", 0, kNoLimit, false,
               "Volume inputs: Gaussian pre-smoothing, sigma", false,
               [](DecimateJob& j, const V& v) { j.smooth_sigma_mm = v.number; }},
    OptionInfo{"largest", OptionType::Flag, "", "false", 0, 0, false,
               "Volume inputs: keep the largest connected component only", false,
               [](DecimateJob& j, const V& v) { j.largest_component = v.flag; }},
    OptionInfo{"wave-triangles", OptionType::Integer, "triangles", "-1", -1, 1e18, false,
               "Target mode: chunks that climb the threshold schedule together, in input triangles (-1: all, "
               "or what --memory allows; the separate steps and --mpi: one chunk each)",
               false, [](DecimateJob& j, const V& v) { j.wave_triangles = v.integer; }},
    OptionInfo{"temp-dir", OptionType::Text, "", "$TMPDIR, else /tmp", 0, 0, false,
               "Where chunks are spilled under --memory; removed when done", false,
               [](DecimateJob& j, const V& v) { j.temp_dir = v.text; }},
    OptionInfo{"measure", OptionType::Flag, "", "false", 0, 0, false,
               "Measure the result against the input (Hausdorff, normals) in the report", true,
               [](DecimateJob& j, const V& v) { j.measure = v.flag; }},
    // note: --ascii wins over --big-endian in either order: big-endian only
    // ever replaces the binary default.
    OptionInfo{"ascii", OptionType::Flag, "", "false", 0, 0, false, "Write ASCII PLY/STL instead of binary", true,
               [](DecimateJob& j, const V& v) {
                 if (v.flag) j.write.encoding = io::Encoding::Ascii;
               }},
    OptionInfo{"big-endian", OptionType::Flag, "", "false", 0, 0, false, "Write binary big-endian PLY", true,
               [](DecimateJob& j, const V& v) {
                 if (v.flag && j.write.encoding != io::Encoding::Ascii)
                   j.write.encoding = io::Encoding::BinaryBigEndian;
               }},
    OptionInfo{"quantization", OptionType::Integer, "bits",
               "the fewest bits whose error, sqrt(3)/2 of a step over the longest side, stays below 0.00005 x "
               "diagonal (1/20 of the --quality 3 distance)",
               io::kMinQuantizationBits, io::kMaxQuantizationBits, false, "Draco outputs: position bits", true,
               [](DecimateJob& j, const V& v) { j.write.quantization_bits = int(v.integer); }},
    OptionInfo{"compression", OptionType::Integer, "", "7", 0, 10, false,
               "Draco outputs: 0 (fastest, keeps vertex order) to 10 (smallest); Draco speed = 10 - level", true,
               [](DecimateJob& j, const V& v) { j.write.compression_level = int(v.integer); }},
};

bool parse_flag(std::string_view v, bool& out) {
  if (v.empty() || v == "true" || v == "1")
    out = true;
  else if (v == "false" || v == "0")
    out = false;
  else
    return false;
  return true;
}

bool parse_number(std::string_view v, double& out) {
  if (v.empty() || v.size() > 64) return false;
  const std::string s(v);
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno == 0 && std::isfinite(out);
}

bool parse_integer(std::string_view v, std::int64_t& out) {
  const char* first = v.data();
  const char* last = v.data() + v.size();
  if (first != last && *first == '+') ++first;
  const auto [p, ec] = std::from_chars(first, last, out);
  return ec == std::errc() && p == last && first != last;
}

bool parse_size(std::string_view v, std::uint64_t& out) {
  std::size_t digits = 0;
  while (digits < v.size() && (std::isdigit(static_cast<unsigned char>(v[digits])) || v[digits] == '.')) ++digits;
  double n = 0;
  if (!parse_number(v.substr(0, digits), n) || n < 0) return false;
  const std::string_view suffix = v.substr(digits);
  double mult = 0;
  if (suffix.empty() || suffix == "B")
    mult = 1;
  else if (suffix == "K" || suffix == "k" || suffix == "KiB")
    mult = 1024.0;
  else if (suffix == "M" || suffix == "MiB")
    mult = 1024.0 * 1024;
  else if (suffix == "G" || suffix == "GiB")
    mult = 1024.0 * 1024 * 1024;
  else
    return false;
  const double bytes = n * mult;
  if (!(bytes < 1.8e19)) return false;  // note: beyond uint64's range
  out = std::uint64_t(bytes);
  return true;
}

std::string number_text(double x) {
  if (x >= 1e18) return "any";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", x);
  return buf;
}

bool in_range(const OptionInfo& o, double x) { return (o.above_min ? x > o.min : x >= o.min) && x <= o.max; }

// Parses `text` into `v`; false when it is not a value of `o`.
bool parse(const OptionInfo& o, std::string_view text, OptionValue& v) {
  switch (o.type) {
    case OptionType::Flag: return parse_flag(text, v.flag);
    case OptionType::Number: return parse_number(text, v.number) && in_range(o, v.number);
    case OptionType::Integer: return parse_integer(text, v.integer) && in_range(o, double(v.integer));
    case OptionType::Size: return parse_size(text, v.bytes);
    case OptionType::Text: v.text = std::string(text); return true;
    case OptionType::Isovalue:
      v.text.clear();
      if (parse_number(text, v.number) && std::isfinite(v.number)) return true;
      if (!extract::find_named_iso(text)) return false;
      v.text = std::string(text);
      return true;
  }
  return false;
}

}  // namespace

std::span<const OptionInfo> job_options() { return kOptions; }

const OptionInfo* find_option(std::string_view name) {
  for (const OptionInfo& o : kOptions)
    if (o.name == name) return &o;
  return nullptr;
}

std::string_view option_type_name(OptionType t) {
  switch (t) {
    case OptionType::Flag: return "flag";
    case OptionType::Number: return "number";
    case OptionType::Integer: return "integer";
    case OptionType::Size: return "size";
    case OptionType::Text: return "text";
    case OptionType::Isovalue: return "isovalue";
  }
  return "?";
}

std::string option_range_text(const OptionInfo& o) {
  switch (o.type) {
    case OptionType::Flag: return "true or false";
    case OptionType::Size: return "a size (e.g. 512M, 1G)";
    case OptionType::Text: return "a text";
    case OptionType::Isovalue: return "a number or a named CT value (" + extract::named_iso_list() + ")";
    case OptionType::Number:
    case OptionType::Integer: {
      const std::string what = o.type == OptionType::Number ? "a number" : "a whole number";
      if (std::isinf(o.min) && std::isinf(o.max)) return "a finite number";
      if (std::isinf(o.max) || o.max >= 1e18)
        return what + (o.above_min ? " above " : " of at least ") + number_text(o.min);
      return what + " from " + number_text(o.min) + " to " + number_text(o.max);
    }
  }
  return "";
}

std::string check_option(const OptionInfo& o, std::string_view text) {
  OptionValue v;
  return parse(o, text, v) ? std::string() : option_range_text(o);
}

Status set_option(DecimateJob& job, const OptionInfo& o, std::string_view text) {
  OptionValue v;
  if (!parse(o, text, v))
    return Status(ErrorCode::InvalidArgument,
                  "option '" + std::string(o.name) + "': '" + std::string(text) + "' is not " + option_range_text(o));
  o.apply(job, v);
  return Status::ok();
}

namespace {

Status usage(std::string m) { return Status(ErrorCode::InvalidArgument, std::move(m)); }

}  // namespace

Status check_job(const DecimateJob& job) {
  const engine::ParameterSpec& s = job.spec;
  if (s.ratio > 0 && s.target_triangles > 0) return usage("--ratio and --target-triangles are two targets; give one");
  if (!job.input.empty()) {
    const bool volume = io::is_volume_path(job.input);
    const bool iso = job.iso.has_value() || !job.iso_name.empty();
    if (volume && !iso)
      return usage(job.input + ": a volume needs --iso, the value of the surface to extract (`pare info " + job.input +
                   "` shows the values and suggests some)");
    if (!volume) {
      const char* given = iso                         ? "--iso"
                          : !job.dicom_series.empty() ? "--series"
                          : job.smooth_sigma_mm > 0   ? "--smooth"
                          : job.largest_component     ? "--largest"
                                                      : nullptr;
      if (given)
        return usage(std::string(given) + " applies to a volume input (.nii, .nii.gz, .nrrd, .nhdr, a DICOM folder); " +
                     job.input + " is a mesh");
    }
  }
  if (!job.output.empty()) {
    const io::Format f = io::format_from_path(job.output);
    if (job.write.encoding == io::Encoding::Ascii && io::is_draco(f))
      return usage("--ascii applies to PLY and STL outputs; " + job.output + " is " + std::string(io::format_name(f)));
    if (job.write.encoding == io::Encoding::BinaryBigEndian && f != io::Format::Ply)
      return usage("--big-endian applies to PLY outputs; " + job.output + " is " + std::string(io::format_name(f)));
    if (job.write.quantization_bits != 0 && f != io::Format::Unknown && !io::is_draco(f))
      return usage("--quantization applies to Draco outputs (.drc, .pdrc, .glb); " + job.output + " is " +
                   std::string(io::format_name(f)));
  }
  return Status::ok();
}

Status check_output_path(std::string_view output) {
  if (output == "-") return Status::ok();
  const std::string out(output);
  if (out.empty()) return usage("the output path is empty");
  if (io::format_from_path(out) == io::Format::Unknown)
    return usage(out + ": cannot tell the format from the extension (.ply, .stl, .obj, .drc, .pdrc, .glb)");
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(fs::path(out), ec)) return usage(out + ": is a directory, not a file name");
  const fs::path parent = fs::path(out).parent_path();
  const fs::path dir = parent.empty() ? fs::path(".") : parent;
  if (!fs::exists(dir, ec)) return usage(out + ": the directory '" + dir.string() + "' does not exist");
  if (!fs::is_directory(dir, ec)) return usage(out + ": '" + dir.string() + "' is not a directory");
  // note: the output goes to a temporary beside it, then a rename, so the
  // directory, not the file, must be writable.
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    return usage(out + ": cannot create files in '" + dir.string() + "': " + errno_text(errno));
  return Status::ok();
}

std::string options_to_json() {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (const OptionInfo& o : kOptions) {
    nlohmann::ordered_json j;
    j["name"] = o.name;
    j["type"] = option_type_name(o.type);
    j["unit"] = o.unit;
    j["default"] = o.default_text;
    if (o.type == OptionType::Number || o.type == OptionType::Integer) {
      if (std::isfinite(o.min)) j["min"] = o.min;
      if (std::isfinite(o.max) && o.max < 1e18) j["max"] = o.max;
      j["above_min"] = o.above_min;
    }
    j["range"] = option_range_text(o);
    j["help"] = o.help;
    j["daemon"] = o.daemon;
    a.push_back(std::move(j));
  }
  return a.dump(2);
}

}  // namespace pare::pipeline
