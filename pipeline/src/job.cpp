// run_decimate: read → first pass → seam pass → write → measure, one
// function a stage (stages.h), over partition's chunk planning, stores,
// waves and stitching and io's readers and writers.
#include <sys/resource.h>
#include <tbb/task_arena.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <thread>

#include "pare/core/release.h"
#include "pare/metrics/compare.h"
#include "stages.h"

namespace pare::pipeline {

using partition::ChunkPass;
using partition::ChunkPassStats;
using partition::ChunkPlan;
using partition::ChunkResult;

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double process_cpu_seconds() {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) != 0) return 0;
  auto sec = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return sec(u.ru_utime) + sec(u.ru_stime);
}

// Chunk size: an explicit --chunk-triangles wins (0: one chunk). Otherwise a
// mesh under a million triangles is one chunk and a larger one is cut at
// kAutoChunk; a memory budget caps the chunk so that a few chunks in flight
// (~100 engine bytes per triangle) take a quarter of it.
// note: never from the thread count: the plan decides the output bytes, and
// they must not change with --threads.
// note: the engine's time per triangle grows with its mesh, whose arrays
// (~90 bytes a triangle) outgrow the processor's caches: on the 2.1M MRI
// scalp at 8.5:1 with one thread, an eighth of it (a slab of 263k
// triangles) went at 0.246M triangles/s, half of it and the whole at 0.174
// and 0.172. Cut at 250k (64 chunks of about 130k triangles and their
// seams), the 8.3M scalp at 8.5:1 with two threads took 0.77 and 0.79 of
// the time of the eight chunks of 1.3M it had before (19.8 and 21.3 s
// against 25.8 and 27.8 s), at the same distances (mean 0.01075 against
// 0.01074 mm, Hausdorff 0.130 against 0.144, normals 9.81 against 9.80
// degrees); cut at 400k, 0.82.
std::uint64_t chunk_size(const DecimateJob& job, std::uint64_t triangles) {
  if (job.chunk_triangles >= 0) return std::uint64_t(job.chunk_triangles);
  constexpr std::uint64_t kOneChunkBelow = 1'000'000;
  constexpr std::uint64_t kAutoChunk = 250'000;
  constexpr std::uint64_t kInFlight = 4;
  std::uint64_t size = 0;
  if (triangles >= kOneChunkBelow) size = kAutoChunk;
  if (job.memory_bytes > 0) {
    const std::uint64_t cap = std::max<std::uint64_t>(50'000, job.memory_bytes / 4 / kInFlight / 100);
    if (size == 0 || size > cap) size = triangles > cap ? cap : 0;
  }
  return size;
}

std::string temp_dir(const DecimateJob& job) {
  if (!job.temp_dir.empty()) return job.temp_dir;
  const char* t = std::getenv("TMPDIR");
  return t && *t ? std::string(t) : std::string("/tmp");
}

// Target mode under a memory budget: how many input triangles' chunks may
// climb the schedule together. What stays in memory throughout (positions,
// attributes, per-vertex error and locks, and the chunks' results, ~4 bytes
// per input triangle) comes off the budget first; the engine takes about
// 100 bytes per triangle. With the vertices spilled only the locks stay.
// No budget: all chunks in one wave.
std::uint64_t wave_size(const DecimateJob& job, const Mesh& vertices, std::uint64_t triangles, std::uint64_t chunk_tris,
                        bool vertices_spilled) {
  if (job.memory_bytes == 0 || chunk_tris == 0) return 0;
  std::uint64_t per_vertex = 1, per_triangle = 4;
  if (!vertices_spilled) {
    // The seam pass: its vertices in memory, and its chunks' triangles in an
    // in-memory store (12 bytes) beside the plan's chunk of each (4 bytes).
    per_vertex += 12 + 4;
    for (const VertexAttribute& a : vertices.attributes) per_vertex += a.stride();
    per_triangle += 16;
  }
  const std::uint64_t fixed = per_vertex * vertices.vertex_count() + per_triangle * triangles;
  constexpr std::uint64_t kEngineBytesPerTriangle = 100;
  const std::uint64_t room = job.memory_bytes > fixed ? (job.memory_bytes - fixed) / kEngineBytesPerTriangle : 0;
  return std::max(room, chunk_tris);
}

std::uint64_t peak_rss_bytes() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::strtoull(line.c_str() + 6, nullptr, 10) * 1024;
  return 0;
}

