#include "commands.h"
#include "client_commands.h"
#include "compare_command.h"
#include "demo_command.h"
#include "extract_command.h"
#include "serve_command.h"
#include "steps_command.h"
#include "volume_info.h"
#include "weld_command.h"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "pare/io/draco_io.h"
#include "pare/io/mesh_io.h"
#include "pare/io/volume_io.h"
#include "pare/metrics/topology.h"
#include "pare/pipeline/job.h"
#include "pare/pipeline/options.h"
#include "pare/pipeline/steps.h"
#include "progress.h"
#include "termination.h"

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
  t += "Explicit options override the level. With --ratio or --target-triangles the\n"
       "distance thresholds rise from --initial-error by --error-increment up to\n"
       "--max-error until the target is met; the report says whether it was.\n"
       "Vertex decimation never creates or moves a vertex, so per-vertex attributes\n"
       "(PLY colours and properties, OBJ texture coordinates and normals) pass through\n"
       "to the output exactly.\n";
  return t;
}

std::string human_bytes(std::uint64_t b) {
  char buf[32];
  if (b >= (1ull << 30))
    std::snprintf(buf, sizeof buf, "%.2f GiB", double(b) / double(1ull << 30));
  else
    std::snprintf(buf, sizeof buf, "%.1f MiB", double(b) / double(1ull << 20));
  return buf;
}

struct DecimateArgs {
  pipeline::DecimateJob job;
  std::string report_path;
  bool quiet = false, mpi = false;
};

// "[mm; default 3]"-style tail of an option's help, from the table.
std::string help_text(const pipeline::OptionInfo& o) {
  std::string h(o.help);
  std::string tail;
  if (!o.unit.empty() && o.unit != "bytes") tail += std::string(o.unit) + "; ";
  if (o.type == pipeline::OptionType::Number || o.type == pipeline::OptionType::Integer)
    tail += pipeline::option_range_text(o) + "; ";
  tail += "default: " + std::string(o.default_text);
  return h + " (" + tail + ")";
}

std::string type_label(pipeline::OptionType t) {
  switch (t) {
    case pipeline::OptionType::Number: return "FLOAT";
    case pipeline::OptionType::Integer: return "INT";
    case pipeline::OptionType::Size: return "SIZE";
    case pipeline::OptionType::Text: return "PATH";
    case pipeline::OptionType::Isovalue: return "ISO";
    case pipeline::OptionType::Flag: break;
  }
  return "";
}

// `pare decimate` and `pare partition` (which writes a chunk directory
// instead of a mesh) take the same options: the job's, from its one table
// (pare/pipeline/options.h), which also validates them, as the daemon does.
void add_decimate_options(CLI::App* app, DecimateArgs& a, bool with_output = true) {
  app->add_option("input", a.job.input,
                  "Input mesh (.ply, .stl, .obj, .drc, .pdrc, .glb) or volume (.nii, .nii.gz, "
                  ".nrrd, .nhdr)")
      ->required();
  if (with_output)
    app->add_option("-o,--output", a.job.output,
                    "Output mesh; format by extension (.ply, .stl, .obj, .drc Draco, .pdrc chunked Draco stream, "
                    ".glb glTF with Draco); '-' streams the chunked Draco form to standard output")
        ->required();
  for (const pipeline::OptionInfo& o : pipeline::job_options()) {
    const std::string name = "--" + std::string(o.name);
    // note: the callbacks outlive this loop; they hold the job and the
    // table's entry by pointer.
    pipeline::DecimateJob* job = &a.job;
    const pipeline::OptionInfo* info = &o;
    if (o.type == pipeline::OptionType::Flag) {
      app->add_flag_function(
          name, [job, info](std::int64_t) { (void)pipeline::set_option(*job, *info, "true"); }, help_text(o));
      continue;
    }
    app->add_option_function<std::string>(
           name, [job, info](const std::string& v) { (void)pipeline::set_option(*job, *info, v); }, help_text(o))
        ->check(CLI::Validator(
            [info](std::string& v) {
              const std::string wants = pipeline::check_option(*info, v);
              return wants.empty() ? wants : "'" + v + "' is not " + wants;
            },
            ""))
        ->type_name(type_label(o.type));
  }
  if (with_output)
    app->add_flag("--mpi", a.mpi,
                  "Run under mpirun: rank 0 partitions into --temp-dir (shared by the ranks), every rank "
                  "decimates tasks as it frees up, rank 0 stitches");
  app->add_option("--report", a.report_path, "Write a JSON report to this file");
  app->add_flag("-q,--quiet", a.quiet, "No progress, only errors");
  app->footer(quality_table());
}

