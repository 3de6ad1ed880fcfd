// `pare compare A B [--json]`: surface distance, normal deviation and topology
// of two mesh files side by side (metrics::compare_meshes behind a command line).
#pragma once

#include <memory>

namespace CLI {
class App;
}

namespace pare::cli {

// Registers the `compare` subcommand on `app` at construction; after
// app.parse(), run() executes it when parsed() says it was chosen.
// Exit codes of run(): 0 success, 1 a file could not be read or compared.
class CompareCommand {
 public:
  explicit CompareCommand(CLI::App& app);
  ~CompareCommand();
  CompareCommand(const CompareCommand&) = delete;
  CompareCommand& operator=(const CompareCommand&) = delete;

  bool parsed() const;
  int run() const;

 private:
  struct Args;
  std::unique_ptr<Args> args_;
};

}  // namespace pare::cli
