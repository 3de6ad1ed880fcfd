#include "serve_command.h"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "command_impl.h"
#include "option_checks.h"
#include "pare/server/daemon.h"

namespace pare::cli {

struct ServeArgs {
  explicit ServeArgs(CLI::App& app);
  bool parsed() const;
  int run();

  CLI::App* sub = nullptr;
  server::ServeOptions options;
  std::string spool, keep = "7d", max_upload = "4G";
};

ServeArgs::ServeArgs(CLI::App& app) {
  ServeArgs& a = *this;
  a.sub = app.add_subcommand("serve", "Run the local job daemon on 127.0.0.1 (HTTP/JSON API, see docs/api.md)");
  CLI::App* s = a.sub;
  s->add_option("--spool", a.spool,
                "Spool directory: jobs, results, daemon.json, daemon.log (default: $PARE_SPOOL, else "
                "$XDG_STATE_HOME/pare or ~/.local/state/pare)");
  s->add_option("--port", a.options.port, "TCP port on 127.0.0.1 (0 = any free port; see daemon.json)")
      ->check(number_check(0, 65535, true))
      ->capture_default_str();
  s->add_option("--jobs", a.options.jobs, "Jobs run at once")->check(number_check(1, 256, true))->capture_default_str();
  s->add_option("--queue", a.options.queue, "Jobs waiting beyond the running ones; more get HTTP 503")
      ->check(number_check(0, 1000000, true))
      ->capture_default_str();
  s->add_option("--keep-results", a.keep,
                "Delete finished jobs and their results this long after they end "
                "(e.g. 90s, 15m, 12h, 7d; 0 or forever = keep)")
      ->capture_default_str();
  s->add_option("--max-upload", a.max_upload, "Largest mesh accepted as a request body (e.g. 512M, 4G)")
      ->capture_default_str();
  s->add_option("--allow", a.options.allow,
                "A directory jobs may read inputs under (repeatable; default: any directory this user can read)");
  s->add_option("--web", a.options.web_dir,
                "The page's files (default: $PARE_WEB_DIR, else beside the binary: ../share/pare/web or ../web)");
  s->footer(
      "SIGTERM or SIGINT: stop accepting, cancel running jobs at their next chunk and put them back\n"
      "in the queue, save every state and exit 0; the next `pare serve` on the spool runs them.\n");
}

bool ServeArgs::parsed() const { return sub->parsed(); }

int ServeArgs::run() {
  ServeArgs& a = *this;
  server::ServeOptions o = a.options;
  o.spool = server::resolve_spool_dir(a.spool);
  Result<double> keep = server::parse_duration(a.keep);
  if (!keep) {
    spdlog::error("--keep-results: {}", keep.status().message());
    return 2;
  }
  o.keep_results_seconds = keep.value();
  double n = 0;
  char unit = 0;
  const int got = std::sscanf(a.max_upload.c_str(), "%lf%c", &n, &unit);
  const double mult = got == 1                     ? 1
                      : unit == 'K' || unit == 'k' ? 1024.0
                      : unit == 'M'                ? 1048576.0
                      : unit == 'G'                ? 1073741824.0
                                                   : 0;
  if (got < 1 || !(n > 0) || mult == 0) {
    spdlog::error("--max-upload: '{}' is not a size (e.g. 512M, 4G)", a.max_upload);
    return 2;
  }
  o.max_upload_bytes = std::uint64_t(n * mult);
  // Like Jupyter: the page's URL, token included, on stdout for the user to open (also `pare open`).
  o.on_listening = [](const std::string& page_url) {
    std::printf("pare serve: the page is at\n    %s\n", page_url.c_str());
    std::fflush(stdout);
  };
  if (Status s = server::serve(o); !s) {
    spdlog::error("pare serve: {}", s.message());
    return s.code() == ErrorCode::InvalidArgument ? 2 : 1;
  }
  return 0;
}

template class Command<ServeArgs>;

}  // namespace pare::cli
