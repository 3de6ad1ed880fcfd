#include "compare_command.h"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <thread>

#include "command_impl.h"
#include "option_checks.h"
#include "pare/io/mesh_io.h"
#include "pare/metrics/compare.h"
#include "pare/metrics/error_map.h"

namespace pare::cli {
namespace {

constexpr int kExitFailure = 1;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

struct CompareArgs {
  explicit CompareArgs(CLI::App& app);
  bool parsed() const;
  int run();

  CLI::App* sub = nullptr;
  std::string path_a, path_b;
  metrics::CompareOptions options;
  bool json = false;
  bool no_vertices = false;
  std::string error_map_path;
  double error_scale = 0;
};

CompareArgs::CompareArgs(CLI::App& app) {
  CompareArgs& a = *this;
  a.sub = app.add_subcommand("compare",
                             "Surface distance (Hausdorff, mean, RMS), normal deviation and topology of two meshes");
  CLI::App* s = a.sub;
  s->add_option("a", a.path_a, "First mesh (.ply, .stl, .obj)")->required();
  s->add_option("b", a.path_b, "Second mesh (.ply, .stl, .obj)")->required();
  s->add_flag("--json", a.json, "Print JSON instead of a table");
  s->add_option("--samples-per-triangle", a.options.samples_per_triangle,
                "Area samples per triangle of each surface (at least --min-samples in all)")
      ->check(number_check(0, std::numeric_limits<double>::infinity(), false))
      ->capture_default_str();
  s->add_option("--samples", a.options.total_samples,
                "Area samples per surface in total (overrides --samples-per-triangle; 0 = not set)")
      ->capture_default_str();
  s->add_option("--min-samples", a.options.min_samples, "Least number of area samples per surface")
      ->capture_default_str();
  s->add_flag("--no-vertices", a.no_vertices, "Do not add every vertex to the samples");
  s->add_option("--seed", a.options.seed, "Seed of the sample positions")->capture_default_str();
  s->add_option("--threads", a.options.threads, "Worker threads (0 = all cores); results do not depend on it")
      ->check(table_check(job_option("threads")))
      ->capture_default_str();
  s->add_option("--error-map", a.error_map_path,
                "Write B with each vertex's error (PLY property float distance, mm: its distance to A, or the "
                "largest distance of A's vertices nearest its triangles) and a colour ramp (blue 0 .. red at "
                "--error-scale); any output format, PLY keeps the distance")
      ->capture_default_str();
  s->add_option("--error-scale", a.error_scale, "Distance (mm) the ramp's red stands for (0 = the largest)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  s->footer(
      "Distances are in mesh units and as a percentage of the bounding-box diagonal of both meshes.\n"
      "A -> B: from samples on A (by area, plus every vertex) to the closest point of B's triangles.\n"
      "symmetric: the larger direction for Hausdorff and the normal p95, the average for the others.\n");
}

bool CompareArgs::parsed() const { return sub->parsed(); }

int CompareArgs::run() {
  CompareArgs& a = *this;
  metrics::CompareOptions options = a.options;
  options.include_vertices = !a.no_vertices;
  options.name_a = a.path_a;
  options.name_b = a.path_b;

  const auto t0 = std::chrono::steady_clock::now();
  std::optional<Result<Mesh>> mesh_a, mesh_b;
  // note: with more than one thread the two files are parsed at once (the readers are reentrant).
  if (options.threads == 1) {
    mesh_a.emplace(io::read_mesh(a.path_a));
    mesh_b.emplace(io::read_mesh(a.path_b));
  } else {
    std::thread reader([&] { mesh_b.emplace(io::read_mesh(a.path_b)); });
    mesh_a.emplace(io::read_mesh(a.path_a));
    reader.join();
  }
  for (const auto* m : {&*mesh_a, &*mesh_b}) {
    if (!*m) {
      spdlog::error("{}", m->status().message());
      return kExitFailure;
    }
  }
  const double t_read = seconds_since(t0);

  const auto t1 = std::chrono::steady_clock::now();
  auto result = metrics::compare_meshes(mesh_a->value(), mesh_b->value(), options);
  if (!result) {
    spdlog::error("{}", result.status().message());
    return kExitFailure;
  }
  spdlog::debug("compare: read {:.2f} s, measured {:.2f} s", t_read, seconds_since(t1));
  if (!a.error_map_path.empty()) {
    Result<metrics::ErrorMap> map = metrics::error_map(mesh_b->value(), mesh_a->value(), a.error_scale);
    Status written = map ? io::write_mesh(map->mesh, a.error_map_path) : map.status();
    if (!written) {
      spdlog::error("--error-map {}: {}", a.error_map_path, written.message());
      return kExitFailure;
    }
    spdlog::info("error map: {} (B's vertices: max {:.4g} mm, mean {:.4g} mm; red = {:.4g} mm)", a.error_map_path,
                 map->max_mm, map->mean_mm, map->scale_mm);
  }

  if (a.json) {
    std::printf("%s\n", metrics::compare_to_json(result.value(), a.path_a, a.path_b).c_str());
    return 0;
  }
  std::printf("A: %s (%zu triangles)\nB: %s (%zu triangles)\n\n%s", a.path_a.c_str(), mesh_a->value().triangle_count(),
              a.path_b.c_str(), mesh_b->value().triangle_count(), metrics::compare_to_text(result.value()).c_str());
  return 0;
}

template class Command<CompareArgs>;

}  // namespace pare::cli