void apply_quiet(const DecimateArgs& a) {
  if (a.quiet) spdlog::set_level(spdlog::level::warn);
}

// Bad usage that the options alone show, before any work (exit 2).
bool usage_ok(const DecimateArgs& a, bool with_output) {
  Status s = with_output ? pipeline::check_output_path(a.job.output) : Status::ok();
  if (s) s = pipeline::check_job(a.job);
  if (!s) spdlog::error("{}", s.message());
  return bool(s);
}

// A triangle soup (every triangle with its own corners) reads as a surface
// of isolated triangles: no vertex has a closed fan, so none can go.
// note: a welded closed surface has about half a vertex per triangle; two or
// more per triangle means the corners are hardly shared.
bool looks_unwelded(std::uint64_t vertices, std::uint64_t triangles) {
  return triangles > 0 && vertices >= 2 * triangles;
}

std::string weld_hint(const std::string& input, std::uint64_t vertices, std::uint64_t triangles) {
  return fmt::format(
      "{}: {} vertices for {} triangles: its triangles do not share their corners (a triangle soup), so no vertex "
      "can be decimated; `pare weld {} -o welded.ply` merges corners at the same position first",
      input, vertices, triangles, input);
}

int run_partition(DecimateArgs& a, const std::string& dir) {
  apply_quiet(a);
  if (!usage_ok(a, false)) return kExitUsage;
  ProgressLine line(a.quiet);
  auto r = pipeline::partition_step(a.job, dir, [&](std::string_view st, double f) { line(st, f); });
  line.finish();
  if (!r) {
    spdlog::error("{}", r.status().message());
    return kExitFailure;
  }
  spdlog::info("{}: {} triangles in {} chunks, {} task{} (run `pare decimate-chunk {} --task K` for K = 0..{})", dir,
               r.value().triangles, r.value().chunks, r.value().tasks, r.value().tasks == 1 ? "" : "s", dir,
               r.value().tasks - 1);
  return 0;
}

int run_decimate(DecimateArgs& a) {
  apply_quiet(a);
  if (!usage_ok(a, true)) return kExitUsage;
  if (a.mpi) return run_mpi_decimate(a.job, a.report_path);
  ProgressLine line(a.quiet);
  auto result = pipeline::run_decimate(
      a.job, [&](std::string_view st, double f) { line(st, f); }, nullptr,
      [&](const ProgressCounts& c) { line.counts(c); });
  line.finish();
  if (!result) {
    spdlog::error("{}", result.status().message());
    return kExitFailure;
  }
  const pipeline::JobReport& r = result.value();
  if (!a.report_path.empty()) {
    if (Status s = io::write_file_atomically(a.report_path, pipeline::report_to_json(r) + "\n"); !s) {
      spdlog::error("{}", s.message());
      return kExitFailure;
    }
  }
  if (r.read_info.welded_vertices)
    spdlog::info("{}: welded {} STL corners into shared vertices", r.input, r.read_info.welded_vertices);
  spdlog::info("{}: {} -> {} triangles (ratio {:.2f}), {} chunk{}, {} thread{}, {:.2f} s, peak {}", r.output,
               r.input_triangles, r.output_triangles, r.ratio, r.chunks, r.chunks == 1 ? "" : "s", r.threads,
               r.threads == 1 ? "" : "s", r.seconds, human_bytes(r.peak_rss_bytes));
  if (r.temp_disk_bytes)
    spdlog::info("{}: spilled {} to --temp-dir (removed)", r.output, human_bytes(r.temp_disk_bytes));
  const std::uint64_t target = a.job.spec.target_triangles;
  if (target > 0 && target >= r.input_triangles)
    spdlog::warn("--target-triangles {} is not below the input's {} triangles: nothing was removed", target,
                 r.input_triangles);
  if (looks_unwelded(r.input_vertices, r.input_triangles))
    spdlog::warn("{}", weld_hint(r.input, r.input_vertices, r.input_triangles));
  if (!r.stats.target_met) {
    // Say what held the rest back, so the user knows which criterion to relax.
    const auto& k = r.stats.kept;
    spdlog::warn(
        "target not met: stopped at a {:.4g} mm threshold; vertices kept by the normal test {}, "
        "triangulation (aspect ratio, folds) {}, class (complex, corner) {}, distance {}, topology {}",
        r.stats.final_threshold, k.normal, k.triangulation, k.classification, k.distance, k.topology);
  }
  if (r.measured) {
    const pipeline::Measurement& m = r.measurement;
    spdlog::info("error{}: Hausdorff {:.4g} mm ({:.3g}% of diagonal), mean {:.4g} mm, normals {:.2f} deg mean",
                 m.decoded ? " of the output as written (decoded)" : "", m.hausdorff, m.hausdorff_percent_of_diagonal,
                 m.mean_distance, m.normal_deviation_mean_deg);
    if (m.decoded)
      spdlog::info("{}: quantized to {} bits, a position moved by at most {:.4g} mm", r.output, m.quantization_bits,
                   m.quantization_error_mm);
    if (m.zero_area_triangles)
      spdlog::warn("{}: {} of {} triangles ({:.1f}%) have no area{}", r.output, m.zero_area_triangles,
                   m.measured_triangles, 100.0 * double(m.zero_area_triangles) / double(m.measured_triangles),
                   m.decoded ? fmt::format(" once decoded, {} before encoding (quantization put corners on one grid "
                                           "point; --quantization adds bits)",
                                           m.zero_area_before_encoding)
                             : std::string());
  }
  return 0;
}

