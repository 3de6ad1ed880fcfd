#include "pare/server/job_options.h"

#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <vector>

namespace pare::server {
namespace {

// The ranges are the CLI's checks (CLI::PositiveNumber, CLI::Range), tightened
// where the CLI lets a negative through to mean "not set": a client cannot
// reach an unset state by sending an odd number.
constexpr std::array kOptions = {
    JobOptionInfo{"ratio", OptionKind::Number, "Target: input/output triangle ratio, e.g. 8.5 (> 0)"},
    JobOptionInfo{"target-triangles", OptionKind::Integer, "Target: output triangle count (> 0)"},
    JobOptionInfo{"quality", OptionKind::Integer, "OVERALL QUALITY LEVEL, 1 (coarsest) to 5 (finest); default 3"},
    JobOptionInfo{"distance-to-plane", OptionKind::Number, "DISTANCE TO PLANE in mm (>= 0)"},
    JobOptionInfo{"distance-to-edge", OptionKind::Number, "DISTANCE TO EDGE in mm (>= 0)"},
    JobOptionInfo{"feature-angle", OptionKind::Number, "FEATURE EDGE ANGLE in degrees (0 to 180)"},
    JobOptionInfo{"aspect-ratio", OptionKind::Number, "TRIANGLE ASPECT RATIO (> 0)"},
    JobOptionInfo{"normal-variation", OptionKind::Number, "NORMAL VARIATION ANGLE in degrees (0 to 180)"},
    JobOptionInfo{"iterations", OptionKind::Integer, "NUMBER OF ITERATIONS: sweeps over all vertices (1 to 100000)"},
    JobOptionInfo{"no-normal-criterion", OptionKind::Flag, "Turn off the normal variation test"},
    JobOptionInfo{"relative", OptionKind::Flag, "Distances are fractions of the bounding-box diagonal"},
    JobOptionInfo{"initial-error", OptionKind::Number, "Target mode: first threshold in mm (>= 0)"},
    JobOptionInfo{"error-increment", OptionKind::Number, "Target mode: threshold step in mm (>= 0)"},
    JobOptionInfo{"max-error", OptionKind::Number, "Target mode: largest threshold in mm (>= 0)"},
    JobOptionInfo{"threads", OptionKind::Integer, "Worker threads for this job (0 = all cores, up to 1024)"},
    JobOptionInfo{"memory", OptionKind::Size, "Memory budget, e.g. 1G or 512M: caps the chunk size"},
    JobOptionInfo{"chunk-triangles", OptionKind::Integer,
                  "Triangles per spatial chunk (0 = one chunk, -1 = automatic)"},
    JobOptionInfo{"measure", OptionKind::Flag, "Measure the result against the input in the report"},
    JobOptionInfo{"ascii", OptionKind::Flag, "Write ASCII PLY/STL instead of binary"},
    JobOptionInfo{"big-endian", OptionKind::Flag, "Write binary big-endian PLY"},
};

// Candidates in the order they are listed; only those io knows how to write
// (by extension) are offered, so the list follows io without an edit here.
constexpr std::array<std::string_view, 6> kCandidateFormats = {"ply", "stl", "obj", "drc", "pdrc", "glb"};

Status bad(std::string_view name, std::string_view value, std::string_view wants) {
  return Status(ErrorCode::InvalidArgument,
                "option '" + std::string(name) + "': '" + std::string(value) + "' is not " + std::string(wants));
}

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

bool parse_integer(std::string_view v, long long& out) {
  const char* first = v.data();
  const char* last = v.data() + v.size();
  if (first != last && *first == '+') ++first;
  const auto [p, ec] = std::from_chars(first, last, out);
  return ec == std::errc() && p == last && first != last;
}

// The CLI's --memory syntax: a number with an optional B, K/k/KiB, M/MiB, G/GiB.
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
  if (!(bytes < 1.8e19)) return false;
  out = std::uint64_t(bytes);
  return true;
}

std::string option_names() {
  std::string s;
  for (const JobOptionInfo& o : kOptions) s.append(s.empty() ? "" : ", ").append(o.name);
  return s;
}

}  // namespace

