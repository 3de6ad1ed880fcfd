// Temporaries that must not outlive a killed process. Whoever creates a
// temporary file or directory registers it; a terminating signal (SIGTERM,
// SIGINT, SIGHUP) then removes every registered path before the process dies
// with that signal, so a job stopped by a scheduler or by Ctrl-C leaves no
// spill file or half-written output behind. Files are removed before
// directories, so a registered spill directory empties first.
//
// The registry is a fixed table of slots written with atomics only, so the
// signal handler can read it without locks or allocation.
#pragma once

#include <string>

namespace pare::io {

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

// Installs the handler for SIGTERM, SIGINT and SIGHUP: it removes the
// registered temporaries, says so on stderr, and re-raises the signal with
// its default action, so the exit status still tells the parent what
// happened. Call once, early in main; not for processes that take these
// signals themselves (the daemon).
void remove_temporaries_on_termination();

// "PID-RANDOM" for a temporary's name: unique among live processes, so a
// name can be registered before the file is created (a signal between the
// creation and the registration would otherwise leak it); creation uses
// O_EXCL or mkdir and retries on a clash.
std::string unique_temp_suffix();

// What the handler does, callable directly; async-signal-safe. Returns the
// number of paths removed.
int remove_registered_temporaries() noexcept;

}  // namespace pare::io
