// `pare weld IN -o OUT`: vertices at the same position become one, so a
// triangle soup (every triangle with its own three corners, as some
// exporters write PLY and OBJ) becomes a surface whose vertices can be
// decimated. pare's readers never merge vertices on their own except STL's,
// which has no shared vertices at all.
#pragma once

#include "command.h"

namespace pare::cli {

// Exit codes of run(): 0 success, 1 the input could not be read or the output
// written, 2 bad usage (an output pare cannot write).
struct WeldArgs;
extern template class Command<WeldArgs>;
using WeldCommand = Command<WeldArgs>;

}  // namespace pare::cli