// The seam pass's input is a sixth of the first's at 8.5:1: cut at the first
// pass's chunk size it would be one chunk on one core. It gets as many
// chunks as the first pass instead (with room for the 1:3 cuts that dodge
// the first pass's planes), none under kMinSeamChunk triangles, where its
// own locked seams would start to cost quality, nor above the first pass's
// chunk size (the --memory cap). From the plan alone, never the threads.
std::uint64_t seam_chunk_size(const FirstPass& first) {
  constexpr std::uint64_t kMinSeamChunk = 64'000;
  if (first.chunks <= 1 || first.chunk_triangles == 0) return 0;
  const std::uint64_t nt = first.mesh.triangle_count();
  const std::uint64_t even = (nt + first.chunks - 1) / first.chunks;
  return std::min(first.chunk_triangles, std::max(kMinSeamChunk, even + even / 4));
}

namespace {

// note: the first pass's waves free their engines and results in the
// threads' malloc arenas, in pieces that the allocator keeps (650 MB at
// 136M triangles); the seam pass allocates differently and would not reuse
// them, so the resident set would carry them to the end.
void return_free_memory() {
#if defined(__GLIBC__)
  (void)malloc_trim(0);
#endif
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

Status cancelled_status() { return Status(ErrorCode::Cancelled, "cancelled"); }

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
    PARE_RETURN_IF_ERROR(status);
  }
  return status;
}

bool writes_draco(const DecimateJob& job) { return io::is_draco(io::format_from_path(job.output)); }

// note: a Draco output's grid spans the input's bounds, not the output's, so
// that it is known before decimation: the engine keeps every new triangle's
// area on it (Parameters::output_grid). The output lies inside: decimation
// only removes vertices.
io::WriteOptions write_options(const JobRun& run) {
  io::WriteOptions w = run.job.write;
  if (writes_draco(run.job)) w.grid_bounds = run.input_bounds;
  return w;
}

// Stage 1: read the input and cut it into chunks as it streams in.
Result<Partitioned> read_input(JobRun& run) {
  const StageClock clock;
  PARE_ASSIGN_OR_RETURN(Partitioned p, read_and_partition(run.job, run.job.memory_bytes > 0, run.progress, run.cancel));
  JobReport& r = run.report;
  r.time_read = clock.stop();
  r.read_info = p.read_info;
  r.seconds_read = p.seconds;
  r.input_triangles = p.triangles;
  r.input_vertices = p.vertices.vertex_count();
  if (run.cancelled()) return cancelled_status();
  run.input_bounds = compute_bounds(p.vertices.positions);
  r.diagonal = run.input_bounds.diagonal();
  r.parameters = engine::resolve(run.job.spec, r.diagonal, r.input_triangles);
  if (writes_draco(run.job)) {
    const io::DracoGrid g = io::make_draco_grid(run.input_bounds, run.job.write.quantization_bits);
    for (int k = 0; k < 3; ++k) r.parameters.output_grid.origin[k] = g.origin[k];
    // note: as Draco's quantizer computes it, in float.
    r.parameters.output_grid.inverse_step = static_cast<float>((std::int64_t{1} << g.bits) - 1) / g.range;
  }
  return p;
}

// Stage 2: every chunk decimated with its shared vertices locked, and the
// results stitched into one mesh.
Result<FirstPass> first_pass(JobRun& run, Partitioned& p) {
  const StageClock clock;
  JobReport& r = run.report;
  run.t_decimate = std::chrono::steady_clock::now();
  r.chunks = p.tree.chunk_count;
  r.chunk_triangles = p.chunk_triangles;
  ChunkPass pass;
  pass.threads = r.threads;
  pass.wave_triangles = first_pass_waves(run.job, p);
  pass.target_triangles = first_pass_target(r.parameters.target_triangles, r.input_triangles, p);
  const std::uint32_t chunks = p.tree.chunk_count;
  if (run.counts)
    pass.on_counts = [&](std::uint64_t done, std::uint64_t now) {
      run.counts({1, done, chunks, r.input_triangles, now});
    };
  const ProgressFn progress =
      run.progress ? ProgressFn([&](std::string_view, double f) { run.progress("decimate", chunks > 1 ? 0.8 * f : f); })
                   : ProgressFn{};
  // note: the stage is "decimate" from its first moment: target mode reports
  // progress only as its chunks finish a threshold level, and one level can
  // hold most of the work.
  if (progress) progress("decimate", 0.0);
  FirstPass first;
  first.chunks = chunks;
  first.chunk_triangles = p.chunk_triangles;
  first.tree = std::move(p.tree);
  first.mesh = std::move(p.vertices);
  if (first_pass_attaches(run.job, first.mesh.vertex_count(), chunks, r.parameters))
    pass.attached_out = &first.attached;
  if (spills_vertices(run.job, p)) {
    // note: the positions are the largest thing left in memory once the
    // triangles are on disk (12 bytes a vertex, 800 MB at 136M triangles).
    PARE_RETURN_IF_ERROR(partition::spill_vertices(*p.store, first.mesh, r.threads));
  }
  Result<ChunkPassStats> stats = partition::decimate_stored(first.mesh, first.error, *p.store, p.locked, r.parameters,
                                                            r.diagonal, pass, progress, run.cancel);
  r.temp_disk_bytes = p.store->disk_bytes();
  p.store.reset();  // removes the spill files
  release(p.locked);
  return_free_memory();
  if (!stats) return stats.status();
  if (run.cancelled()) return cancelled_status();
  first.stats = std::move(stats).value();
  r.time_first_pass = clock.stop();
  return first;
}

}  // namespace

