// What the baselines that stop at a triangle count share: their command line
// (IN --ratio R | --target-triangles N [--runs N] [-o OUT]), the count it
// asks for, the medians of their timed runs, and the compacted output.
#pragma once

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/mesh.h"
#include "process_meter.h"

namespace pare::bench {

struct CountArgs {
  std::string tool, input, output;
  double ratio = 0;
  long long target = -1;
  int runs = 1;

  [[noreturn]] void usage(const char* msg) const {
    if (msg) std::fprintf(stderr, "%s: %s\n", tool.c_str(), msg);
    std::fprintf(stderr, "usage: %s IN.ply --ratio R | --target-triangles N [--runs N] [-o OUT.ply]\n", tool.c_str());
    std::exit(2);
  }

  // round(tris_in / R), or N.
  std::size_t target_for(std::size_t tris_in) const {
    return target >= 0 ? static_cast<std::size_t>(target)
                       : static_cast<std::size_t>(std::llround(static_cast<double>(tris_in) / ratio));
  }
};

inline CountArgs parse_count_args(int argc, char** argv, const char* tool) {
  CountArgs a;
  a.tool = tool;
  auto number = [&](const char* s, const char* what) {
    char* end = nullptr;
    const double v = std::strtod(s, &end);
    if (*end != '\0' || !std::isfinite(v)) a.usage(what);
    return v;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string_view s = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) a.usage("missing value");
      return argv[++i];
    };
    if (s == "-h" || s == "--help")
      a.usage(nullptr);
    else if (s == "--ratio")
      a.ratio = number(value(), "--ratio wants a number");
    else if (s == "--target-triangles")
      a.target = std::llround(number(value(), "--target-triangles wants a number"));
    else if (s == "--runs")
      a.runs = static_cast<int>(number(value(), "--runs wants a number"));
    else if (s == "-o" || s == "--output")
      a.output = value();
    else if (!s.empty() && s[0] == '-')
      a.usage("unknown option");
    else if (a.input.empty())
      a.input = s;
    else
      a.usage("one input file only");
  }
  if (a.input.empty() || a.runs < 1) a.usage("IN.ply and --runs >= 1 are required");
  if ((a.ratio > 0) == (a.target >= 0)) a.usage("give one of --ratio R (>= 1) and --target-triangles N");
  if (a.ratio > 0 && !(a.ratio >= 1.0)) a.usage("--ratio must be >= 1");
  return a;
}

// A mesh of `triangles` over the library's `vertex_count` vertices, with the
// unreferenced ones dropped and the rest kept in order; position(v, xyz)
// writes vertex v's coordinates.
template <class Position>
pare::Mesh compacted(std::vector<pare::VertexIndex> triangles, std::size_t vertex_count, Position position) {
  std::vector<pare::VertexIndex> remap(vertex_count, pare::kInvalidVertex);
  for (const pare::VertexIndex v : triangles) remap[v] = 0;
  pare::Mesh out;
  pare::VertexIndex next = 0;
  for (std::size_t v = 0; v < vertex_count; ++v) {
    if (remap[v] == pare::kInvalidVertex) continue;
    remap[v] = next++;
    float xyz[3];
    position(v, xyz);
    out.positions.insert(out.positions.end(), {xyz[0], xyz[1], xyz[2]});
  }
  for (pare::VertexIndex& v : triangles) v = remap[v];
  out.triangles = std::move(triangles);
  return out;
}

// The timed runs of one baseline and what they measured.
struct Timed {
  std::vector<double> seconds, cpu;
  double build_s = 0, rss_before_mb = 0, call_peak_mb = 0, process_peak_before_mb = 0;
  bool scoped = true;  // the peak could be reset before each run
};

// Runs `runs` times: prepare() builds a fresh library mesh (untimed, build_s
// the last one's; the last run's mesh freed first), then work() is timed, wall
// and process CPU, with the RSS high-water mark reset before it. rss_before_mb
// is the RSS just before the first timed call.
template <class Prepare, class Work>
Timed time_runs(int runs, Prepare prepare, Work work) {
  Timed t;
  t.process_peak_before_mb = peak_rss_mb();
  for (int run = 0; run < runs; ++run) {
    malloc_trim(0);
    const auto b0 = std::chrono::steady_clock::now();
    prepare();
    t.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
    if (run == 0) t.rss_before_mb = current_rss_mb();
    t.scoped = reset_peak_rss() && t.scoped;
    const double c0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    work();
    const auto t1 = std::chrono::steady_clock::now();
    t.cpu.push_back(cpu_seconds() - c0);
    t.seconds.push_back(std::chrono::duration<double>(t1 - t0).count());
    t.call_peak_mb = std::max(t.call_peak_mb, peak_rss_mb());
  }
  return t;
}

// The one line a count baseline prints (the format bench/scripts read);
// `extra` (" key=value ...") goes at its end.
inline void print_count_line(const char* tool, const char* setting, std::size_t tris_in, std::size_t tris_out,
                             std::size_t target, Timed& t, std::size_t collapses, std::size_t rejected,
                             const std::string& extra = "") {
  const double median = median_of(t.seconds), cpu_median = median_of(t.cpu);
  const double peak_mb = std::max({t.process_peak_before_mb, t.call_peak_mb, peak_rss_mb()});
  char call_peak_text[32] = "nan";
  if (t.scoped) std::snprintf(call_peak_text, sizeof call_peak_text, "%.1f", t.call_peak_mb);
  std::printf(
      "tool=%s setting=%s tris_in=%zu tris_out=%zu target_tris=%zu ratio=%.3f "
      "median_s=%.4f min_s=%.4f max_s=%.4f cpu_s=%.4f mtris_per_s=%.3f collapses=%zu faces_rejected=%zu "
      "build_s=%.4f rss_before_mb=%.1f peak_rss_mb=%.1f call_peak_rss_mb=%s%s\n",
      tool, setting, tris_in, tris_out, target,
      tris_out ? static_cast<double>(tris_in) / static_cast<double>(tris_out) : 0.0, median, t.seconds.front(),
      t.seconds.back(), cpu_median, static_cast<double>(tris_in) / median / 1e6, collapses, rejected, t.build_s,
      t.rss_before_mb, peak_mb, call_peak_text, extra.c_str());
}

}  // namespace pare::bench
