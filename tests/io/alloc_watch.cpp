// Replaces the global operator new for the io test binary so a test can see
// the largest single allocation a reader makes (a header count must never turn
// into a huge allocation). Kept alone in its file so the replacement is not
// inlined next to code the compiler would then flag as mismatched new/free.
#include <atomic>
#include <cstdlib>
#include <new>

#include "io/io_test_util.h"

namespace {

std::atomic<int> g_watches{0};
std::atomic<std::size_t> g_largest{0};

void note_request(std::size_t n) {
  if (g_watches.load(std::memory_order_relaxed) == 0) return;
  std::size_t cur = g_largest.load(std::memory_order_relaxed);
  while (n > cur && !g_largest.compare_exchange_weak(cur, n, std::memory_order_relaxed)) {
  }
}

}  // namespace

// note: replacing the plain forms is enough with libstdc++: its array and
// nothrow forms call these.
void* operator new(std::size_t n) {
  note_request(n);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace pare::test {

AllocationWatch::AllocationWatch() {
  g_largest.store(0);
  g_watches.fetch_add(1);
}
AllocationWatch::~AllocationWatch() { g_watches.fetch_sub(1); }
std::size_t AllocationWatch::largest() const { return g_largest.load(); }

}  // namespace pare::test
