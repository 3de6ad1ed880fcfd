#include "commands.h"
#include "compare_command.h"

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "pare/io/mesh_io.h"
#include "pare/metrics/topology.h"
#include "pare/partition/pipeline.h"
#include "progress.h"

namespace pare::cli {
namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

// The table is printed from the presets themselves, so help cannot drift from the code.
std::string quality_table() {
  std::string t =
      "Quality levels (--quality; distances are fractions of the bounding-box diagonal):\n"
      "  level  distance  feature angle  aspect ratio  normal variation  iterations\n";
  for (int level = 1; level <= 5; ++level) {
    const engine::Parameters p = engine::quality_preset(level, 1.0);
    t += fmt::format("  {}      {:.4f}    {:<3g}deg         {:<14g}{:<3g}deg            {:<2}{}\n", level,
                     p.distance_to_plane, p.feature_angle, p.aspect_ratio, p.normal_variation, p.iterations,
                     level == 3 ? "   (default)" : "");
  }
  t +=
      "Explicit options override the level. With --ratio or --target-triangles the\n"
      "distance thresholds rise from --initial-error by --error-increment up to\n"
      "--max-error until the target is met; the report says whether it was.\n"
      "Vertex decimation never creates or moves a vertex, so per-vertex attributes\n"
      "(PLY colours and properties, OBJ texture coordinates and normals) pass through\n"
      "to the output exactly.\n";
  return t;
}

bool parse_size(const std::string& s, std::uint64_t& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || !(v >= 0)) return false;
  double mult = 1;
  const std::string suffix(end);
  if (suffix == "" || suffix == "B") mult = 1;
  else if (suffix == "K" || suffix == "KiB" || suffix == "k") mult = 1024.0;
  else if (suffix == "M" || suffix == "MiB") mult = 1024.0 * 1024;
  else if (suffix == "G" || suffix == "GiB") mult = 1024.0 * 1024 * 1024;
  else return false;
  out = std::uint64_t(v * mult);
  return true;
}

std::string human_bytes(std::uint64_t b) {
  char buf[32];
  if (b >= (1ull << 30)) std::snprintf(buf, sizeof buf, "%.2f GiB", double(b) / double(1ull << 30));
  else std::snprintf(buf, sizeof buf, "%.1f MiB", double(b) / double(1ull << 20));
  return buf;
}

struct DecimateArgs {
  partition::DecimateJob job;
  std::string report_path;
  std::string memory;
  bool ascii = false, big_endian = false, quiet = false, no_normal = false;
};

