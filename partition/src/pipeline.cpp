#include "pare/partition/pipeline.h"

#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "chunks.h"
#include "pare/extract/extract.h"
#include "pare/io/draco_io.h"
#include "pare/io/mesh_stream.h"
#include "pare/io/volume_io.h"
#include "stages.h"
#include "store.h"
#include "pare/metrics/compare.h"
#include "pare/metrics/topology.h"
#include "pare/core/errno_text.h"

namespace pare::partition {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Chunk size: an explicit --chunk-triangles wins (0: one chunk). Otherwise a
// mesh under a million triangles is one chunk and a larger one gets about
// eight, 250k to 2M triangles each; a memory budget caps the chunk so that a
// few chunks in flight (~100 engine bytes per triangle) take a quarter of it.
// note: never from the thread count: the plan decides the output bytes, and
// they must not change with --threads.
std::uint64_t chunk_size(const DecimateJob& job, std::uint64_t triangles) {
  if (job.chunk_triangles >= 0) return std::uint64_t(job.chunk_triangles);
  constexpr std::uint64_t kOneChunkBelow = 1'000'000;
  constexpr std::uint64_t kInFlight = 4;
  std::uint64_t size = 0;
  if (triangles >= kOneChunkBelow) size = std::clamp<std::uint64_t>(triangles / 8, 250'000, 2'000'000);
  if (job.memory_bytes > 0) {
    const std::uint64_t cap = std::max<std::uint64_t>(50'000, job.memory_bytes / 4 / kInFlight / 100);
    if (size == 0 || size > cap) size = triangles > cap ? cap : 0;
  }
  return size;
}

// Where spill files go: --temp-dir, else $TMPDIR, else /tmp.
std::string temp_dir(const DecimateJob& job) {
  if (!job.temp_dir.empty()) return job.temp_dir;
  const char* t = std::getenv("TMPDIR");
  return t && *t ? std::string(t) : std::string("/tmp");
}

// Target mode under a memory budget: how many input triangles' chunks may
// climb the schedule together. What stays in memory throughout (positions,
// attributes, per-vertex error and locks, and the chunks' results, ~4 bytes
// per input triangle) comes off the budget first; the engine takes about
// 100 bytes per triangle. No budget: all chunks in one wave.
std::uint64_t wave_size(const DecimateJob& job, const Mesh& vertices, std::uint64_t triangles,
                        std::uint64_t chunk_tris) {
  if (job.memory_bytes == 0 || chunk_tris == 0) return 0;
  std::uint64_t per_vertex = 12 + 4 + 1;
  for (const VertexAttribute& a : vertices.attributes) per_vertex += a.stride();
  const std::uint64_t fixed = per_vertex * vertices.vertex_count() + 4 * triangles;
  constexpr std::uint64_t kEngineBytesPerTriangle = 100;
  const std::uint64_t room = job.memory_bytes > fixed ? (job.memory_bytes - fixed) / kEngineBytesPerTriangle : 0;
  return std::max(room, chunk_tris);
}

PassReport pass_report(const ChunkPassStats& s) {
  PassReport p;
  p.chunks = s.chunks;
  p.locked_vertices = s.locked_vertices;
  p.triangles_in = s.triangles_in;
  p.triangles_out = s.triangles_out;
  p.final_threshold = s.max_final_threshold;
  return p;
}

std::uint64_t peak_rss_bytes() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::strtoull(line.c_str() + 6, nullptr, 10) * 1024;
  return 0;
}

namespace {

extract::ExtractOptions extract_options(const DecimateJob& job) {
  extract::ExtractOptions o;
  o.iso = *job.iso;
  o.smooth_sigma_mm = job.smooth_sigma_mm;
  o.largest_component = job.largest_component;
  o.threads = job.threads;
  return o;
}

// Collects the vertices in memory (the pipeline holds them anyway) and
// spools the triangles to a temporary file as the slabs come, so a volume's
// surface is never in memory as a whole.
class SpoolSink final : public extract::SurfaceSink {
 public:
  explicit SpoolSink(std::FILE* f) : f_(f) {}
  Status add_vertices(VertexIndex, std::span<const float> xyz) override {
    positions.insert(positions.end(), xyz.begin(), xyz.end());
    return Status::ok();
  }
  Status add_triangles(std::span<const VertexIndex> abc) override {
    if (std::fwrite(abc.data(), sizeof(VertexIndex), abc.size(), f_) != abc.size())
      return Status(ErrorCode::IoError, "extracted surface spool: write failed: " + errno_text(errno));
    triangles += abc.size() / 3;
    return Status::ok();
  }
  std::vector<float> positions;
  std::uint64_t triangles = 0;

 private:
  std::FILE* f_;
};

}  // namespace

Result<Mesh> extract_volume_mesh(const DecimateJob& job, const ProgressFn& progress, const CancelToken* cancel) {
  PARE_ASSIGN_OR_RETURN(Volume v, io::read_volume(job.input));
  return extract::extract_mesh(v, extract_options(job), nullptr, progress, cancel);
}

Status stream_volume(const DecimateJob& job, const io::MeshStreamSink& sink, const ProgressFn& progress,
                     const CancelToken* cancel) {
  if (!job.iso) return Status(ErrorCode::InvalidArgument, job.input + ": a volume needs an isovalue (--iso)");
  if (job.largest_component) {
    // Components are a property of the whole surface: in memory.
    Result<Mesh> m = extract_volume_mesh(job, progress, cancel);
    if (!m) return m.status();
    std::vector<VertexIndex> tris = std::move(m.value().triangles);
    m.value().triangles = {};
    PARE_RETURN_IF_ERROR(sink.vertices(m.value()));
    return sink.triangles(tris);
  }
  PARE_ASSIGN_OR_RETURN(Volume v, io::read_volume(job.input));
  std::FILE* f = std::tmpfile();
  if (!f) return Status(ErrorCode::IoError, "cannot make a temporary file: " + errno_text(errno));
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  SpoolSink spool(f);
  PARE_RETURN_IF_ERROR(extract::extract_surface(v, extract_options(job), spool, progress, cancel));
  v = Volume{};
  Mesh vertices;
  vertices.positions = std::move(spool.positions);
  PARE_RETURN_IF_ERROR(sink.vertices(vertices));
  if (std::fflush(f) != 0 || std::fseek(f, 0, SEEK_SET) != 0)
    return Status(ErrorCode::IoError, "extracted surface spool: " + errno_text(errno));
  std::vector<VertexIndex> block(3 * std::max<std::size_t>(1, sink.block_triangles));
  for (std::uint64_t left = spool.triangles; left > 0;) {
    const std::size_t n = std::size_t(std::min<std::uint64_t>(left, block.size() / 3));
    if (std::fread(block.data(), 3 * sizeof(VertexIndex), n, f) != n)
      return Status(ErrorCode::IoError, "extracted surface spool: read failed");
    PARE_RETURN_IF_ERROR(sink.triangles(std::span<const VertexIndex>(block.data(), 3 * n)));
    left -= n;
  }
  return Status::ok();
}

Result<Partitioned> read_and_partition(const DecimateJob& job, bool spill, const ProgressFn& progress,
                                       const CancelToken* cancel) {
  // Read, plan and partition in one go: the vertices arrive first and decide
  // the chunks; the triangles then stream into them (spilled to disk under a
  // memory budget), so the whole input is never in memory at once.
  Partitioned p;
  if (progress) progress("read", 0);
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<Partitioner> partitioner;
  io::MeshStreamSink sink;
  sink.vertices = [&](Mesh& v) -> Status {
    p.vertices = std::move(v);
    // note: the plan is made before the triangles are read, so it counts
    // them as a closed surface has them: two per vertex.
    const std::uint64_t estimate = 2 * std::uint64_t(p.vertices.vertex_count());
    p.chunk_triangles = chunk_size(job, estimate);
    p.tree = plan_tree(p.vertices.positions,
                       p.chunk_triangles == 0 || estimate <= p.chunk_triangles ? 0 : p.chunk_triangles / 2, false);
    if (p.tree.chunk_count <= 1) p.chunk_triangles = 0;
    if (spill && p.tree.chunk_count > 1) {
      Result<std::unique_ptr<TriangleStore>> d = disk_store(p.tree.chunk_count, temp_dir(job));
      if (!d) return d.status();
      p.store = std::move(d.value());
    } else {
      p.store = memory_store(p.tree.chunk_count);
    }
    partitioner.emplace(p.tree, p.vertices.positions, *p.store);
    return Status::ok();
  };
  sink.triangles = [&](std::span<const VertexIndex> t) -> Status {
    if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");
    return partitioner->add(t);
  };
  if (progress) sink.progress = [&](double f) { progress("read", f); };
  if (io::is_volume_path(job.input)) {
    PARE_RETURN_IF_ERROR(stream_volume(job, sink, progress, cancel));
  } else if (Status s = io::stream_mesh(job.input, sink, &p.read_info); !s) {
    return s;
  }
  PARE_RETURN_IF_ERROR(p.store->seal());
  p.locked = partitioner->take_shared();
  p.triangles = partitioner->triangles();
  p.seconds = since(t0);
  return p;
}

// Pass 1 aims above the target by the seams' share of the surplus (the
// locked fraction of the vertices), which only the second pass can remove.
std::uint64_t first_pass_target(std::uint64_t target, std::uint64_t triangles, const Partitioned& p) {
  if (target == 0 || p.tree.chunk_count <= 1 || triangles <= target) return target;
  std::uint64_t n_locked = 0;
  for (std::uint8_t l : p.locked) n_locked += l;
  const std::uint64_t excess = triangles - target;
  const double free_share = 1.0 - double(n_locked) / double(std::max<std::size_t>(1, p.vertices.vertex_count()));
  return triangles - std::uint64_t(double(excess) * free_share);
}

std::uint64_t first_pass_waves(const DecimateJob& job, const Partitioned& p) {
  if (job.wave_triangles >= 0) return std::uint64_t(job.wave_triangles);
  return wave_size(job, p.vertices, p.triangles, p.chunk_triangles);
}

// Appends finished seam-pass chunks in order, each cut into the stream's
// usual records (at most 100k triangles, encoded in parallel), with the
// pass's input vertex indices as ids. A chunk left empty adds nothing.
Status write_stream_chunks(const Mesh& mesh, std::span<const ChunkResult> done, io::DracoStreamWriter& writer,
                           int threads) {
  tbb::task_arena arena(std::max(1, threads));
  Status status = Status::ok();
  for (const ChunkResult& c : done) {
    if (c.triangles.empty()) continue;
    const Mesh chunk = sub_mesh(mesh, c.kept, c.triangles);
    arena.execute([&] { status = io::write_draco_stream(chunk, writer, 0, c.kept); });
    if (!status) return status;
  }
  return status;
}

void start_report(JobReport& r, const DecimateJob& job) {
  r.input = job.input;
  r.output = job.output;
  r.threads = job.threads > 0 ? job.threads : int(std::max(1u, std::thread::hardware_concurrency()));
}

Status finish_job(JobReport& r, const DecimateJob& job, Mesh& mesh, std::vector<float>& error,
                  const ChunkPassStats& first, std::uint32_t chunks1, std::uint64_t chunk_tris,
                  std::chrono::steady_clock::time_point t_decimate, std::chrono::steady_clock::time_point t_start,
                  const ProgressFn& progress, const CancelToken* cancel, const ProgressCountsFn& counts) {
  r.stats = first.engine;
  r.passes.push_back(pass_report(first));
  const std::uint64_t target = r.parameters.target_triangles;

  // Pass 2: chunks cut elsewhere, so the first pass's seams lie inside them
  // and go down to the density around them (docs/pipeline.md). Its input is
  // the first pass's output, so it is held in memory.
  // A chunked Draco stream is written as the seam pass finishes each chunk
  // (docs/draco.md), so a reader can draw while the job runs; its ids are the
  // seam pass's input vertex indices, whose order the stitched mesh keeps.
  // With a one-chunk seam pass there is nothing to overlap: write_mesh then
  // cuts the finished mesh into the stream's usual chunks.
  std::optional<io::DracoStreamWriter> stream;
  const ChunkPlan plan2 = chunks1 > 1 ? plan_chunks(mesh, chunk_tris, true) : ChunkPlan{};
  if (plan2.chunk_count > 1 && io::format_from_path(job.output) == io::Format::DracoStream) {
    io::DracoStreamOptions o;
    o.bounds = compute_bounds(mesh.positions);  // decimation only removes vertices
    o.quantization_bits = job.write.quantization_bits;
    o.compression_level = job.write.compression_level;
    stream.emplace();
    PARE_RETURN_IF_ERROR(job.output == "-" ? stream->open_fd(1, o) : stream->open(job.output, o));
  }
  if (chunks1 > 1) {
    ChunkPass seam_pass;
    if (stream)
      seam_pass.on_final = [&](std::span<const ChunkResult> done) {
        return write_stream_chunks(mesh, done, *stream, r.threads);
      };
    seam_pass.threads = r.threads;
    seam_pass.target_triangles = target;
    seam_pass.wave_triangles = job.wave_triangles >= 0 ? std::uint64_t(job.wave_triangles)
                                                       : wave_size(job, mesh, mesh.triangle_count(), chunk_tris);
    if (counts)
      seam_pass.on_counts = [&](std::uint64_t done, std::uint64_t now) {
        counts({2, done, plan2.chunk_count, r.input_triangles, now});
      };
    const ProgressFn pass2 = progress ? ProgressFn([&](std::string_view, double f) {
      progress("decimate", 0.8 + 0.2 * f);
    }) : ProgressFn{};
    Result<ChunkPassStats> pass_result =
        decimate_chunks(mesh, error, plan2, r.parameters, r.diagonal, seam_pass, pass2, cancel);
    if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");
    if (!pass_result) return pass_result.status();
    const ChunkPassStats& second = pass_result.value();
    // Classes are counted before the first sweep, so only the first pass's
    // count; why the survivors stayed is the last pass's to say.
    engine::Stats later = second.engine;
    later.initial_classes = {};
    add_stats(r.stats, later);
    r.stats.kept = second.engine.kept;
    r.stats.target_met = target == 0 || mesh.triangle_count() <= target;
    r.passes.push_back(pass_report(second));
  }
  r.seconds_decimate = since(t_decimate);

  r.output_triangles = mesh.triangle_count();
  r.output_vertices = mesh.vertex_count();
  r.ratio = r.output_triangles ? double(r.input_triangles) / double(r.output_triangles) : 0.0;

  if (progress) progress("write", 0);
  const auto t0 = std::chrono::steady_clock::now();
  PARE_RETURN_IF_ERROR(stream ? stream->finish() : io::write_mesh(mesh, job.output, job.write));
  r.seconds_write = since(t0);  // a stream's chunks were encoded and written during the seam pass

  // note: an empty output has no surface to measure; the report says measured: false.
  if (job.measure && mesh.triangle_count() > 0) {
    if (progress) progress("measure", 0);
    // The comparison needs the whole input surface: read it again rather than
    // hold a copy through the decimation.
    PARE_ASSIGN_OR_RETURN(Mesh again, io::is_volume_path(job.input) ? extract_volume_mesh(job, {}, cancel) : io::read_mesh(job.input));
    const Mesh& original = again;
    metrics::CompareOptions options;
    options.threads = r.threads;
    options.name_a = job.input;
    options.name_b = job.output;
    PARE_ASSIGN_OR_RETURN(metrics::CompareResult c, metrics::compare_meshes(original, mesh, options));
    const metrics::CompareResult& m = c;
    r.measured = true;
    r.measurement.hausdorff = m.hausdorff.symmetric;
    r.measurement.mean_distance = m.mean_distance.symmetric;
    r.measurement.rms_distance = m.rms_distance.symmetric;
    r.measurement.hausdorff_percent_of_diagonal = m.hausdorff_percent.symmetric;
    r.measurement.normal_deviation_mean_deg = m.normal_deviation_mean_deg.symmetric;
    r.measurement.normal_deviation_p95_deg = m.normal_deviation_p95_deg.symmetric;
    r.measurement.json = metrics::compare_to_json(m);
  }
  r.seconds = since(t_start);
  r.peak_rss_bytes = peak_rss_bytes();
  return Status::ok();
}

Result<JobReport> run_decimate(const DecimateJob& job, const ProgressFn& progress, const CancelToken* cancel,
                               const ProgressCountsFn& counts) {
  const auto t_start = std::chrono::steady_clock::now();
  JobReport r;
  start_report(r, job);
  PARE_ASSIGN_OR_RETURN(Partitioned pr, read_and_partition(job, job.memory_bytes > 0, progress, cancel));
  Partitioned& p = pr;
  r.read_info = p.read_info;
  r.seconds_read = p.seconds;
  r.input_triangles = p.triangles;
  r.input_vertices = p.vertices.vertex_count();
  if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");
  r.diagonal = compute_bounds(p.vertices.positions).diagonal();
  r.parameters = engine::resolve(job.spec, r.diagonal, r.input_triangles);

  const auto t0 = std::chrono::steady_clock::now();
  std::vector<float> error;
  r.chunks = p.tree.chunk_count;
  r.chunk_triangles = p.chunk_triangles;
  ChunkPass pass;
  pass.threads = r.threads;
  pass.wave_triangles = first_pass_waves(job, p);
  pass.target_triangles = first_pass_target(r.parameters.target_triangles, r.input_triangles, p);
  const std::uint32_t chunks1 = p.tree.chunk_count;
  if (counts)
    pass.on_counts = [&](std::uint64_t done, std::uint64_t now) {
      counts({1, done, chunks1, r.input_triangles, now});
    };
  const ProgressFn pass1 = progress ? ProgressFn([&](std::string_view, double f) {
    progress("decimate", chunks1 > 1 ? 0.8 * f : f);
  }) : ProgressFn{};
  Mesh mesh = std::move(p.vertices);
  Result<ChunkPassStats> first =
      decimate_stored(mesh, error, *p.store, p.locked, r.parameters, r.diagonal, pass, pass1, cancel);
  p.store.reset();  // removes the spill files
  p.locked = {};
  if (!first) return first.status();
  if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");
  if (Status s = finish_job(r, job, mesh, error, first.value(), chunks1, p.chunk_triangles, t0, t_start, progress,
                            cancel, counts);
      !s)
    return s;
  return r;
}

std::string report_to_json(const JobReport& r) {
  using nlohmann::ordered_json;
  ordered_json j;
  j["input"] = r.input;
  j["output"] = r.output;
  j["input_triangles"] = r.input_triangles;
  j["output_triangles"] = r.output_triangles;
  j["input_vertices"] = r.input_vertices;
  j["output_vertices"] = r.output_vertices;
  j["ratio"] = r.ratio;
  j["target_met"] = r.stats.target_met;
  j["seconds"] = r.seconds;
  j["seconds_read"] = r.seconds_read;
  j["seconds_decimate"] = r.seconds_decimate;
  j["seconds_write"] = r.seconds_write;
  j["peak_rss_bytes"] = r.peak_rss_bytes;
  j["threads"] = r.threads;
  j["chunks"] = r.chunks;
  j["chunk_triangles"] = r.chunk_triangles;
  const engine::Parameters& p = r.parameters;
  ordered_json params;
  params["distance_to_plane_mm"] = p.distance_to_plane;
  params["distance_to_edge_mm"] = p.distance_to_edge;
  params["feature_angle_deg"] = p.feature_angle;
  params["aspect_ratio"] = p.aspect_ratio;
  params["normal_variation_deg"] = p.normal_variation;
  params["iterations"] = p.iterations;
  params["normal_criterion"] = p.normal_criterion;
  params["target_triangles"] = p.target_triangles;
  params["initial_error_mm"] = p.initial_error;
  params["error_increment_mm"] = p.error_increment;
  params["max_error_mm"] = p.max_error;
  j["parameters"] = params;
  j["bounding_box_diagonal_mm"] = r.diagonal;
  ordered_json classes;
  for (int c = 0; c < engine::kVertexClassCount; ++c)
    classes[engine::vertex_class_name(engine::VertexClass(c))] = r.stats.initial_classes[std::size_t(c)];
  j["classes"] = classes;
  j["rejected"] = {{"normal", r.stats.rejected_normal},
                   {"distance", r.stats.rejected_distance},
                   {"triangulation", r.stats.rejected_triangulation},
                   {"topology", r.stats.rejected_topology}};
  const auto& k = r.stats.kept;
  j["kept_by"] = {{"locked", k.locked},         {"classification", k.classification},
                  {"normal", k.normal},         {"distance", k.distance},
                  {"triangulation", k.triangulation}, {"topology", k.topology}};
  ordered_json passes = ordered_json::array();
  for (const PassReport& p : r.passes)
    passes.push_back({{"chunks", p.chunks},
                      {"locked_vertices", p.locked_vertices},
                      {"triangles_in", p.triangles_in},
                      {"triangles_out", p.triangles_out},
                      {"final_threshold_mm", p.final_threshold}});
  j["passes"] = passes;
  ordered_json sweeps = ordered_json::array();
  for (const auto& s : r.stats.sweeps)
    sweeps.push_back({{"threshold_mm", s.threshold}, {"removed", s.removed}, {"triangles_after", s.triangles_after}});
  j["sweeps"] = sweeps;
  j["final_threshold_mm"] = r.stats.final_threshold;
  j["max_error_bound_mm"] = r.stats.max_accumulated_error;
  j["seconds_by_phase"] = {{"build", r.stats.seconds_build},
                           {"classify", r.stats.seconds_classify},
                           {"decimate", r.stats.seconds_decimate},
                           {"compact", r.stats.seconds_compact}};
  j["engine_peak_bytes"] = r.stats.peak_engine_bytes;
  if (r.read_info.welded_vertices) j["welded_vertices"] = r.read_info.welded_vertices;
  if (r.measured) {
    j["measure"] = ordered_json::parse(r.measurement.json);
  }
  return j.dump(2);
}

}  // namespace pare::partition
