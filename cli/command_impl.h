// Command<Args>'s members, for the one .cpp of each command that defines its
// Args and instantiates it (see command.h).
#pragma once

#include "command.h"

namespace pare::cli {

template <typename Args>
Command<Args>::Command(CLI::App& app) : args_(std::make_unique<Args>(app)) {}

template <typename Args>
Command<Args>::~Command() = default;

template <typename Args>
bool Command<Args>::parsed() const {
  return args_->parsed();
}

template <typename Args>
int Command<Args>::run() const {
  return args_->run();
}

}  // namespace pare::cli
