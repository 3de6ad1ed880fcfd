#include "pare/core/temp_files.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>

namespace pare {
namespace {

// Enough for every temporary a job holds at once: one output, one spill
// directory and its file, one per concurrent step.
constexpr int kSlots = 64;

// A slot's state: 0 free, 1 being written or cleared, 2 holds a path. The
// generation changes on every claim, so the handler can tell that the path
// it copied was not rewritten under it (a seqlock).
struct Slot {
  std::atomic<int> state{0};
  std::atomic<unsigned> generation{0};
  bool directory = false;
  char path[PATH_MAX];
};
static_assert(std::atomic<int>::is_always_lock_free && std::atomic<unsigned>::is_always_lock_free,
              "the signal handler may only touch lock-free atomics");

Slot g_slots[kSlots];

void say(const char* s) {
  // write(2) is async-signal-safe; a short write to stderr is not worth retrying.
  ssize_t r = ::write(2, s, std::strlen(s));
  (void)r;
}

// Removes the paths of one kind; copies each into a local buffer first and
// rechecks the generation, so a path released and reused meanwhile is skipped.
int remove_kind(bool directories) {
  int removed = 0;
  for (Slot& s : g_slots) {
    const unsigned g = s.generation.load(std::memory_order_acquire);
    if (s.state.load(std::memory_order_acquire) != 2) continue;
    char local[PATH_MAX];
    std::memcpy(local, s.path, sizeof local);
    const bool dir = s.directory;
    std::atomic_thread_fence(std::memory_order_acquire);
    if (s.state.load(std::memory_order_relaxed) != 2 || s.generation.load(std::memory_order_relaxed) != g) continue;
    if (dir != directories) continue;
    local[PATH_MAX - 1] = '\0';
    if ((dir ? ::rmdir(local) : ::unlink(local)) == 0) {
      ++removed;
      say("pare: removed temporary ");
      say(local);
      say("\n");
    }
  }
  return removed;
}

}  // namespace

TempRegistration::TempRegistration(const std::string& path, TempKind kind) {
  if (path.empty() || path.size() >= PATH_MAX) return;
  for (int i = 0; i < kSlots; ++i) {
    Slot& s = g_slots[i];
    int expected = 0;
    if (!s.state.compare_exchange_strong(expected, 1, std::memory_order_acq_rel)) continue;
    s.generation.fetch_add(1, std::memory_order_acq_rel);
    std::memcpy(s.path, path.c_str(), path.size() + 1);
    s.directory = kind == TempKind::Directory;
    s.state.store(2, std::memory_order_release);
    slot_ = i;
    return;
  }
}

TempRegistration& TempRegistration::operator=(TempRegistration&& o) noexcept {
  if (this != &o) {
    release();
    slot_ = o.slot_;
    o.slot_ = -1;
  }
  return *this;
}

void TempRegistration::release() noexcept {
  if (slot_ < 0) return;
  Slot& s = g_slots[slot_];
  s.state.store(1, std::memory_order_release);
  s.generation.fetch_add(1, std::memory_order_acq_rel);
  s.state.store(0, std::memory_order_release);
  slot_ = -1;
}

std::string unique_temp_suffix() {
  // Unpredictability does not matter (creation is exclusive and retries);
  // distinct values per call and per process do.
  static std::atomic<std::uint64_t> counter{0};
  static const std::uint64_t seed = [] {
    std::random_device rd;
    return (std::uint64_t{rd()} << 32) ^ rd() ^
           static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  }();
  std::uint64_t x = seed + 0x9E3779B97F4A7C15ull * (counter.fetch_add(1) + 1);  // splitmix64
  x ^= x >> 30;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 31;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%d-%016llx", int(::getpid()), static_cast<unsigned long long>(x));
  return buf;
}

int remove_registered_temporaries() noexcept {
  const int files = remove_kind(false);
  return files + remove_kind(true);
}

}  // namespace pare
