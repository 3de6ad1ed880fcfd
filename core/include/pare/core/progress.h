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

}  // namespace pare