// The chunk table of a chunked Draco stream (by extension), read even when a
// damaged chunk stops the full read, so `pare info` shows what is still usable.
std::optional<io::DracoStreamTable> draco_table(const std::string& path) {
  if (io::format_from_path(path) != io::Format::DracoStream) return std::nullopt;
  auto t = io::read_draco_stream_table(path);
  if (!t) return std::nullopt;
  return std::move(t.value());
}

std::string count_text(std::uint64_t n) { return n == io::kUnknownCount ? "unknown" : std::to_string(n); }

void print_chunk_table(const io::DracoStreamTable& t) {
  const io::DracoStreamHeader& h = t.header;
  std::printf("  stream                version %u, %llu bytes, quantization %d bits (step %g), compression %d\n",
              h.version, (unsigned long long)t.stream_bytes, h.grid.bits, h.grid.step(), h.compression_level);
  std::printf("  grid                  origin [%g, %g, %g], range %g\n", h.grid.origin[0], h.grid.origin[1],
              h.grid.origin[2], h.grid.range);
  std::printf("  declared              %s chunks, %s vertices, %s triangles\n", count_text(h.chunk_count).c_str(),
              count_text(h.vertex_count).c_str(), count_text(h.triangle_count).c_str());
  std::printf("  chunk  offset        draco bytes  vertices  triangles  bounds\n");
  for (const io::DracoChunkEntry& c : t.chunks)
    std::printf("  %5u  %-12llu  %-11llu  %-8u  %-9u  [%g, %g, %g] .. [%g, %g, %g]\n", c.index,
                (unsigned long long)c.offset, (unsigned long long)c.draco_bytes, c.vertices, c.triangles,
                c.bounds.min[0], c.bounds.min[1], c.bounds.min[2], c.bounds.max[0], c.bounds.max[1], c.bounds.max[2]);
  if (!t.complete) std::printf("  incomplete: %s\n", t.error.message().c_str());
}

nlohmann::ordered_json chunk_table_json(const io::DracoStreamTable& t) {
  nlohmann::ordered_json j;
  j["quantization_bits"] = t.header.grid.bits;
  j["quantization_step"] = t.header.grid.step();
  j["grid_origin"] = {t.header.grid.origin[0], t.header.grid.origin[1], t.header.grid.origin[2]};
  j["grid_range"] = t.header.grid.range;
  j["compression_level"] = t.header.compression_level;
  j["complete"] = t.complete;
  if (!t.complete) j["error"] = t.error.message();
  nlohmann::ordered_json chunks = nlohmann::ordered_json::array();
  for (const io::DracoChunkEntry& c : t.chunks)
    chunks.push_back({{"index", c.index},
                      {"offset", c.offset},
                      {"draco_bytes", c.draco_bytes},
                      {"vertices", c.vertices},
                      {"triangles", c.triangles},
                      {"bounds_min", {c.bounds.min[0], c.bounds.min[1], c.bounds.min[2]}},
                      {"bounds_max", {c.bounds.max[0], c.bounds.max[1], c.bounds.max[2]}}});
  j["chunks"] = chunks;
  return j;
}

