// Temporaries that must not outlive a killed process. Whoever creates a
// temporary file or directory registers it; a terminating signal (SIGTERM,
// SIGINT, SIGHUP) then removes every registered path before the process dies
// with that signal, so a job stopped by a scheduler or by Ctrl-C leaves no
// spill file or half-written output behind. Files are removed before
// directories, so a registered spill directory empties first.
//
// The registry is a fixed table of slots written with atomics only, so a
// signal handler can read it without locks or allocation. The handler itself
// is the program's to install (cli/termination.h): a library does not take
// over a process's signals.
#pragma once

#include <string>

namespace pare {

enum class TempKind { File, Directory };

// Holds one registration; releasing it (or destroying it) means "no longer
// mine to clean up", e.g. after the temporary was renamed into place or
// removed. Registration is best effort: a full table or an over-long path is
// simply not registered (the normal error paths still remove it).
class TempRegistration {
 public:
  TempRegistration() = default;
  TempRegistration(const std::string& path, TempKind kind);
  TempRegistration(TempRegistration&& o) noexcept : slot_(o.slot_) { o.slot_ = -1; }
  TempRegistration& operator=(TempRegistration&& o) noexcept;
  TempRegistration(const TempRegistration&) = delete;
  TempRegistration& operator=(const TempRegistration&) = delete;
  ~TempRegistration() { release(); }

  void release() noexcept;
  bool registered() const { return slot_ >= 0; }

 private:
  int slot_ = -1;
};

// "PID-RANDOM" for a temporary's name: unique among live processes, so a
// name can be registered before the file is created (a signal between the
// creation and the registration would otherwise leak it); creation uses
// O_EXCL or mkdir and retries on a clash.
std::string unique_temp_suffix();

// Removes every registered path, files before directories, and names each on
// stderr; async-signal-safe, for a signal handler. Returns the number removed.
int remove_registered_temporaries() noexcept;

}  // namespace pare