JobRun::JobRun(const DecimateJob& j, const ProgressFn& p, const CancelToken* c, const ProgressCountsFn& n)
    : job(j), progress(p), cancel(c), counts(n), t_start(std::chrono::steady_clock::now()), t_decimate(t_start) {
  report.input = job.input;
  report.output = job.output;
  report.threads = job.threads > 0 ? job.threads : int(std::max(1u, std::thread::hardware_concurrency()));
}

// Stage 3: chunks cut elsewhere, so the first pass's seams lie inside them
// and go down to the density around them (docs/pipeline.md). Its input is
// the first pass's output, so it is held in memory.
// A chunked Draco stream is written as the seam pass finishes each chunk
// (docs/draco.md), so a reader can draw while the job runs; its ids are the
// seam pass's input vertex indices, whose order the stitched mesh keeps.
// With a one-chunk seam pass there is nothing to overlap: write_output then
// cuts the finished mesh into the stream's usual chunks.
Status seam_pass(JobRun& run, FirstPass& first, StreamOutput& stream) {
  const StageClock clock;
  JobReport& r = run.report;
  const DecimateJob& job = run.job;
  Mesh& mesh = first.mesh;
  r.stats = first.stats.engine;
  r.passes.push_back(pass_report(first.stats));
  const std::uint64_t target = r.parameters.target_triangles;
  const ChunkPlan plan =
      first.chunks > 1 ? partition::plan_seam_chunks(mesh, seam_chunk_size(first), first.tree, r.threads) : ChunkPlan{};
  if (plan.chunk_count > 1 && io::format_from_path(job.output) == io::Format::DracoStream) {
    io::DracoStreamOptions o;
    o.bounds = run.input_bounds;  // decimation only removes vertices
    o.quantization_bits = job.write.quantization_bits;
    o.compression_level = job.write.compression_level;
    stream.emplace();
    PARE_RETURN_IF_ERROR(job.output == "-" ? stream->open_fd(1, o) : stream->open(job.output, o));
  }
  if (first.chunks > 1) {
    ChunkPass pass;
    if (stream)
      pass.on_final = [&](std::span<const ChunkResult> done) {
        return write_stream_chunks(mesh, done, *stream, r.threads);
      };
    pass.threads = r.threads;
    pass.target_triangles = target;
    if (!first.attached.triangle.empty()) pass.attached_in = &first.attached;
    const std::uint64_t points_in = first.attached.triangle.size();
    pass.wave_triangles = job.wave_triangles >= 0
                              ? std::uint64_t(job.wave_triangles)
                              : wave_size(job, mesh, mesh.triangle_count(), first.chunk_triangles, false);
    if (run.counts)
      pass.on_counts = [&](std::uint64_t done, std::uint64_t now) {
        run.counts({2, done, plan.chunk_count, r.input_triangles, now});
      };
    const ProgressFn progress =
        run.progress ? ProgressFn([&](std::string_view, double f) { run.progress("decimate", 0.8 + 0.2 * f); })
                     : ProgressFn{};
    Result<ChunkPassStats> result =
        partition::decimate_chunks(mesh, first.error, plan, r.parameters, r.diagonal, pass, progress, run.cancel);
    first.attached = {};
    if (run.cancelled()) return cancelled_status();
    PARE_ASSIGN_OR_RETURN(const ChunkPassStats second, std::move(result));
    // Classes are counted before the first sweep, so only the first pass's
    // count; why the survivors stayed is the last pass's to say.
    engine::Stats later = second.engine;
    later.initial_classes = {};
    partition::add_stats(r.stats, later);
    r.stats.sweeps.insert(r.stats.sweeps.end(), later.sweeps.begin(), later.sweeps.end());
    r.stats.kept = second.engine.kept;
    r.stats.target_met = target == 0 || mesh.triangle_count() <= target;
    r.passes.push_back(pass_report(second));
    r.passes.back().points_in = points_in;
  }
  r.seconds_decimate = since(run.t_decimate);
  r.time_seam_pass = clock.stop();
  r.output_triangles = mesh.triangle_count();
  r.output_vertices = mesh.vertex_count();
  r.ratio = r.output_triangles ? double(r.input_triangles) / double(r.output_triangles) : 0.0;
  return Status::ok();
}

