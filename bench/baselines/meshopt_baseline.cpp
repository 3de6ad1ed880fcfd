// meshopt_baseline: zeux/meshoptimizer's simplifier (edge collapse with
// quadric error, Debian's libmeshoptimizer) on the same inputs as pare, for
// comparison.
//
//   meshopt_baseline IN.ply --ratio R [--target-error E|max] [--sloppy] [--lock-border]
//                    [--runs N (1)] [-o OUT.ply]
//
// The target is round(tris_in / R) triangles. --target-error is meshoptimizer's
// relative error (a fraction of the mesh's largest extent) at which it may stop
// short of the target; "max" (FLT_MAX, the default) forces the count. Only
// meshopt_simplify (or meshopt_simplifySloppy) is timed, wall and process CPU
// (cpu_s); it runs on one thread. error_rel is meshoptimizer's result_error,
// error_mm that times meshopt_simplifyScale. peak_rss_mb is the process peak
// (getrusage), reading included; call_peak_rss_mb the peak during the timed
// calls alone (high-water mark reset through /proc/self/clear_refs first),
// against rss_before_mb, the RSS just before them (the input held; the output
// index buffer allocated but not yet touched).
// The output is compacted (unreferenced vertices dropped) and written with
// pare's PLY writer so `pare info --json OUT.ply` can check its topology.
// One line to stdout:
//   tool=meshoptimizer setting=... tris_in=... tris_out=... ratio=... median_s=... min_s=...
//   max_s=... cpu_s=... mtris_per_s=... error_rel=... error_mm=... rss_before_mb=...
//   peak_rss_mb=... call_peak_rss_mb=...

#include <malloc.h>
#include <meshoptimizer.h>

#include <algorithm>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/io/mesh_io.h"
#include "process_meter.h"

