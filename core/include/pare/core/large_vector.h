// std::vector for big per-triangle arrays (the engine's state, the metrics' BVH,
// samples and topology buckets): blocks of 4 MiB or more come from their own anonymous
// mapping marked for transparent huge pages.
//
// note: first touching fresh memory costs one page fault per 4 KiB page, and
// under some hypervisors a fault costs tens of microseconds; at 10M triangles
// that was a quarter of `pare compare`'s time and more than half of
// analyze_topology's. With 2 MiB pages it is 512 times fewer faults. Where
// the kernel has huge pages off, madvise fails harmlessly and this is an
// ordinary mmap.
#pragma once

#include <cstddef>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace pare {

template <typename T>
struct LargeAllocator {
  using value_type = T;
  static constexpr std::size_t kMapThreshold = std::size_t{4} << 20;

  LargeAllocator() = default;
  template <typename U>
  LargeAllocator(const LargeAllocator<U>&) noexcept {}  // NOLINT: rebinding

  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
#if defined(__linux__)
    if (bytes >= kMapThreshold) {
      void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (p == MAP_FAILED) throw std::bad_alloc();
      madvise(p, bytes, MADV_HUGEPAGE);
      return static_cast<T*>(p);
    }
#endif
    return static_cast<T*>(::operator new (bytes, std::align_val_t{alignof(T)}));
  }

  void deallocate(T* p, std::size_t n) noexcept {
    const std::size_t bytes = n * sizeof(T);
#if defined(__linux__)
    if (bytes >= kMapThreshold) {
      munmap(p, bytes);
      return;
    }
#endif
    ::operator delete (p, std::align_val_t{alignof(T)});
  }

  template <typename U>
  bool operator==(const LargeAllocator<U>&) const noexcept {
    return true;
  }
};

template <typename T>
using LargeVector = std::vector<T, LargeAllocator<T>>;

}  // namespace pare
