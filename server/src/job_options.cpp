#include "pare/server/job_options.h"

#include <array>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <set>
#include <vector>

#include "pare/pipeline/options.h"

namespace pare::server {
namespace {

// Candidates in the order they are listed; only those io knows how to write
// (by extension) are offered, so the list follows io without an edit here.
constexpr std::array<std::string_view, 6> kCandidateFormats = {"ply", "stl", "obj", "drc", "pdrc", "glb"};

std::string option_names() {
  std::string s;
  for (const pipeline::OptionInfo& o : pipeline::job_options())
    if (o.daemon) s.append(s.empty() ? "" : ", ").append(o.name);
  return s;
}

}  // namespace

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
    const pipeline::OptionInfo* info = pipeline::find_option(name);
    if (!info || !info->daemon)
      return Status(ErrorCode::InvalidArgument,
                    "unknown option '" + name + "' (options are pare decimate's long options: " + option_names() + ")");
    PARE_RETURN_IF_ERROR(pipeline::set_option(job, *info, value));
  }
  PARE_RETURN_IF_ERROR(pipeline::check_job(job));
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

// Bounds on a body, checked before the JSON parser sees it, so that every
// refusal is a message of ours (never the parser's exception text, which
// quotes the offending bytes) and no value is deeper or longer than a job needs.
constexpr int kMaxJsonDepth = 16;
constexpr std::size_t kMaxJsonString = 4096;  // PATH_MAX: the longest a path can be
constexpr std::size_t kMaxJsonNumber = 64;

// Length of the UTF-8 sequence at s[i], or 0 if it is not one (overlong
// forms, surrogates and code points past U+10FFFF included).
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  std::size_t n = 0;
  unsigned min = 0;
  if (c >= 0xC2 && c <= 0xDF)
    n = 2, min = 0x80;
  else if (c >= 0xE0 && c <= 0xEF)
    n = 3, min = 0x800;
  else if (c >= 0xF0 && c <= 0xF4)
    n = 4, min = 0x10000;
  else
    return 0;
  if (i + n > s.size()) return 0;
  unsigned cp = c & (0xFF >> (n + 1));
  for (std::size_t k = 1; k < n; ++k) {
    if ((b(i + k) & 0xC0) != 0x80) return 0;
    cp = cp << 6 | (b(i + k) & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

Status check_body_bounds(std::string_view body) {
  int depth = 0;
  for (std::size_t i = 0; i < body.size();) {
    const char c = body[i];
    const std::string at = " at byte " + std::to_string(i);
    if (const std::size_t n = utf8_length(body, i); n == 0)
      return bad("the body is not UTF-8" + at);
    else if (n > 1)
      return bad("a character outside a string" + at);  // JSON's structure is ASCII
    if (c == '"') {
      std::size_t j = i + 1;
      while (j < body.size() && body[j] != '"') {
        const std::size_t n = utf8_length(body, j);
        if (n == 0) return bad("the body is not UTF-8 at byte " + std::to_string(j));
        j += body[j] == '\\' && j + 1 < body.size() ? 2 : n;
      }
      if (j - i - 1 > kMaxJsonString)
        return bad("a string of " + std::to_string(j - i - 1) + " bytes" + at + " (at most " +
                   std::to_string(kMaxJsonString) + ")");
      i = j + 1;
      continue;
    }
    if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        return bad("JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels" + at);
    } else if (c == ']' || c == '}') {
      --depth;
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      std::size_t j = i;
      while (j < body.size() && std::string_view("0123456789+-.eE").find(body[j]) != std::string_view::npos) ++j;
      const std::string number(body.substr(i, j - i));
      if (number.size() > kMaxJsonNumber)
        return bad("a number of " + std::to_string(number.size()) + " characters" + at + " (at most " +
                   std::to_string(kMaxJsonNumber) + ")");
      if (!std::isfinite(std::strtod(number.c_str(), nullptr)))
        return bad("the number " + number + at + " is beyond the range of a double");
      i = j;
      continue;
    }
    ++i;
  }
  return Status::ok();
}

}  // namespace

Result<JobRequest> parse_job_request(std::string_view body) {
  using nlohmann::json;
  PARE_RETURN_IF_ERROR(check_body_bounds(body));
  json doc;
  try {
    doc = json::parse(body);
  } catch (const json::parse_error& e) {
    return bad("malformed JSON at byte " + std::to_string(e.byte) + " of " + std::to_string(body.size()));
  } catch (const json::exception&) {
    return bad("unreadable JSON");  // the bounds above leave none known, but the parser is not ours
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
  // note: a volume that is one file (NIfTI, NRRD with its data inside) may be
  // uploaded too; a DICOM series is a folder and goes by path.
  const bool volume = r.input_format == "nii" || r.input_format == "nii.gz" || r.input_format == "nrrd";
  if (!r.input_format.empty() && !volume && !is_output_format(r.input_format))
    return bad("input_format '" + r.input_format + "' is not one of " + output_formats_text() + ", nii, nii.gz, nrrd");
  if (r.format.empty()) r.format = r.input_format.empty() || volume ? "ply" : r.input_format;
  PARE_RETURN_IF_ERROR(check_format(r.format, "format"));
  Result<pipeline::DecimateJob> job = job_from_options(r.options);
  if (!job) return job.status();
  r.job = std::move(job).value();
  return r;
}

}  // namespace pare::server
