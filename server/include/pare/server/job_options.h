// A daemon job's decimation options, named as `pare decimate`'s long options
// ("ratio", "distance-to-plane", "no-normal-criterion", ...), given as text by
// a JSON body, a query string or `pare submit`'s command line.
//
// Contract: the options are the job's one table (pare/pipeline/options.h),
// those marked `daemon`, checked by the same code as the CLI's. A job the
// daemon accepts runs the same pipeline::DecimateJob the CLI would build from
// the same options, so its output bytes are the CLI's. Options that name files
// (--output, --report) or only steer the terminal (--quiet) are refused: the
// daemon names its results and keeps the report in the job's status.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "pare/core/status.h"
#include "pare/pipeline/job.h"

namespace pare::server {

// Output formats a job can write, by the name used in "format" (also the
// result file's extension).
std::span<const std::string_view> output_formats();

using OptionList = std::vector<std::pair<std::string, std::string>>;

// Builds the job's decimation settings (everything but input and output) from
// (name, value) pairs. Unknown names, repeated names, and values out of range
// are an InvalidArgument whose message names the option and says what it takes.
Result<pipeline::DecimateJob> job_from_options(const OptionList& options);

bool is_output_format(std::string_view format);
std::string output_formats_text();  // "ply, stl, ..." for messages

// A submission as the daemon receives it, parsed and validated but with its
// input not yet looked at on disk.
struct JobRequest {
  std::string input;          // JSON: the path as sent; an upload: empty
  std::string format;         // the output format; empty when not given
  std::string input_format;   // an upload's declared input format, or empty
  OptionList options;         // as sent, for the job's record
  pipeline::DecimateJob job;  // what the options mean
};

// A POST /jobs JSON body: {"input": PATH, "format": F, "options": {...}}.
// Anything else (not JSON, not an object, unknown fields, wrong types, bad
// options) is an InvalidArgument whose message the client is shown.
Result<JobRequest> parse_job_request(std::string_view body);

// A POST /jobs/upload query: format, input_format, and the options; the
// output format defaults to the input's, then to ply.
Result<JobRequest> parse_upload_request(const OptionList& params);

}  // namespace pare::server
