// `pare serve --spool DIR [--port N] [--jobs N] [--queue N] [--keep-results D]`:
// the local daemon (server::serve behind a command line). API: docs/api.md.
#pragma once

#include "command.h"

namespace pare::cli {

// Registers `serve` on `app`; after app.parse(), run() serves until SIGTERM
// when parsed() says it was chosen. Exit codes of run(): 0 after a clean
// shutdown, 1 when the daemon cannot start, 2 bad usage.
struct ServeArgs;
extern template class Command<ServeArgs>;
using ServeCommand = Command<ServeArgs>;

}  // namespace pare::cli
