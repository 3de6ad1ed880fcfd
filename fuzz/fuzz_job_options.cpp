// Fuzz target: the daemon's job-option validator (server/job_options.h), the
// one function every submission's options go through, and parse_duration
// (--keep / --max-age). Input: lines of "name=value"; the first line is also
// given to parse_duration. The JSON body around them is fuzz_job_request's.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_common.h"
#include "pare/server/daemon.h"
#include "pare/server/job_options.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pare;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  server::OptionList options;
  std::size_t pos = 0;
  while (pos <= text.size() && options.size() < 64) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos)
      options.emplace_back(std::string(line), "");
    else
      options.emplace_back(std::string(line.substr(0, eq)), std::string(line.substr(eq + 1)));
    pos = end + 1;
  }
  if (!options.empty()) {
    Result<double> d = server::parse_duration(options.front().first);
    if (d && (!(d.value() >= 0) || std::isnan(d.value())))
      fuzz::broken("parse_duration gave a negative or NaN duration");
  }
  Result<pipeline::DecimateJob> job = server::job_from_options(options);
  if (!job && job.status().message().empty()) fuzz::broken("a refused option list has no message");
  return 0;
}
