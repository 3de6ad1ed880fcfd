// openmesh_baseline: OpenMesh's decimater (Debian's libopenmesh-dev) with the
// quadric module alone, on the same inputs as pare, for comparison.
//
//   openmesh_baseline IN.ply --ratio R | --target-triangles N [--runs N (1)] [-o OUT.ply]
//
// The target is round(tris_in / R) triangles, or N. The mesh is an
// OpenMesh::TriMesh_ArrayKernelT (float points); the decimater is
// OpenMesh::Decimater::DecimaterT with ModQuadricT as its only module, used as
// the priority (no error bound, so nothing but the count stops it), then
// decimate_to_faces(0, N) and garbage_collection(). The collapses are
// OpenMesh's halfedge collapses (v0 moves onto v1; no optimal placement), each
// checked by BaseDecimaterT::is_collapse_legal (the link condition through
// is_collapse_ok, no boundary vertex pulled inwards, no valence-3 pair
// removed), so the topology is kept; nothing else is enabled. On a closed mesh
// every collapse removes two triangles, so an odd N ends one below it, and
// the decimater may stop above N when no legal collapse is left.
//
// Input faces OpenMesh's halfedge structure refuses (a non-manifold edge or
// vertex) are dropped and counted as faces_rejected; 0 means the mesh went in
// whole.
//
// Timed per run (wall and process CPU, cpu_s): the DecimaterT construction,
// adding the module, initialize() (the quadrics), decimate_to_faces() and
// garbage_collection(). Building the OpenMesh mesh from pare's arrays is not
// timed (build_s, the last run's); each run starts from a freshly built mesh.
// One thread. peak_rss_mb is the process peak (getrusage), reading included;
// call_peak_rss_mb the peak during the timed section alone (largest over the
// runs; the high-water mark is reset through /proc/self/clear_refs before
// each), against rss_before_mb, the RSS just before it (input and the
// OpenMesh mesh held).
// The output is compacted (unreferenced vertices dropped) and written with
// pare's PLY writer so `pare info --json OUT.ply` can check its topology.
// One line to stdout:
//   tool=openmesh setting=... tris_in=... tris_out=... target_tris=... ratio=... median_s=...
//   min_s=... max_s=... cpu_s=... mtris_per_s=... collapses=... faces_rejected=... build_s=...
//   rss_before_mb=... peak_rss_mb=... call_peak_rss_mb=...

#include <malloc.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pare/core/mesh.h"
#include "pare/io/mesh_io.h"

namespace {

using OmMesh = OpenMesh::TriMesh_ArrayKernelT<>;
using Decimater = OpenMesh::Decimater::DecimaterT<OmMesh>;
using QuadricModule = OpenMesh::Decimater::ModQuadricT<OmMesh>::Handle;

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double current_rss_mb() {
  std::ifstream f("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(f >> pages_total >> pages_resident)) return 0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;  // KiB on Linux
}

// Resets the kernel's RSS high-water mark (Linux >= 4.0) so the next
// getrusage() sees only what follows.
bool reset_peak_rss() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  f.flush();
  return static_cast<bool>(f);
}

[[noreturn]] void usage(const char* msg) {
  if (msg) std::fprintf(stderr, "openmesh_baseline: %s\n", msg);
  std::fprintf(stderr, "usage: openmesh_baseline IN.ply --ratio R | --target-triangles N [--runs N] [-o OUT.ply]\n");
  std::exit(2);
}

double number(const char* s, const char* what) {
  char* end = nullptr;
  double v = std::strtod(s, &end);
  if (*end != '\0' || !std::isfinite(v)) usage(what);
  return v;
}

// Fills `om` with the mesh's vertices (all of them, in order, so handle index
// == pare index) and triangles; returns how many triangles OpenMesh refused.
std::size_t build(const pare::Mesh& mesh, OmMesh& om) {
  const std::size_t nv = mesh.vertex_count();
  om.reserve(nv, 3 * mesh.triangle_count() / 2 + nv, mesh.triangle_count());
  std::vector<OmMesh::VertexHandle> vh(nv);
  for (std::size_t v = 0; v < nv; ++v)
    vh[v] = om.add_vertex(OmMesh::Point(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]));
  std::size_t rejected = 0;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const pare::VertexIndex* f = &mesh.triangles[3 * t];
    if (!om.add_face(vh[f[0]], vh[f[1]], vh[f[2]]).is_valid()) ++rejected;
  }
  return rejected;
}

}  // namespace

