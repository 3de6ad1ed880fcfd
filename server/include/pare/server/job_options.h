// A daemon job's decimation options, named as `pare decimate`'s long options
// ("ratio", "distance-to-plane", "no-normal-criterion", ...), given as text by
// a JSON body, a query string or `pare submit`'s command line.
//
// Contract: this is the one validator of job options. A job the daemon accepts
// runs the same partition::DecimateJob the CLI would build from the same
// options, so its output bytes are the CLI's. Options that name files
// (--output, --report) or only steer the terminal (--quiet) are refused: the
// daemon names its results and keeps the report in the job's status.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "pare/core/status.h"
#include "pare/partition/pipeline.h"

namespace pare::server {

enum class OptionKind {
  Flag,     // "true"/"false" (or "1"/"0"; an empty value in a query means true)
  Number,   // a finite decimal, checked against the option's range
  Integer,  // a whole number, checked against the option's range
  Size,     // bytes with an optional K/M/G suffix, as --memory takes
};

struct JobOptionInfo {
  std::string_view name;  // without the leading "--"
  OptionKind kind;
  std::string_view help;
};

// Every option a job accepts, in `pare decimate --help` order.
std::span<const JobOptionInfo> job_options();

// Output formats a job can write, by the name used in "format" (also the
// result file's extension).
std::span<const std::string_view> output_formats();

using OptionList = std::vector<std::pair<std::string, std::string>>;

// Builds the job's decimation settings (everything but input and output) from
// (name, value) pairs. Unknown names, repeated names, and values out of range
// are an InvalidArgument whose message names the option and says what it takes.
Result<partition::DecimateJob> job_from_options(const OptionList& options);

}  // namespace pare::server
