// Fuzz target: the daemon's request parser (server/job_options.h), which
// every POST /jobs body goes through before anything touches the disk. The
// input is the body as sent; the first byte also picks an upload query
// (the body split into name=value lines) now and then, for parse_upload_request.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_common.h"
#include "pare/server/job_options.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pare;
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  Result<server::JobRequest> r = server::parse_job_request(body);
  if (!r && r.status().message().empty()) fuzz::broken("a refused body has no message");
  if (r && !r->format.empty() && !server::is_output_format(r->format)) fuzz::broken("accepted an unknown format");
  if (size > 0 && data[0] == '?') {
    server::OptionList params;
    std::size_t pos = 1;
    while (pos <= body.size() && params.size() < 64) {
      std::size_t end = body.find('&', pos);
      if (end == std::string_view::npos) end = body.size();
      const std::string_view kv = body.substr(pos, end - pos);
      const std::size_t eq = kv.find('=');
      params.emplace_back(std::string(kv.substr(0, eq)),
                          eq == std::string_view::npos ? "" : std::string(kv.substr(eq + 1)));
      pos = end + 1;
    }
    Result<server::JobRequest> u = server::parse_upload_request(params);
    if (!u && u.status().message().empty()) fuzz::broken("a refused upload query has no message");
    if (u && !server::is_output_format(u->format)) fuzz::broken("an upload without a valid output format");
  }
  return 0;
}
