// `pare serve`: a per-user daemon that runs decimation jobs submitted over
// HTTP/JSON on the loopback interface. The API is in docs/api.md.
//
// Contract:
// - Listens on 127.0.0.1 only. Every request carries the token that serve()
//   writes, with the URL, the page's URL (http://127.0.0.1:PORT/?token=...)
//   and its pid, to SPOOL/daemon.json (mode 0600, written atomically, removed
//   on a clean exit); the access rules are in src/access.h.
// - Jobs are durable: each lives in SPOOL/jobs/ID/ (job.json, an uploaded
//   input, result.EXT), and every state change is written atomically before
//   it is answered. A daemon started on a spool runs the queued jobs it finds,
//   runs again the ones that were running when a daemon died (a job that has
//   been interrupted kMaxAttempts times is marked failed instead: it may be
//   what killed the daemon), and keeps every finished one until it expires.
// - SIGTERM or SIGINT: stop accepting connections, cancel the running jobs at
//   their next chunk and put them back in the queue as not attempted, persist
//   every state, remove daemon.json, and return ok. The next start runs them.
// - One SPOOL serves one daemon at a time (an flock on SPOOL/daemon.lock).
// - Logs go to stderr and to SPOOL/daemon.log (rotating, 3 x 5 MiB).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/status.h"

namespace pare::server {

inline constexpr int kMaxAttempts = 3;

struct ServeOptions {
  std::string spool;                              // created (mode 0700) if missing
  int port = 0;                                   // 0 = any free port; the chosen one is in daemon.json
  int jobs = 1;                                   // jobs run at once (each uses its own --threads, default all cores)
  int queue = 64;                                 // jobs waiting beyond the running ones; one more is a 503
  double keep_results_seconds = 7 * 24 * 3600.0;  // finished jobs are deleted this long after; 0 = forever
  std::uint64_t max_upload_bytes = 4ull << 30;    // a mesh sent as the request body
  std::uint64_t max_json_bytes = 64u << 10;       // a JSON request body
  int http_threads = 16;                          // uploads and result streams served at once
  // Directories jobs may read inputs under (realpath, subdirectories included);
  // empty = any the user can read. Uploads are always allowed.
  std::vector<std::string> allow;
  int status_threads = 4;                // requests without a body (health, status, list, cancel): never behind uploads
  int header_timeout_ms = 3000;          // a request's head must arrive within this (its body has 30 s per silence)
  int max_connections_per_client = 256;  // one more drops that client's oldest connection still sending its head
  // The page's files (index.html, app.js, lib/three/...); "" = $PARE_WEB_DIR,
  // else beside the binary (../share/pare/web), else the build tree's web/.
  std::string web_dir;
  // Called once the port is bound, with the page's URL (it carries the token).
  std::function<void(const std::string& page_url)> on_listening;
};

// Runs until SIGTERM/SIGINT; returns an error only when it cannot start
// (spool not writable, spool in use, port taken).
Status serve(const ServeOptions& options);

// $XDG_STATE_HOME/pare, else ~/.local/state/pare.
std::string default_spool_dir();

// The spool a client or daemon uses: `explicit_dir` if given, else $PARE_SPOOL, else the default.
std::string resolve_spool_dir(const std::string& explicit_dir);

// "90", "90s", "15m", "12h", "7d", "0" or "forever" (0 s = forever) in seconds.
Result<double> parse_duration(std::string_view text);

}  // namespace pare::server
