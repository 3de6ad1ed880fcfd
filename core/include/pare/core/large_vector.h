// std::vector for big per-triangle arrays (the engine's state, the metrics' BVH,
// samples and topology buckets): blocks of 2 MiB or more come from their own anonymous
// mapping, aligned to 2 MiB and marked for transparent huge pages.
//
// note: first touching fresh memory costs one page fault per 4 KiB page, and
// under some hypervisors a fault costs tens of microseconds; at 10M triangles
// that was a quarter of `pare compare`'s time and more than half of
// analyze_topology's. With 2 MiB pages it is 512 times fewer faults. Where
// the kernel has huge pages off, madvise fails harmlessly and this is an
// ordinary mmap.
// note: a huge page backs only a 2 MiB-aligned stretch, and an mmap of a few
// MiB is seldom aligned: a 250k-triangle chunk's arrays (0.5-5 MB) got almost
// none. Aligned, and from 2 MiB rather than 4, the 8.2M scalp's run on two
// threads took 0.983 of the time (the same bytes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace pare {

template <typename T>
struct LargeAllocator {
  using value_type = T;
  static constexpr std::size_t kHugePage = std::size_t{2} << 20;
  static constexpr std::size_t kMapThreshold = kHugePage;

  LargeAllocator() = default;
  template <typename U>
  LargeAllocator(const LargeAllocator<U>&) noexcept {}  // NOLINT: rebinding

  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
#if defined(__linux__)
    if (bytes >= kMapThreshold) {
      void* m = mmap(nullptr, bytes + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (m == MAP_FAILED) throw std::bad_alloc();
      auto* base = static_cast<char*>(m);
      char* p = reinterpret_cast<char*>((reinterpret_cast<std::uintptr_t>(base) + kHugePage - 1) & ~(kHugePage - 1));
      if (p > base) munmap(base, std::size_t(p - base));
      static const auto page = std::size_t(sysconf(_SC_PAGESIZE));
      char* end = p + (bytes + page - 1) / page * page;
      char* map_end = base + bytes + kHugePage;
      if (map_end > end) munmap(end, std::size_t(map_end - end));
      madvise(p, bytes, MADV_HUGEPAGE);
      return reinterpret_cast<T*>(p);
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