std::span<const JobOptionInfo> job_options() { return kOptions; }
std::span<const std::string_view> output_formats() {
  static const std::vector<std::string_view> formats = [] {
    std::vector<std::string_view> v;
    for (std::string_view f : kCandidateFormats)
      if (io::format_from_path("result." + std::string(f)) != io::Format::Unknown) v.push_back(f);
    return v;
  }();
  return formats;
}

Result<pipeline::DecimateJob> job_from_options(const OptionList& options) {
  pipeline::DecimateJob job;
  engine::ParameterSpec& s = job.spec;
  bool ascii = false, big_endian = false;
  std::set<std::string, std::less<>> seen;
  for (const auto& [name, value] : options) {
    if (!seen.insert(name).second) return Status(ErrorCode::InvalidArgument, "option '" + name + "' is given twice");
    if (name == "output" || name == "o")
      return Status(ErrorCode::InvalidArgument,
                    "option 'output': the daemon names results; fetch them from /jobs/ID/result");
    if (name == "report")
      return Status(ErrorCode::InvalidArgument,
                    "option 'report': the report is part of the job's status (GET /jobs/ID)");
    if (name == "quiet" || name == "q")
      return Status(ErrorCode::InvalidArgument, "option 'quiet' has no meaning for a job");
    const JobOptionInfo* info = nullptr;
    for (const JobOptionInfo& o : kOptions)
      if (o.name == name) info = &o;
    if (!info)
      return Status(ErrorCode::InvalidArgument,
                    "unknown option '" + name + "' (options are pare decimate's long options: " + option_names() + ")");

    double num = 0;
    long long whole = 0;
    bool flag = false;
    switch (info->kind) {
      case OptionKind::Flag:
        if (!parse_flag(value, flag)) return bad(name, value, "true or false");
        break;
      case OptionKind::Number:
        if (!parse_number(value, num)) return bad(name, value, "a finite number");
        break;
      case OptionKind::Integer:
        if (!parse_integer(value, whole)) return bad(name, value, "a whole number");
        break;
      case OptionKind::Size: break;
    }

    if (name == "ratio") {
      if (!(num > 0)) return bad(name, value, "a number above 0");
      s.ratio = num;
    } else if (name == "target-triangles") {
      if (whole <= 0) return bad(name, value, "a count above 0");
      s.target_triangles = std::uint64_t(whole);
    } else if (name == "quality") {
      if (whole < 1 || whole > 5) return bad(name, value, "a level from 1 to 5");
      s.quality = int(whole);
    } else if (name == "distance-to-plane" || name == "distance-to-edge" || name == "initial-error" ||
               name == "error-increment" || name == "max-error") {
      if (num < 0) return bad(name, value, "a distance of 0 or more");
      double& slot = name == "distance-to-plane"  ? s.distance_to_plane
                     : name == "distance-to-edge" ? s.distance_to_edge
                     : name == "initial-error"    ? s.initial_error
                     : name == "error-increment"  ? s.error_increment
                                                  : s.max_error;
      slot = num;
    } else if (name == "feature-angle" || name == "normal-variation") {
      if (num < 0 || num > 180) return bad(name, value, "an angle from 0 to 180 degrees");
      (name == "feature-angle" ? s.feature_angle : s.normal_variation) = num;
    } else if (name == "aspect-ratio") {
      if (!(num > 0)) return bad(name, value, "a number above 0");
      s.aspect_ratio = num;
    } else if (name == "iterations") {
      if (whole < 1 || whole > 100000) return bad(name, value, "a count from 1 to 100000");
      s.iterations = int(whole);
    } else if (name == "no-normal-criterion") {
      s.normal_criterion = !flag;
    } else if (name == "relative") {
      s.relative = flag;
    } else if (name == "threads") {
      if (whole < 0 || whole > 1024) return bad(name, value, "a thread count from 0 to 1024");
      job.threads = int(whole);
    } else if (name == "memory") {
      if (!parse_size(value, job.memory_bytes)) return bad(name, value, "a size (e.g. 512M, 1G)");
    } else if (name == "chunk-triangles") {
      if (whole < -1) return bad(name, value, "a count of -1 (automatic), 0 (one chunk) or more");
      job.chunk_triangles = whole;
    } else if (name == "measure") {
      job.measure = flag;
    } else if (name == "ascii") {
      ascii = flag;
    } else if (name == "big-endian") {
      big_endian = flag;
    }
  }
  // The CLI's precedence: --ascii wins over --big-endian.
  if (ascii)
    job.write.encoding = io::Encoding::Ascii;
  else if (big_endian)
    job.write.encoding = io::Encoding::BinaryBigEndian;
  return job;
}