// Stage 4: the output file (a stream's chunks were encoded and written
// during the seam pass; here it is finished).
Status write_output(JobRun& run, const Mesh& mesh, StreamOutput& stream) {
  if (run.progress) run.progress("write", 0);
  const StageClock clock;
  PARE_RETURN_IF_ERROR(stream ? stream->finish() : io::write_mesh(mesh, run.job.output, write_options(run)));
  run.report.time_write = clock.stop();
  run.report.seconds_write = run.report.time_write.seconds;
  return Status::ok();
}

// Stage 5 (--measure): the output against the input, as `pare compare` does.
// note: an empty output has no surface to measure; the report says measured: false.
Status measure_output(JobRun& run, const Mesh& mesh) {
  const DecimateJob& job = run.job;
  if (!job.measure || mesh.triangle_count() == 0) return Status::ok();
  if (run.progress) run.progress("measure", 0);
  const StageClock clock;
  // The comparison needs the whole input surface: read it again rather than
  // hold a copy through the decimation.
  PARE_ASSIGN_OR_RETURN(const Mesh original, io::is_volume_path(job.input) ? extract_volume_mesh(job, {}, run.cancel)
                                                                           : io::read_mesh(job.input));
  // note: a Draco output is decoded from the file: measuring the mesh before
  // encoding would leave out the quantization (and the triangles it collapses).
  const io::Format format = io::format_from_path(job.output);
  const bool draco = job.output != "-" && io::is_draco(format);
  std::optional<Mesh> written;
  if (draco) {
    PARE_ASSIGN_OR_RETURN(Mesh decoded, io::read_mesh(job.output));
    written = std::move(decoded);
  }
  metrics::CompareOptions options;
  options.threads = run.report.threads;
  options.name_a = job.input;
  options.name_b = job.output;
  PARE_ASSIGN_OR_RETURN(const metrics::CompareResult m,
                        metrics::compare_meshes(original, written ? *written : mesh, options));
  Measurement& out = run.report.measurement;
  if (draco) {
    // note: the file's header says which grid a stream used.
    io::DracoGrid grid = io::make_draco_grid(run.input_bounds, job.write.quantization_bits);
    if (format == io::Format::DracoStream) {
      PARE_ASSIGN_OR_RETURN(const io::DracoStreamTable table, io::read_draco_stream_table(job.output));
      grid = table.header.grid;
    }
    out.decoded = true;
    out.quantization_bits = grid.bits;
    out.quantization_error_mm = std::sqrt(3.0) / 2 * grid.step();
    out.zero_area_before_encoding = metrics::analyze_topology(mesh).degenerate_triangles;
  }
  out.measured_triangles = written ? written->triangle_count() : mesh.triangle_count();
  out.zero_area_triangles = m.b.degenerate_triangles;
  run.report.measured = true;
  out.hausdorff = m.hausdorff.symmetric;
  out.mean_distance = m.mean_distance.symmetric;
  out.rms_distance = m.rms_distance.symmetric;
  out.hausdorff_percent_of_diagonal = m.hausdorff_percent.symmetric;
  out.normal_deviation_mean_deg = m.normal_deviation_mean_deg.symmetric;
  out.normal_deviation_p95_deg = m.normal_deviation_p95_deg.symmetric;
  out.json = metrics::compare_to_json(m, job.input, job.output);
  run.report.time_measure = clock.stop();
  return Status::ok();
}

JobReport finish_report(JobRun& run) {
  run.report.seconds = since(run.t_start);
  run.report.cpu_seconds = process_cpu_seconds() - run.cpu_start;
  run.report.peak_rss_bytes = peak_rss_bytes();
  return std::move(run.report);
}

Result<JobReport> run_decimate(const DecimateJob& job, const ProgressFn& progress, const CancelToken* cancel,
                               const ProgressCountsFn& counts) {
  JobRun run(job, progress, cancel, counts);
  PARE_ASSIGN_OR_RETURN(Partitioned input, read_input(run));
  PARE_ASSIGN_OR_RETURN(FirstPass first, first_pass(run, input));
  StreamOutput stream;
  PARE_RETURN_IF_ERROR(seam_pass(run, first, stream));
  PARE_RETURN_IF_ERROR(write_output(run, first.mesh, stream));
  PARE_RETURN_IF_ERROR(measure_output(run, first.mesh));
  return finish_report(run);
}

}  // namespace pare::pipeline
