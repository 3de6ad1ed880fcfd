// A cheap progress and cancellation token, polled between units of work
// (chunks, or every few thousand vertices inside the engine). It carries no
// logging and no threads: whoever owns it decides how to show progress.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string_view>

namespace pare {

class CancelToken {
 public:
  void cancel() { cancelled_.store(true, std::memory_order_relaxed); }
  bool cancelled() const { return cancelled_.load(std::memory_order_relaxed); }

 private:
  std::atomic<bool> cancelled_{false};
};

// Called with the stage's name and a fraction 0..1 of that stage. Must be cheap
// and thread-safe when stages run in parallel.
using ProgressFn = std::function<void(std::string_view stage, double fraction)>;

// What a chunked job has done so far, for a progress line or a job's status:
// chunks finished of all the current pass's chunks, and the triangles the
// input had and the job holds now.
struct ProgressCounts {
  std::uint32_t pass = 0;  // 1, or 2 for the seam pass
  std::uint64_t chunks_done = 0, chunks = 0;
  std::uint64_t triangles_in = 0, triangles_now = 0;
};
using ProgressCountsFn = std::function<void(const ProgressCounts&)>;

}  // namespace pare