bool is_output_format(std::string_view f) {
  for (std::string_view k : output_formats())
    if (k == f) return true;
  return false;
}

std::string output_formats_text() {
  std::string s;
  for (std::string_view f : output_formats()) s.append(s.empty() ? "" : ", ").append(f);
  return s;
}

namespace {

Status bad(std::string m) { return Status(ErrorCode::InvalidArgument, std::move(m)); }

// JSON option values as the text job_from_options reads: numbers as written,
// booleans as true/false, strings as they are.
bool option_text(const nlohmann::json& v, std::string& out) {
  if (v.is_string())
    out = v.get<std::string>();
  else if (v.is_boolean())
    out = v.get<bool>() ? "true" : "false";
  else if (v.is_number())
    out = v.dump();
  else
    return false;
  return true;
}

Status check_format(const std::string& format, std::string_view what) {
  if (format.empty() || is_output_format(format)) return Status::ok();
  std::string m(what);
  m.append(" '").append(format).append("' is not one this daemon writes (").append(output_formats_text()).append(")");
  return bad(std::move(m));
}

}  // namespace

Result<JobRequest> parse_job_request(std::string_view body) {
  using nlohmann::json;
  json doc;
  try {
    doc = json::parse(body);
  } catch (const json::parse_error& e) {
    return bad("malformed JSON at byte " + std::to_string(e.byte) + ": " + e.what());
  } catch (const json::exception& e) {
    // e.g. a number beyond double's range, which is out_of_range, not a parse error
    return bad(std::string("unreadable JSON: ") + e.what());
  }
  if (!doc.is_object()) return bad("the body must be a JSON object");
  for (const auto& [key, value] : doc.items())
    if (key != "input" && key != "format" && key != "options")
      return bad("unknown field '" + key + "' (fields: input, format, options)");
  JobRequest r;
  const auto input = doc.find("input");
  if (input == doc.end() || !input->is_string())
    return bad("'input' must be the absolute path of a mesh file, as a string");
  r.input = input->get<std::string>();
  if (const auto o = doc.find("options"); o != doc.end()) {
    if (!o->is_object()) return bad("'options' must be an object");
    for (const auto& [key, value] : o->items()) {
      std::string text;
      if (!option_text(value, text)) return bad("option '" + key + "': must be a number, a boolean or a string");
      r.options.emplace_back(key, std::move(text));
    }
  }
  Result<pipeline::DecimateJob> job = job_from_options(r.options);
  if (!job) return job.status();
  r.job = std::move(job).value();
  if (const auto f = doc.find("format"); f != doc.end()) {
    if (!f->is_string()) return bad("'format' must be a string");
    r.format = f->get<std::string>();
    if (r.format.empty()) return bad("'format' is empty (" + output_formats_text() + ")");
    PARE_RETURN_IF_ERROR(check_format(r.format, "format"));
  }
  return r;
}

Result<JobRequest> parse_upload_request(const OptionList& params) {
  JobRequest r;
  for (const auto& [key, value] : params) {
    if (key == "format")
      r.format = value;
    else if (key == "input_format")
      r.input_format = value;
    else
      r.options.emplace_back(key, value);
  }
  if (!r.input_format.empty() && !is_output_format(r.input_format))
    return bad("input_format '" + r.input_format + "' is not one of " + output_formats_text());
  if (r.format.empty()) r.format = r.input_format.empty() ? "ply" : r.input_format;
  PARE_RETURN_IF_ERROR(check_format(r.format, "format"));
  Result<pipeline::DecimateJob> job = job_from_options(r.options);
  if (!job) return job.status();
  r.job = std::move(job).value();
  return r;
}

}  // namespace pare::server
