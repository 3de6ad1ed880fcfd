// One subcommand of `pare` (or a group of them, as the client commands and
// the separate steps are): it registers its options on the app at
// construction; after app.parse(), run() executes it when parsed() says it
// was chosen. A command's options and code are its Args, defined in its own
// .cpp (with a constructor taking the app, parsed() and run()) so that
// CLI11 stays out of the headers; that .cpp instantiates Command<Args>
// (command_impl.h), and its header declares the instantiation extern.
#pragma once

#include <memory>

namespace CLI {
class App;
}

namespace pare::cli {

template <typename Args>
class Command {
 public:
  explicit Command(CLI::App& app);
  ~Command();
  Command(const Command&) = delete;
  Command& operator=(const Command&) = delete;

  bool parsed() const;
  int run() const;

 private:
  std::unique_ptr<Args> args_;
};

}  // namespace pare::cli