int run_info(const std::string& path, bool json, const std::string& series) {
  if (io::is_volume_path(path)) return run_volume_info(path, json, series);
  io::ReadInfo info;
  const std::optional<io::DracoStreamTable> table = draco_table(path);
  auto m = io::read_mesh(path, &info);
  if (!m) {
    if (table && !json) {
      std::printf("%s (chunked Draco stream, unreadable as a whole)\n", path.c_str());
      print_chunk_table(*table);
    }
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
  const bool soup = looks_unwelded(mesh.vertex_count(), mesh.triangle_count());
  j["triangle_soup"] = soup;
  nlohmann::ordered_json attrs = nlohmann::ordered_json::array();
  for (const auto& a : mesh.attributes) attrs.push_back(a.name);
  j["attributes"] = attrs;
  if (table) j["stream"] = chunk_table_json(*table);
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
  if (t.degenerate_triangles) {
    const bool draco = io::is_draco(info.format);
    std::printf(
        "  note                  %llu of %zu triangles (%.1f%%) have no area%s\n",
        (unsigned long long)t.degenerate_triangles, mesh.triangle_count(),
        100.0 * double(t.degenerate_triangles) / double(mesh.triangle_count()),
        draco ? " (in a Draco file mostly quantization's doing: two corners on one grid point; --quantization adds bits)"
              : "");
  }
  if (soup)
    std::printf("  note                  %s\n", weld_hint(path, mesh.vertex_count(), mesh.triangle_count()).c_str());
  if (info.welded_vertices) std::printf("  welded STL corners    %zu\n", info.welded_vertices);
  for (const auto& a : mesh.attributes) std::printf("  attribute             %s\n", a.name.c_str());
  if (table) print_chunk_table(*table);
  return 0;
}

}  // namespace

int run(int argc, char** argv) {
  CLI::App app{
      "pare: parallel, out-of-core mesh decimation (Schroeder vertex decimation with Keeve's normal criterion)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "pare 0.1.0");

  DecimateArgs dec;
  CLI::App* decimate = app.add_subcommand("decimate", "Decimate a mesh: pare decimate IN -o OUT --ratio 8.5");
  add_decimate_options(decimate, dec);

  DecimateArgs part;
  std::string part_dir;
  CLI::App* partition_cmd = app.add_subcommand(
      "partition", "Step 1 of 3 for a cluster: read and cut a mesh into a chunk directory (docs/steps.md)");
  add_decimate_options(partition_cmd, part, false);
  partition_cmd->add_option("--out", part_dir, "The chunk directory to write (shared by the later steps)")->required();
  const StepsCommands steps(app);

  std::string info_path, info_series;
  bool info_json = false;
  CLI::App* info = app.add_subcommand(
      "info",
      "Counts, bounds and topology of a mesh file; grid, placement, units, histogram and isovalues to try of a volume");
  info->add_option("file", info_path, "Mesh file, volume, DICOM folder or DICOMDIR")->required();
  info->add_option("--series", info_series, "DICOM folder: the SeriesInstanceUID to describe");
  info->add_flag("--json", info_json, "Print JSON");
  const CompareCommand compare(app);
  const ExtractCommand extract(app);
  const DemoCommand demo(app);
  const ServeCommand serve(app);
  const ClientCommands client(app);
  const WeldCommand weld(app);

  // note: CLI11 reads an unknown first word as a stray positional and says
  // only "A subcommand is required".
  if (argc > 1 && argv[1][0] != '-') {
    std::string names;
    bool known = false;
    for (const CLI::App* s : app.get_subcommands([](CLI::App*) { return true; })) {
      known = known || s->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + s->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "pare: '%s' is not a command; the commands are: %s (pare --help)\n", argv[1], names.c_str());
      return kExitUsage;
    }
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitUsage;
  }
  // The daemon takes SIGTERM itself (it re-queues its running jobs).
  if (!serve.parsed()) remove_temporaries_on_termination();
  if (decimate->parsed()) return run_decimate(dec);
  if (partition_cmd->parsed()) return run_partition(part, part_dir);
  if (steps.parsed()) return steps.run();
  if (info->parsed()) return run_info(info_path, info_json, info_series);
  if (compare.parsed()) return compare.run();
  if (extract.parsed()) return extract.run();
  if (demo.parsed()) return demo.run();
  if (serve.parsed()) return serve.run();
  if (client.parsed()) return client.run();
  if (weld.parsed()) return weld.run();
  return kExitUsage;
}

}  // namespace pare::cli
