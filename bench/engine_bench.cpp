// pare_engine_bench: times pare::engine::decimate alone on one mesh file.
//
//   pare_engine_bench IN.ply [--ratios 2,8.5] [--normal both|on|off] [--runs 5] [--warmup 0]
//
// For every case (each ratio x normal criterion on/off) the mesh is read once,
// decimate() runs --runs times on the same input, and one line goes to stdout:
//
//   case=r8.5_normal tris_in=... tris_out=... ratio=... target_met=yes median_s=...
//   min_s=... max_s=... cpu_s=... mtris_per_s=... final_threshold_mm=... max_error_mm=...
//   peak_rss_mb=... rss_over_load_bytes_per_tri=... engine_bytes_per_tri=...
//   euler=IN/OUT boundary_loops=IN/OUT components=IN/OUT non_manifold_edges=IN/OUT
//   non_manifold_vertices=IN/OUT duplicates=IN/OUT degenerates=IN/OUT topology_kept=yes
//
// Only decimate() is inside the clock: reading, resolving parameters and the
// topology analysis are outside. median/min/max_s are wall seconds, cpu_s the
// median process CPU seconds (steadier than wall on a shared machine);
// mtris_per_s is input triangles per wall second of the median run.
// final_threshold_mm is the distance threshold target mode ended at and
// max_error_mm the largest accumulated error bound (Stats::max_accumulated_error). Memory, per case:
// - peak_rss_mb: getrusage(RUSAGE_SELF).ru_maxrss after the case; the kernel's
//   high-water mark is reset before each case (/proc/self/clear_refs), so it is
//   that case's peak, not the whole process's. If the reset is refused the line
//   says rss_scope=process and the figure is cumulative.
// - rss_over_load_bytes_per_tri: (peak RSS - RSS right after reading the mesh) / tris_in,
//   i.e. what decimating costs on top of holding the input.
// - engine_bytes_per_tri: Stats::peak_engine_bytes / tris_in, the engine's own count.
// topology_kept is yes when Euler characteristic, boundary loops and components
// are equal to the input's and non-manifold edges/vertices, duplicate and
// degenerate triangles are not more than the input's.
//
// Single-threaded: the engine is, and nothing here starts a thread.

#include <malloc.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/engine/decimate.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"

namespace {

struct Options {
  std::string input;
  std::vector<double> ratios{2.0, 8.5};
  std::vector<bool> normal{true, false};
  int runs = 5;
  int warmup = 0;
};

[[noreturn]] void usage(const char* msg) {
  if (msg) std::fprintf(stderr, "pare_engine_bench: %s\n", msg);
  std::fprintf(stderr,
               "usage: pare_engine_bench IN.ply [--ratios 2,8.5] [--normal both|on|off]\n"
               "                         [--runs N (5)] [--warmup N (0)]\n");
  std::exit(2);
}

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> out;
  std::size_t pos = 0;
  while (pos <= s.size()) {
    std::size_t comma = s.find(',', pos);
    if (comma == std::string::npos) comma = s.size();
    std::string item = s.substr(pos, comma - pos);
    char* end = nullptr;
    double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !(v >= 1.0)) usage("--ratios wants numbers >= 1, comma-separated");
    out.push_back(v);
    pos = comma + 1;
  }
  return out;
}

int parse_int(const char* s, int lo, const char* what) {
  char* end = nullptr;
  long v = std::strtol(s, &end, 10);
  if (*end != '\0' || v < lo || v > 1000000) usage(what);
  return static_cast<int>(v);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string_view a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage("missing value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help")
      usage(nullptr);
    else if (a == "--ratios")
      o.ratios = parse_list(value());
    else if (a == "--normal") {
      std::string_view v = value();
      if (v == "both")
        o.normal = {true, false};
      else if (v == "on")
        o.normal = {true};
      else if (v == "off")
        o.normal = {false};
      else
        usage("--normal wants both, on or off");
    } else if (a == "--runs")
      o.runs = parse_int(value(), 1, "--runs wants a positive integer");
    else if (a == "--warmup")
      o.warmup = parse_int(value(), 0, "--warmup wants an integer >= 0");
    else if (!a.empty() && a[0] == '-')
      usage("unknown option");
    else if (o.input.empty())
      o.input = a;
    else
      usage("one input file only");
  }
  if (o.input.empty()) usage("no input file");
  return o;
}

double peak_rss_mb() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return static_cast<double>(r.ru_maxrss) / 1024.0;  // KiB on Linux
}

