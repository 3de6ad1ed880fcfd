// The text of an errno value, for messages. std::strerror shares one buffer
// between threads (the pipeline reports errors from worker threads), so every
// module asks here instead.
#pragma once

#include <string>

namespace pare {

std::string errno_text(int err);

}  // namespace pare
