#include "pare/core/errno_text.h"

#include <cstring>

namespace pare {

std::string errno_text(int err) {
  // note: the GNU strerror_r (what _GNU_SOURCE gives g++ and clang++ here)
  // returns a pointer that may or may not be into our buffer.
  char buf[256];
  const char* s = strerror_r(err, buf, sizeof buf);
  return s ? std::string(s) : "errno " + std::to_string(err);
}

}  // namespace pare