int main(int argc, char** argv) {
  std::string input, output;
  double ratio = 0;
  long long target_arg = -1;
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
    else if (a == "--target-triangles")
      target_arg = std::llround(number(value(), "--target-triangles wants a number"));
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
  if (input.empty() || runs < 1) usage("IN.ply and --runs >= 1 are required");
  if ((ratio > 0) == (target_arg >= 0)) usage("give one of --ratio R (>= 1) and --target-triangles N");
  if (ratio > 0 && !(ratio >= 1.0)) usage("--ratio must be >= 1");

  auto read = pare::io::read_mesh(input);
  if (!read) {
    std::fprintf(stderr, "openmesh_baseline: %s\n", read.status().message().c_str());
    return 1;
  }
  const pare::Mesh mesh = std::move(read).value();
  const std::size_t tris_in = mesh.triangle_count();
  const std::size_t target = target_arg >= 0
                                 ? static_cast<std::size_t>(target_arg)
                                 : static_cast<std::size_t>(std::llround(static_cast<double>(tris_in) / ratio));

  const double process_peak_before_mb = peak_rss_mb();
  std::vector<double> seconds, cpu;
  double build_s = 0, rss_before_mb = 0, call_peak_mb = 0;
  bool scoped = true;
  std::size_t rejected = 0, collapses = 0;
  std::unique_ptr<OmMesh> held;
  for (int run = 0; run < runs; ++run) {
    held.reset();
    malloc_trim(0);
    held = std::make_unique<OmMesh>();
    OmMesh& om = *held;
    const auto b0 = std::chrono::steady_clock::now();
    rejected = build(mesh, om);
    build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
    if (run == 0) rss_before_mb = current_rss_mb();
    scoped = reset_peak_rss() && scoped;

    const double c0 = cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    {
      Decimater decimater(om);
      QuadricModule quadric;
      decimater.add(quadric);
      decimater.module(quadric).unset_max_err();  // priority only: the count decides
      if (!decimater.initialize()) {
        std::fprintf(stderr, "openmesh_baseline: the decimater did not initialize\n");
        return 1;
      }
      collapses = decimater.decimate_to_faces(0, target);
      om.garbage_collection();  // while the decimater still holds the status flags
    }
    const auto t1 = std::chrono::steady_clock::now();
    cpu.push_back(cpu_seconds() - c0);
    seconds.push_back(std::chrono::duration<double>(t1 - t0).count());
    call_peak_mb = std::max(call_peak_mb, peak_rss_mb());
  }
  std::sort(seconds.begin(), seconds.end());
  std::sort(cpu.begin(), cpu.end());
  const std::size_t n = seconds.size();
  const double median = n % 2 ? seconds[n / 2] : 0.5 * (seconds[n / 2 - 1] + seconds[n / 2]);
  const double cpu_median = n % 2 ? cpu[n / 2] : 0.5 * (cpu[n / 2 - 1] + cpu[n / 2]);
  const double peak_mb = std::max({process_peak_before_mb, call_peak_mb, peak_rss_mb()});

  const OmMesh& om = *held;
  // garbage_collection() removed the deleted faces; the status flags went with
  // the decimater, so nothing here may ask for them.
  const std::size_t tris_out = om.n_faces();

  if (!output.empty()) {
    // Compact: keep referenced vertices in OpenMesh's (post-collection) order.
    std::vector<pare::VertexIndex> remap(om.n_vertices(), pare::kInvalidVertex);
    pare::Mesh out;
    out.triangles.reserve(3 * tris_out);
    for (const auto fh : om.faces()) {
      for (const auto vh : om.fv_range(fh)) out.triangles.push_back(static_cast<pare::VertexIndex>(vh.idx()));
    }
    for (const pare::VertexIndex v : out.triangles) remap[v] = 0;
    pare::VertexIndex next = 0;
    for (std::size_t v = 0; v < remap.size(); ++v) {
      if (remap[v] == pare::kInvalidVertex) continue;
      remap[v] = next++;
      const auto& p = om.point(OmMesh::VertexHandle(static_cast<int>(v)));
      out.positions.insert(out.positions.end(), {p[0], p[1], p[2]});
    }
    for (pare::VertexIndex& v : out.triangles) v = remap[v];
    if (pare::Status st = pare::io::write_mesh(out, output); !st) {
      std::fprintf(stderr, "openmesh_baseline: %s\n", st.message().c_str());
      return 1;
    }
  }

  char call_peak_text[32] = "nan";
  if (scoped) std::snprintf(call_peak_text, sizeof call_peak_text, "%.1f", call_peak_mb);
  std::printf(
      "tool=openmesh setting=quadric,halfedge_collapse tris_in=%zu tris_out=%zu target_tris=%zu ratio=%.3f "
      "median_s=%.4f min_s=%.4f max_s=%.4f cpu_s=%.4f mtris_per_s=%.3f collapses=%zu faces_rejected=%zu "
      "build_s=%.4f rss_before_mb=%.1f peak_rss_mb=%.1f call_peak_rss_mb=%s\n",
      tris_in, tris_out, target, tris_out ? static_cast<double>(tris_in) / static_cast<double>(tris_out) : 0.0, median,
      seconds.front(), seconds.back(), cpu_median, static_cast<double>(tris_in) / median / 1e6, collapses, rejected,
      build_s, rss_before_mb, peak_mb, call_peak_text);
  return 0;
}
