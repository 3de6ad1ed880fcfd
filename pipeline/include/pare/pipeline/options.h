// The job's options, one table: name, type, unit, default, range, help, and
// whether the daemon accepts it. `pare decimate` and `pare partition` build
// their command line from it, the daemon validates job options with it (and
// serves it as GET /options), and the report and the chunk directory's
// manifest name the resolved parameters after it. A test
// (OptionTable.CliDaemonAndDocsFollowTheTable) fails when `pare decimate
// --help`, the daemon or docs/api.md drift from it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "pare/core/status.h"
#include "pare/pipeline/job.h"

namespace pare::pipeline {

enum class OptionType {
  Flag,     // "true"/"false" (or "1"/"0"; an empty value means true)
  Number,   // a finite decimal within [min, max]
  Integer,  // a whole number within [min, max]
  Size,     // bytes with an optional B, K/k/KiB, M/MiB, G/GiB suffix
  Text,     // any string (a path)
  Isovalue, // a finite number, or a named CT value (pare/extract/iso_names.h) into `text`
};

struct OptionValue {
  bool flag = false;
  double number = 0;
  std::int64_t integer = 0;
  std::uint64_t bytes = 0;
  std::string text;
};

struct OptionInfo {
  std::string_view name;  // the long option, without "--"
  OptionType type;
  std::string_view unit;          // "mm", "degrees", "triangles", "bytes", or "" (none)
  std::string_view default_text;  // what --help and GET /options say the default is
  double min = 0, max = 0;        // Number and Integer: the accepted range
  bool above_min = false;         // min itself is refused (a ratio above 0)
  std::string_view help;
  bool daemon = false;  // a daemon job accepts it (others name files or this machine's paths)
  // Writes a checked value into the job.
  void (*apply)(DecimateJob& job, const OptionValue& v) = nullptr;
};

// Every option of `pare decimate`'s job, in --help order.
std::span<const OptionInfo> job_options();
const OptionInfo* find_option(std::string_view name);

// "" when `text` is a valid value of `o`, else what it takes ("a number
// above 0"), for the CLI's and the daemon's messages.
std::string check_option(const OptionInfo& o, std::string_view text);
// Checks and applies one option; InvalidArgument naming the option otherwise.
Status set_option(DecimateJob& job, const OptionInfo& o, std::string_view text);
// "a number above 0", "a level from 1 to 5", ...: what the option takes.
std::string option_range_text(const OptionInfo& o);
std::string_view option_type_name(OptionType t);  // "flag", "number", ...

// Before any work starts, what the options alone tell (the CLI exits 2 on
// it, the daemon answers 400): at most one target (--ratio or
// --target-triangles); --iso required for a volume input and the volume
// options (--iso, --series, --smooth, --largest) refused for a mesh input;
// --ascii and --big-endian only where the output's format has them,
// --quantization only for a Draco output. The input and output are looked at
// by name only (empty: not known yet, as for a daemon job before its
// format). InvalidArgument naming the options.
Status check_job(const DecimateJob& job);

// The output path before any work: "-" (standard output), or a name whose
// extension is a format pare writes, in an existing directory this process
// may create files in. InvalidArgument naming the path and what is wrong.
Status check_output_path(std::string_view output);

// The table as JSON (an array of objects), for GET /options.
std::string options_to_json();

}  // namespace pare::pipeline
