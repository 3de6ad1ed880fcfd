// Progress for long work: a single rewritten line on a terminal, or a log
// line per stage and every tenth otherwise (pipes and log files stay readable).
// Each shows the stage, its percent, the chunks done in a chunked
// decimation, and once a stage has moved for a second an estimate of the
// seconds it has left (the time since it first moved, scaled by what
// remains against what was done in it).
// note: from the stage's start instead, the decimate stage's estimate
// counted the chunks' set-up (2.4 s of an 8.2M scalp's 14 s first pass,
// with nothing removed yet) as if it were removals and said 34 s left at
// 10% where 16 s were.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <string_view>

#include <spdlog/spdlog.h>
#include <unistd.h>

#include "pare/core/progress.h"

namespace pare::cli {

class ProgressLine {
 public:
  explicit ProgressLine(bool quiet) : quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0) {}
  ~ProgressLine() { finish(); }

  void operator()(std::string_view stage, double fraction) {
    if (quiet_) return;
    std::lock_guard lock(mu_);
    const auto now = std::chrono::steady_clock::now();
    const int pct = int(std::lround(fraction * 100.0));
    if (stage != stage_) moved_ = false;
    if (!moved_ && fraction > 0) {
      moved_ = true;
      moved_at_ = now;
      moved_from_ = fraction;
    }
    fraction_ = fraction;
    if (tty_) {
      if (stage == stage_ && now - last_ < std::chrono::milliseconds(100)) return;
      last_ = now;
      stage_ = std::string(stage);
      std::fprintf(stderr, "\r\033[K%-10s %3d%%%s", stage_.c_str(), pct, detail().c_str());
      std::fflush(stderr);
      drawn_ = true;
    } else if (stage != stage_ || pct / 10 != last_decile_) {
      stage_ = std::string(stage);
      last_decile_ = pct / 10;
      spdlog::info("{} {}%{}", stage_, pct, detail());
    }
  }

  // The latest chunk and triangle counts, shown with the decimate stage.
  void counts(const ProgressCounts& c) {
    std::lock_guard lock(mu_);
    counts_ = c;
  }

  void finish() {
    std::lock_guard lock(mu_);
    if (drawn_) std::fprintf(stderr, "\r\033[K");
    drawn_ = false;
  }

 private:
  // note: below 10k the count itself: a small mesh showed "0k -> 0k".
  static std::string millions(std::uint64_t n) {
    char b[32];
    if (n >= 1'000'000)
      std::snprintf(b, sizeof b, "%.2fM", double(n) / 1e6);
    else if (n >= 10'000)
      std::snprintf(b, sizeof b, "%.0fk", double(n) / 1e3);
    else
      std::snprintf(b, sizeof b, "%llu", (unsigned long long)n);
    return b;
  }
  std::string detail() const {
    std::string out;
    char b[160];
    if (stage_ == "decimate" && counts_.chunks > 0) {
      std::snprintf(b, sizeof b, "  pass %u: chunks %llu/%llu, triangles %s -> %s", counts_.pass,
                    (unsigned long long)counts_.chunks_done, (unsigned long long)counts_.chunks,
                    millions(counts_.triangles_in).c_str(), millions(counts_.triangles_now).c_str());
      out += b;
    }
    const double moving =
        moved_ ? std::chrono::duration<double>(std::chrono::steady_clock::now() - moved_at_).count() : 0.0;
    const double done = fraction_ - moved_from_;
    if (moved_ && moving >= 1.0 && done >= 0.02 && fraction_ < 1.0) {
      std::snprintf(b, sizeof b, "%sabout %.0f s left", out.empty() ? "  " : ", ", moving * (1.0 - fraction_) / done);
      out += b;
    }
    return out;
  }

  bool quiet_, tty_;
  ProgressCounts counts_;
  bool drawn_ = false;
  std::mutex mu_;
  std::string stage_;
  int last_decile_ = -1;
  double fraction_ = 0;
  bool moved_ = false;     // the stage's fraction has risen above 0
  double moved_from_ = 0;  // its first fraction above 0
  std::chrono::steady_clock::time_point last_{}, moved_at_{};
};

}  // namespace pare::cli
