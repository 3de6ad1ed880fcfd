// `pare demo [--out DIR]`: the README's main job in one command. The scalp of
// a real MRI head (Colin27, Debian's mricron-data) is extracted with pare's own
// Marching Cubes, written to DIR/skin.ply, decimated 8.5:1 through the
// pipeline with the result measured against it, and a short report printed.
#pragma once

#include <memory>

namespace CLI {
class App;
}

namespace pare::cli {

// Registers the `demo` subcommand on `app` at construction; run() executes it
// when parsed(). Exit codes of run(): 0 success, 1 a stage failed (the volume
// is missing: the message says which package installs it).
class DemoCommand {
 public:
  explicit DemoCommand(CLI::App& app);
  ~DemoCommand();
  DemoCommand(const DemoCommand&) = delete;
  DemoCommand& operator=(const DemoCommand&) = delete;

  bool parsed() const;
  int run() const;

 private:
  struct Args;
  std::unique_ptr<Args> args_;
};

}  // namespace pare::cli
