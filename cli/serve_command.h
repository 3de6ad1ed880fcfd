// `pare serve --spool DIR [--port N] [--jobs N] [--queue N] [--keep-results D]`:
// the local daemon (server::serve behind a command line). API: docs/api.md.
#pragma once

#include <memory>

namespace CLI {
class App;
}

namespace pare::cli {

// Registers `serve` on `app`; after app.parse(), run() serves until SIGTERM
// when parsed() says it was chosen. Exit codes of run(): 0 after a clean
// shutdown, 1 when the daemon cannot start, 2 bad usage.
class ServeCommand {
 public:
  explicit ServeCommand(CLI::App& app);
  ~ServeCommand();
  ServeCommand(const ServeCommand&) = delete;
  ServeCommand& operator=(const ServeCommand&) = delete;

  bool parsed() const;
  int run() const;

 private:
  struct Args;
  std::unique_ptr<Args> args_;
};

}  // namespace pare::cli