void add_decimate_options(CLI::App* app, DecimateArgs& a) {
  auto& s = a.job.spec;
  app->add_option("input", a.job.input, "Input mesh (.ply, .stl, .obj)")->required();
  app->add_option("-o,--output", a.job.output, "Output mesh; format by extension (.ply, .stl, .obj)")->required();
  app->add_option("--ratio", s.ratio, "Target: input/output triangle ratio, e.g. 8.5")->check(CLI::PositiveNumber);
  app->add_option("--target-triangles", s.target_triangles, "Target: output triangle count")
      ->check(CLI::PositiveNumber);
  app->add_option("--quality", s.quality, "OVERALL QUALITY LEVEL, 1 (coarsest) to 5 (finest)")
      ->check(CLI::Range(1, 5))
      ->capture_default_str();
  app->add_option("--distance-to-plane", s.distance_to_plane,
                  "DISTANCE TO PLANE in mm: SIMPLE vertices farther from their average plane stay "
                  "(default: from --quality)");
  app->add_option("--distance-to-edge", s.distance_to_edge,
                  "DISTANCE TO EDGE in mm: INTERIOR_EDGE/BOUNDARY vertices farther from their edge stay "
                  "(default: from --quality)");
  app->add_option("--feature-angle", s.feature_angle,
                  "FEATURE EDGE ANGLE in degrees: a dihedral angle above it is a feature edge "
                  "(default: from --quality)")
      ->check(CLI::Range(0.0, 180.0));
  app->add_option("--aspect-ratio", s.aspect_ratio,
                  "TRIANGLE ASPECT RATIO: splits worse than split length / min distance = this are refused "
                  "(default: from --quality)")
      ->check(CLI::PositiveNumber);
  app->add_option("--normal-variation", s.normal_variation,
                  "NORMAL VARIATION ANGLE in degrees: a vertex whose normal differs more from a neighbour's "
                  "stays (default: from --quality)")
      ->check(CLI::Range(0.0, 180.0));
  app->add_option("--iterations", s.iterations, "NUMBER OF ITERATIONS: sweeps over all vertices (default: from --quality)")
      ->check(CLI::PositiveNumber);
  app->add_flag("--no-normal-criterion", a.no_normal, "Turn off the normal variation test (Schroeder's original)");
  app->add_flag("--relative", s.relative, "Distances are fractions of the bounding-box diagonal, not mm");
  app->add_option("--initial-error", s.initial_error, "Target mode: first threshold in mm (default 0.0005 x diagonal)");
  app->add_option("--error-increment", s.error_increment, "Target mode: threshold step in mm (default 0.0005 x diagonal)");
  app->add_option("--max-error", s.max_error,
                  "Target mode: largest threshold in mm (default --distance-to-plane if given, else 0.05 x diagonal)");
  app->add_option("--threads", a.job.threads, "Worker threads (0 = all cores)")->capture_default_str();
  app->add_option("--memory", a.memory, "Memory budget, e.g. 1G or 512M: caps the chunk size (default: no limit)");
  app->add_option("--chunk-triangles", a.job.chunk_triangles,
                  "Triangles per spatial chunk (0 = one chunk; default: one chunk under 1M triangles, "
                  "else about eight chunks of 250k-2M, capped by --memory; never from --threads)");
  app->add_option("--temp-dir", a.job.temp_dir,
                  "Where chunks are spilled under --memory (default: $TMPDIR, else /tmp); removed when done");
  app->add_option("--report", a.report_path, "Write a JSON report to this file");
  app->add_flag("--measure", a.job.measure, "Measure the result against the input (Hausdorff, normals) in the report");
  app->add_flag("--ascii", a.ascii, "Write ASCII PLY/STL instead of binary");
  app->add_flag("--big-endian", a.big_endian, "Write binary big-endian PLY");
  app->add_flag("-q,--quiet", a.quiet, "No progress, only errors");
  app->footer(quality_table());
}

int run_decimate(DecimateArgs& a) {
  a.job.spec.normal_criterion = !a.no_normal;
  if (a.ascii) a.job.write.encoding = io::Encoding::Ascii;
  else if (a.big_endian) a.job.write.encoding = io::Encoding::BinaryBigEndian;
  if (!a.memory.empty() && !parse_size(a.memory, a.job.memory_bytes)) {
    spdlog::error("--memory: '{}' is not a size (e.g. 512M, 1G)", a.memory);
    return kExitUsage;
  }
  if (a.quiet) spdlog::set_level(spdlog::level::warn);
  ProgressLine line(a.quiet);
  auto result = partition::run_decimate(
      a.job, [&](std::string_view st, double f) { line(st, f); }, nullptr,
      [&](const ProgressCounts& c) { line.counts(c); });
  line.finish();
  if (!result) {
    spdlog::error("{}", result.status().message());
    return kExitFailure;
  }
  const partition::JobReport& r = result.value();
  if (!a.report_path.empty()) {
    if (Status s = io::write_file_atomically(a.report_path, partition::report_to_json(r) + "\n"); !s) {
      spdlog::error("{}", s.message());
      return kExitFailure;
    }
  }
  if (r.read_info.welded_vertices)
    spdlog::info("{}: welded {} STL corners into shared vertices", r.input, r.read_info.welded_vertices);
  spdlog::info("{}: {} -> {} triangles (ratio {:.2f}), {} chunk{}, {} thread{}, {:.2f} s, peak {}", r.output,
               r.input_triangles, r.output_triangles, r.ratio, r.chunks, r.chunks == 1 ? "" : "s", r.threads,
               r.threads == 1 ? "" : "s", r.seconds, human_bytes(r.peak_rss_bytes));
  if (!r.stats.target_met) {
    // Say what held the rest back, so the user knows which criterion to relax.
    const auto& k = r.stats.kept;
    spdlog::warn("target not met: stopped at a {:.4g} mm threshold; vertices kept by the normal test {}, "
                 "triangulation (aspect ratio, folds) {}, class (complex, corner) {}, distance {}, topology {}",
                 r.stats.final_threshold, k.normal, k.triangulation, k.classification, k.distance, k.topology);
  }
  if (r.measured)
    spdlog::info("error: Hausdorff {:.4g} mm ({:.3g}% of diagonal), mean {:.4g} mm, normals {:.2f} deg mean",
                 r.measurement.hausdorff, r.measurement.hausdorff_percent_of_diagonal, r.measurement.mean_distance,
                 r.measurement.normal_deviation_mean_deg);
  return 0;
}