double current_rss_mb() {
  std::ifstream f("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(f >> pages_total >> pages_resident)) return 0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// Resets the kernel's RSS high-water mark so the next getrusage() sees this
// case's peak only (Linux >= 4.0).
bool reset_peak_rss() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  f.flush();
  return static_cast<bool>(f);
}

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

const char* yes_no(bool b) { return b ? "yes" : "no"; }

std::string format_ratio(double r) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", r);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  using Clock = std::chrono::steady_clock;
  const Options opt = parse(argc, argv);

  pare::io::ReadInfo info;
  auto read = pare::io::read_mesh(opt.input, &info);
  if (!read) {
    std::fprintf(stderr, "pare_engine_bench: %s\n", read.status().message().c_str());
    return 1;
  }
  const pare::Mesh mesh = std::move(read).value();
  malloc_trim(0);  // the file's bytes are gone; do not count them as held
  const double rss_loaded_mb = current_rss_mb();
  const std::uint64_t tris_in = mesh.triangle_count();
  if (tris_in == 0) {
    std::fprintf(stderr, "pare_engine_bench: %s has no triangles\n", opt.input.c_str());
    return 1;
  }
  const double diagonal = pare::compute_bounds(mesh.positions).diagonal();
  const pare::metrics::TopologyStats topo_in = pare::metrics::analyze_topology(mesh);
  std::fprintf(stderr,
               "# input=%s vertices=%zu tris=%llu diagonal_mm=%.3f euler=%lld boundary_loops=%llu "
               "rss_after_load_mb=%.1f runs=%d warmup=%d\n",
               opt.input.c_str(), mesh.vertex_count(), static_cast<unsigned long long>(tris_in), diagonal,
               static_cast<long long>(topo_in.euler), static_cast<unsigned long long>(topo_in.boundary_loops),
               rss_loaded_mb, opt.runs, opt.warmup);

  pare::engine::Input input;
  input.positions = mesh.positions;
  input.triangles = mesh.triangles;
  input.reference_diagonal = diagonal;

  for (double ratio : opt.ratios) {
    for (bool normal : opt.normal) {
      pare::engine::ParameterSpec spec;
      spec.ratio = ratio;
      spec.normal_criterion = normal;
      const pare::engine::Parameters params = pare::engine::resolve(spec, diagonal, tris_in);

      malloc_trim(0);  // hand the previous case's freed memory back before measuring
      const bool scoped = reset_peak_rss();

      std::vector<double> seconds, cpu;
      pare::engine::Output out;
      for (int run = 0; run < opt.warmup + opt.runs; ++run) {
        out = {};  // free the previous result outside the clock
        const double c0 = cpu_seconds();
        const auto t0 = Clock::now();
        out = pare::engine::decimate(input, params);
        const auto t1 = Clock::now();
        const double c1 = cpu_seconds();
        if (run >= opt.warmup) {
          seconds.push_back(std::chrono::duration<double>(t1 - t0).count());
          cpu.push_back(c1 - c0);
        }
      }
      const double peak_mb = peak_rss_mb();
      const double median = median_of(seconds);
      const double cpu_median = median_of(cpu);
      std::sort(seconds.begin(), seconds.end());

      const std::uint64_t tris_out = out.triangles.size() / 3;
      pare::Mesh result;
      result.positions = out.positions;
      result.triangles = out.triangles;
      const pare::metrics::TopologyStats t = pare::metrics::analyze_topology(result);
      const bool kept = t.euler == topo_in.euler && t.boundary_loops == topo_in.boundary_loops &&
                        t.components == topo_in.components && t.non_manifold_edges <= topo_in.non_manifold_edges &&
                        t.non_manifold_vertices <= topo_in.non_manifold_vertices &&
                        t.duplicate_triangles <= topo_in.duplicate_triangles &&
                        t.degenerate_triangles <= topo_in.degenerate_triangles;

      const double over_load = std::max(0.0, peak_mb - rss_loaded_mb) * 1024.0 * 1024.0;
      auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
      std::printf(
          "case=r%s_%s tris_in=%llu tris_out=%llu ratio=%.3f target_met=%s median_s=%.4f min_s=%.4f "
          "max_s=%.4f cpu_s=%.4f mtris_per_s=%.3f final_threshold_mm=%.4g max_error_mm=%.4g peak_rss_mb=%.1f%s "
          "rss_over_load_bytes_per_tri=%.1f engine_bytes_per_tri=%.1f euler=%lld/%lld "
          "boundary_loops=%llu/%llu components=%llu/%llu non_manifold_edges=%llu/%llu "
          "non_manifold_vertices=%llu/%llu duplicates=%llu/%llu degenerates=%llu/%llu topology_kept=%s\n",
          format_ratio(ratio).c_str(), normal ? "normal" : "nonormal", u(tris_in), u(tris_out),
          tris_out ? static_cast<double>(tris_in) / static_cast<double>(tris_out) : 0.0, yes_no(out.stats.target_met),
          median, seconds.front(), seconds.back(), cpu_median, static_cast<double>(tris_in) / median / 1e6,
          out.stats.final_threshold, out.stats.max_accumulated_error, peak_mb, scoped ? "" : " rss_scope=process",
          over_load / static_cast<double>(tris_in),
          static_cast<double>(out.stats.peak_engine_bytes) / static_cast<double>(tris_in),
          static_cast<long long>(topo_in.euler), static_cast<long long>(t.euler), u(topo_in.boundary_loops),
          u(t.boundary_loops), u(topo_in.components), u(t.components), u(topo_in.non_manifold_edges),
          u(t.non_manifold_edges), u(topo_in.non_manifold_vertices), u(t.non_manifold_vertices),
          u(topo_in.duplicate_triangles), u(t.duplicate_triangles), u(topo_in.degenerate_triangles),
          u(t.degenerate_triangles), yes_no(kept));
      std::fflush(stdout);
    }
  }
  return 0;
}
