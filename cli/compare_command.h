// `pare compare A B [--json]`: surface distance, normal deviation and topology
// of two mesh files side by side (metrics::compare_meshes behind a command line).
#pragma once

#include "command.h"

namespace pare::cli {

// Registers the `compare` subcommand on `app` at construction; after
// app.parse(), run() executes it when parsed() says it was chosen.
// Exit codes of run(): 0 success, 1 a file could not be read or compared.
struct CompareArgs;
extern template class Command<CompareArgs>;
using CompareCommand = Command<CompareArgs>;

}  // namespace pare::cli
