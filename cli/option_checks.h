// CLI11 checks that say what an option takes in the words of the job's option
// table (pare/pipeline/options.h): "--threads: '-1' is not a whole number
// from 0 to 1024", where CLI11's own ranges print a 300-digit bound. For
// the .cpp files that already include CLI11.
#pragma once

namespace CLI {
class Validator;
}

namespace pare::pipeline {
struct OptionInfo;
}

namespace pare::cli {

// Refuses what the table's entry refuses. `o` must outlive the app.
CLI::Validator table_check(const pipeline::OptionInfo& o);
// The same for an option outside the job's table (its own name is the flag CLI11 prints).
CLI::Validator number_check(double min, double max, bool whole);
// The entry of the job's table named `name` (which must exist).
const pipeline::OptionInfo& job_option(const char* name);

}  // namespace pare::cli