namespace {

using pare::bench::cpu_seconds;
using pare::bench::current_rss_mb;
using pare::bench::peak_rss_mb;
using pare::bench::reset_peak_rss;

[[noreturn]] void usage(const char* msg) {
  if (msg) std::fprintf(stderr, "meshopt_baseline: %s\n", msg);
  std::fprintf(stderr,
               "usage: meshopt_baseline IN.ply --ratio R [--target-error E|max] [--sloppy]\n"
               "                        [--lock-border] [--runs N] [-o OUT.ply]\n");
  std::exit(2);
}

double number(const char* s, const char* what) {
  char* end = nullptr;
  double v = std::strtod(s, &end);
  if (*end != '\0' || !std::isfinite(v)) usage(what);
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  std::string input, output;
  double ratio = 0;
  float target_error = FLT_MAX;
  std::string error_text = "max";
  bool sloppy = false;
  unsigned options = 0;
  int runs = 1;
  for (int i = 1; i < argc; ++i) {
    std::string_view a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage("missing value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help")
      usage(nullptr);
    else if (a == "--ratio")
      ratio = number(value(), "--ratio wants a number");
    else if (a == "--target-error") {
      error_text = value();
      target_error = error_text == "max" ? FLT_MAX : static_cast<float>(number(error_text.c_str(), "--target-error"));
    } else if (a == "--sloppy")
      sloppy = true;
    else if (a == "--lock-border")
      options |= meshopt_SimplifyLockBorder;
    else if (a == "--runs")
      runs = static_cast<int>(number(value(), "--runs wants a number"));
    else if (a == "-o" || a == "--output")
      output = value();
    else if (!a.empty() && a[0] == '-')
      usage("unknown option");
    else if (input.empty())
      input = a;
    else
      usage("one input file only");
  }
  if (input.empty() || !(ratio >= 1.0) || runs < 1) usage("IN.ply, --ratio >= 1 and --runs >= 1 are required");

  auto read = pare::io::read_mesh(input);
  if (!read) {
    std::fprintf(stderr, "meshopt_baseline: %s\n", read.status().message().c_str());
    return 1;
  }
  const pare::Mesh mesh = std::move(read).value();
  const std::size_t index_count = mesh.triangles.size();
  const std::size_t vertex_count = mesh.vertex_count();
  const std::size_t tris_in = index_count / 3;
  const std::size_t target_index_count =
      3 * static_cast<std::size_t>(std::llround(static_cast<double>(tris_in) / ratio));

  std::vector<unsigned> dest(index_count);  // the documented worst case
  const double process_peak_before_mb = peak_rss_mb();
  malloc_trim(0);
  const double rss_before_mb = current_rss_mb();
  const bool scoped = reset_peak_rss();
  std::vector<double> seconds, cpu;
  std::size_t out_count = 0;
  float result_error = 0;
  for (int run = 0; run < runs; ++run) {
    const double c0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    if (sloppy)
      out_count =
          meshopt_simplifySloppy(dest.data(), mesh.triangles.data(), index_count, mesh.positions.data(), vertex_count,
                                 3 * sizeof(float), target_index_count, target_error, &result_error);
    else
      out_count = meshopt_simplify(dest.data(), mesh.triangles.data(), index_count, mesh.positions.data(), vertex_count,
                                   3 * sizeof(float), target_index_count, target_error, options, &result_error);
    const auto t1 = std::chrono::steady_clock::now();
    cpu.push_back(cpu_seconds() - c0);
    seconds.push_back(std::chrono::duration<double>(t1 - t0).count());
  }
  const double median = pare::bench::median_of(seconds);
  const double cpu_median = pare::bench::median_of(cpu);
  const float scale = meshopt_simplifyScale(mesh.positions.data(), vertex_count, 3 * sizeof(float));

  const double call_peak_mb = peak_rss_mb();
  const double peak_mb = std::max(process_peak_before_mb, call_peak_mb);

  const std::size_t tris_out = out_count / 3;
  if (!output.empty()) {
    // Compact: keep referenced vertices in input order.
    std::vector<pare::VertexIndex> remap(vertex_count, pare::kInvalidVertex);
    for (std::size_t i = 0; i < out_count; ++i) remap[dest[i]] = 0;
    pare::Mesh out;
    pare::VertexIndex next = 0;
    for (std::size_t v = 0; v < vertex_count; ++v) {
      if (remap[v] == pare::kInvalidVertex) continue;
      remap[v] = next++;
      out.positions.insert(out.positions.end(), &mesh.positions[3 * v], &mesh.positions[3 * v + 3]);
    }
    out.triangles.resize(out_count);
    for (std::size_t i = 0; i < out_count; ++i) out.triangles[i] = remap[dest[i]];
    if (pare::Status st = pare::io::write_mesh(out, output); !st) {
      std::fprintf(stderr, "meshopt_baseline: %s\n", st.message().c_str());
      return 1;
    }
  }

  char call_peak_text[32] = "nan";
  if (scoped) std::snprintf(call_peak_text, sizeof call_peak_text, "%.1f", call_peak_mb);
  std::string setting = std::string(sloppy ? "sloppy" : "simplify") + ",err=" + error_text +
                        ((options & meshopt_SimplifyLockBorder) ? ",lock_border" : "");
  std::printf(
      "tool=meshoptimizer setting=%s tris_in=%zu tris_out=%zu target_tris=%zu ratio=%.3f median_s=%.4f "
      "min_s=%.4f max_s=%.4f cpu_s=%.4f mtris_per_s=%.3f error_rel=%.4g error_mm=%.4g rss_before_mb=%.1f "
      "peak_rss_mb=%.1f call_peak_rss_mb=%s\n",
      setting.c_str(), tris_in, tris_out, target_index_count / 3,
      tris_out ? static_cast<double>(tris_in) / static_cast<double>(tris_out) : 0.0, median, seconds.front(),
      seconds.back(), cpu_median, static_cast<double>(tris_in) / median / 1e6, result_error,
      static_cast<double>(result_error) * scale, rss_before_mb, peak_mb, call_peak_text);
  return 0;
}