int run_info(const std::string& path, bool json) {
  io::ReadInfo info;
  auto m = io::read_mesh(path, &info);
  if (!m) {
    spdlog::error("{}", m.status().message());
    return kExitFailure;
  }
  const Mesh& mesh = m.value();
  const metrics::TopologyStats t = metrics::analyze_topology(mesh);
  const Bounds b = compute_bounds(mesh.positions);
  nlohmann::ordered_json j;
  j["file"] = path;
  j["format"] = std::string(io::format_name(info.format));
  j["binary"] = info.binary;
  j["vertices"] = mesh.vertex_count();
  j["triangles"] = mesh.triangle_count();
  j["bounds_min"] = {b.min[0], b.min[1], b.min[2]};
  j["bounds_max"] = {b.max[0], b.max[1], b.max[2]};
  j["diagonal"] = b.diagonal();
  j["edges"] = t.edges;
  j["boundary_edges"] = t.boundary_edges;
  j["boundary_loops"] = t.boundary_loops;
  j["non_manifold_edges"] = t.non_manifold_edges;
  j["non_manifold_vertices"] = t.non_manifold_vertices;
  j["components"] = t.components;
  j["euler_characteristic"] = t.euler;
  j["degenerate_triangles"] = t.degenerate_triangles;
  j["duplicate_triangles"] = t.duplicate_triangles;
  j["unreferenced_vertices"] = t.unreferenced_vertices;
  if (info.welded_vertices) j["welded_vertices"] = info.welded_vertices;
  nlohmann::ordered_json attrs = nlohmann::ordered_json::array();
  for (const auto& a : mesh.attributes) attrs.push_back(a.name);
  j["attributes"] = attrs;
  if (json) {
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s (%s, %s)\n", path.c_str(), std::string(io::format_name(info.format)).c_str(),
              info.binary ? "binary" : "ascii");
  std::printf("  vertices              %zu\n", mesh.vertex_count());
  std::printf("  triangles             %zu\n", mesh.triangle_count());
  std::printf("  bounds                [%g, %g, %g] .. [%g, %g, %g]  (diagonal %g)\n", b.min[0], b.min[1], b.min[2],
              b.max[0], b.max[1], b.max[2], b.diagonal());
  std::printf("  edges                 %llu\n", (unsigned long long)t.edges);
  std::printf("  non-manifold edges    %llu\n", (unsigned long long)t.non_manifold_edges);
  std::printf("  non-manifold vertices %llu\n", (unsigned long long)t.non_manifold_vertices);
  std::printf("  boundary loops        %llu  (%llu boundary edges)\n", (unsigned long long)t.boundary_loops,
              (unsigned long long)t.boundary_edges);
  std::printf("  components            %llu\n", (unsigned long long)t.components);
  std::printf("  Euler characteristic  %lld\n", (long long)t.euler);
  if (t.degenerate_triangles || t.duplicate_triangles)
    std::printf("  degenerate / duplicate triangles  %llu / %llu\n", (unsigned long long)t.degenerate_triangles,
                (unsigned long long)t.duplicate_triangles);
  if (info.welded_vertices) std::printf("  welded STL corners    %zu\n", info.welded_vertices);
  for (const auto& a : mesh.attributes) std::printf("  attribute             %s\n", a.name.c_str());
  return 0;
}

}  // namespace

int run(int argc, char** argv) {
  CLI::App app{"pare: parallel, out-of-core mesh decimation (Schroeder vertex decimation with Keeve's normal criterion)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "pare 0.1.0");

  DecimateArgs dec;
  CLI::App* decimate = app.add_subcommand("decimate", "Decimate a mesh: pare decimate IN -o OUT --ratio 8.5");
  add_decimate_options(decimate, dec);

  std::string info_path;
  bool info_json = false;
  CLI::App* info = app.add_subcommand("info", "Counts, bounds and topology of a mesh file");
  info->add_option("file", info_path, "Mesh file")->required();
  info->add_flag("--json", info_json, "Print JSON");
  const CompareCommand compare(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitUsage;
  }
  if (decimate->parsed()) return run_decimate(dec);
  if (info->parsed()) return run_info(info_path, info_json);
  if (compare.parsed()) return compare.run();
  return kExitUsage;
}

}  // namespace pare::cli
