#include "demo_command.h"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "command_impl.h"
#include "extract_command.h"
#include "option_checks.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"
#include "pare/pipeline/job.h"
#include "progress.h"

namespace pare::cli {
namespace {

constexpr int kExitFailure = 1;
constexpr const char* kDefaultVolume = "/usr/share/mricron/templates/ch2.nii.gz";

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

struct DemoArgs {
  explicit DemoArgs(CLI::App& app);
  bool parsed() const;
  int run();

  CLI::App* sub = nullptr;
  std::string out_dir = "out";
  std::string volume = kDefaultVolume;
  std::string output;  // default: DIR/skin_8.5.drc
  extract::ExtractOptions options;
  double ratio = 8.5;
  int threads = 0;
  bool quiet = false;
};

DemoArgs::DemoArgs(CLI::App& app) {
  DemoArgs& a = *this;
  // The scalp of Colin27 (T1, 1 mm, 8-bit): skin and background part around 25.
  // The Gaussian sets how many noise tunnels join the skin to the skull under
  // it: at iso 25 on the native 1 mm grid, 0.7 mm gives 0.90M triangles of
  // Euler -682, 1.1 mm 0.74M of Euler -220, 1.2 mm 0.69M of Euler -112. 1.1 mm
  // keeps the README's size (0.7-1.1M triangles) with the fewest handles.
  a.options.iso = 25;
  a.options.smooth_sigma_mm = 1.1;
  a.options.largest_component = true;
  a.sub = app.add_subcommand("demo",
                             "The main job on a real MRI head: extract the skin, decimate it 8.5:1, measure, report");
  CLI::App* s = a.sub;
  s->add_option("--out", a.out_dir, "Directory for skin.ply, the result and its JSON report")->capture_default_str();
  s->add_option("-o,--output", a.output, "The decimated mesh (default DIR/skin_8.5.drc, Draco); format by extension");
  s->add_option("--volume", a.volume, "The head volume (NIfTI-1 or NRRD)")->capture_default_str();
  s->add_option("--iso", a.options.iso, "Isovalue of the skin")->capture_default_str();
  s->add_option("--smooth", a.options.smooth_sigma_mm, "Gaussian pre-smoothing in mm")
      ->check(table_check(job_option("smooth")))
      ->capture_default_str();
  s->add_option("--ratio", a.ratio, "Decimation ratio (input/output triangles)")
      ->check(table_check(job_option("ratio")))
      ->capture_default_str();
  s->add_option("--threads", a.threads, "Worker threads (0 = all cores)")
      ->check(table_check(job_option("threads")))
      ->capture_default_str();
  s->add_flag("-q,--quiet", a.quiet, "Only the report, no progress");
}

bool DemoArgs::parsed() const { return sub->parsed(); }

int DemoArgs::run() {
  DemoArgs& a = *this;
  const auto t_start = std::chrono::steady_clock::now();
  if (a.quiet) spdlog::set_level(spdlog::level::warn);
  if (!std::filesystem::exists(a.volume)) {
    spdlog::error(
        "{}: not found{}", a.volume,
        a.volume == kDefaultVolume ? " (Debian's mricron-data installs it: apt-get install mricron-data)" : "");
    return kExitFailure;
  }
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) {
    spdlog::error("{}: cannot create the directory: {}", a.out_dir, ec.message());
    return kExitFailure;
  }
  const std::string skin = (std::filesystem::path(a.out_dir) / "skin.ply").string();
  const std::string output = a.output.empty() ? (std::filesystem::path(a.out_dir) / "skin_8.5.drc").string() : a.output;
  const std::string report_path = std::filesystem::path(output).replace_extension(".json").string();

