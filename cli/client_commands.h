// The daemon's client commands: `pare submit IN [decimate options] [--wait]`,
// `pare status ID`, `pare jobs`, `pare wait ID`, `pare cancel ID`,
// `pare fetch ID -o OUT` and `pare open` (prints the page's URL). Each finds
// the daemon through SPOOL/daemon.json, the spool being --spool, else $PARE_SPOOL, else the per-user default.
#pragma once

#include "command.h"

namespace pare::cli {

// Registers the seven subcommands on `app`; after app.parse(), run() executes
// the chosen one when parsed() says one of them was.
// Exit codes of run(): 0 success (for submit --wait and wait: the job is
// done), 1 failure (no daemon, HTTP error, job failed or cancelled), 2 bad usage.
struct ClientArgs;
extern template class Command<ClientArgs>;
using ClientCommands = Command<ClientArgs>;

}  // namespace pare::cli
