#include "option_checks.h"

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <limits>

#include "pare/pipeline/options.h"

namespace pare::cli {
namespace {

CLI::Validator check_by(pipeline::OptionInfo o) {
  return CLI::Validator(
      [o](std::string& v) {
        const std::string wants = pipeline::check_option(o, v);
        return wants.empty() ? wants : "'" + v + "' is not " + wants;
      },
      "");
}

}  // namespace

CLI::Validator table_check(const pipeline::OptionInfo& o) { return check_by(o); }

CLI::Validator number_check(double min, double max, bool whole) {
  pipeline::OptionInfo o{};
  o.type = whole ? pipeline::OptionType::Integer : pipeline::OptionType::Number;
  o.min = min;
  o.max = max;
  return check_by(o);
}

const pipeline::OptionInfo& job_option(const char* name) {
  const pipeline::OptionInfo* o = pipeline::find_option(name);
  if (!o) std::abort();  // note: a programming error, caught by any test that starts pare
  return *o;
}

}  // namespace pare::cli