  ProgressLine line(a.quiet);
  auto progress = [&](std::string_view st, double f) { line(st, f); };
  extract::ExtractOptions options = a.options;
  options.threads = a.threads;
  auto extracted = pipeline::extract_volume(a.volume, options, progress);
  if (!extracted) {
    line.finish();
    spdlog::error("{}", extracted.status().message());
    return kExitFailure;
  }
  const pipeline::ExtractedSurface& e = extracted.value();
  if (!e.read_info.warnings.empty()) spdlog::warn("{}: {}", a.volume, e.read_info.warnings);
  const auto t_write = std::chrono::steady_clock::now();
  if (Status s = io::write_mesh(e.mesh, skin); !s) {
    line.finish();
    spdlog::error("{}", s.message());
    return kExitFailure;
  }
  const double seconds_write_skin = seconds_since(t_write);
  const auto topo_in = metrics::analyze_topology(e.mesh);

  pipeline::DecimateJob job;
  job.input = skin;
  job.output = output;
  job.spec.ratio = a.ratio;
  job.threads = a.threads;
  job.measure = true;
  auto result = pipeline::run_decimate(job, progress);
  line.finish();
  if (!result) {
    spdlog::error("{}", result.status().message());
    return kExitFailure;
  }
  const pipeline::JobReport& r = result.value();
  if (Status s = io::write_file_atomically(report_path, pipeline::report_to_json(r) + "\n"); !s) {
    spdlog::error("{}", s.message());
    return kExitFailure;
  }
  auto out_mesh = io::read_mesh(output);
  const auto topo_out = out_mesh ? metrics::analyze_topology(out_mesh.value()) : metrics::TopologyStats{};
  const double total = seconds_since(t_start);

  const double measure_s = r.seconds - r.seconds_read - r.seconds_decimate - r.seconds_write;
  std::printf("pare demo: %s\n", a.volume.c_str());
  std::printf("  volume        %llux%llux%llu voxels, %.3g x %.3g x %.3g mm\n", (unsigned long long)e.dims[0],
              (unsigned long long)e.dims[1], (unsigned long long)e.dims[2], e.spacing[0], e.spacing[1], e.spacing[2]);
  std::printf("  skin          iso %g, smoothing %g mm, largest of %llu components -> %s\n", options.iso,
              options.smooth_sigma_mm, (unsigned long long)e.stats.components, skin.c_str());
  std::printf("  triangles     %llu -> %llu (ratio %.2f%s)\n", (unsigned long long)r.input_triangles,
              (unsigned long long)r.output_triangles, r.ratio, r.stats.target_met ? "" : ", target not met");
  std::printf("  topology      Euler %lld -> %lld, boundary edges %llu -> %llu, non-manifold edges %llu -> %llu\n",
              (long long)topo_in.euler, (long long)topo_out.euler, (unsigned long long)topo_in.boundary_edges,
              (unsigned long long)topo_out.boundary_edges, (unsigned long long)topo_in.non_manifold_edges,
              (unsigned long long)topo_out.non_manifold_edges);
  if (r.measured)
    std::printf("  error         Hausdorff %.3f mm (%.3f%% of the diagonal), mean %.4f mm, RMS %.4f mm\n",
                r.measurement.hausdorff, r.measurement.hausdorff_percent_of_diagonal, r.measurement.mean_distance,
                r.measurement.rms_distance);
  std::printf(
      "  time          read volume %.2f s, extract %.2f s, write skin %.2f s, decimate job %.2f s "
      "(read %.2f, decimate %.2f, write %.2f, measure %.2f), total %.2f s\n",
      e.seconds_read, e.seconds_extract, seconds_write_skin, r.seconds, r.seconds_read, r.seconds_decimate,
      r.seconds_write, measure_s > 0 ? measure_s : 0.0, total);
  std::printf("  peak memory   %.1f MiB\n", double(pipeline::peak_rss_bytes()) / double(1 << 20));
  std::printf("  result        %s (report %s)\n", output.c_str(), report_path.c_str());
  return 0;
}

template class Command<DemoArgs>;

}  // namespace pare::cli
