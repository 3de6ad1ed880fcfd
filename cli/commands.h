#pragma once

namespace pare::cli {

// Parses argv and runs the subcommand; returns the process exit code.
int run(int argc, char** argv);

}  // namespace pare::cli
