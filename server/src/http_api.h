// The HTTP/JSON routes of the daemon (docs/api.md), over a JobManager.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <httplib.h>

#include "job_manager.h"

namespace pare::server::detail {

struct ApiConfig {
  std::string token;
  std::uint64_t max_json_bytes = 64u << 10;
  std::uint64_t max_upload_bytes = 4ull << 30;
  std::vector<std::string> allowed_dirs;  // realpaths jobs may read under; empty = any (input_check.h)
  int port = 0;  // set once bound, before listening: it names the page's cookie
};

// Installs authentication, size limits, JSON errors and every route on `server`.
// `jobs` and the config must outlive the server's listening.
void install_routes(httplib::Server& server, JobManager& jobs, const ApiConfig& config);

}  // namespace pare::server::detail
