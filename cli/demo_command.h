// `pare demo [--out DIR]`: the README's main job in one command. The scalp of
// a real MRI head (Colin27, Debian's mricron-data) is extracted with pare's own
// Marching Cubes, written to DIR/skin.ply, decimated 8.5:1 through the
// pipeline with the result measured against it, and a short report printed.
#pragma once

#include "command.h"

namespace pare::cli {

// Registers the `demo` subcommand on `app` at construction; run() executes it
// when parsed(). Exit codes of run(): 0 success, 1 a stage failed (the volume
// is missing: the message says which package installs it).
struct DemoArgs;
extern template class Command<DemoArgs>;
using DemoCommand = Command<DemoArgs>;

}  // namespace pare::cli
