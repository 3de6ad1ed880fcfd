#include "pare/pipeline/steps.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "parameters.h"
#include "pare/core/bytes.h"
#include "pare/core/errno_text.h"
#include "pare/core/release.h"
#include "pare/io/mesh_io.h"
#include "stages.h"

namespace pare::pipeline {
namespace {

using nlohmann::json;
using partition::ChunkId;
using partition::ChunkInput;
using partition::ChunkResult;
using partition::Wave;
namespace fs = std::filesystem;

constexpr char kChunkMagic[8] = {'P', 'A', 'R', 'E', 'C', 'H', 'K', '1'};
constexpr char kResultMagic[8] = {'P', 'A', 'R', 'E', 'R', 'E', 'S', '2'};

// Little builders for our own binary files, little-endian like every format
// pare writes (the manifest's version guards the layout).
class Out {
 public:
  template <typename T>
  void put(const T& v) {
    bytes::append_le(bytes_, v);
  }
  template <typename T>
  void put_all(const std::vector<T>& v) {
    put(std::uint64_t(v.size()));
    bytes::append_le_all(bytes_, std::span<const T>(v));
  }
  void raw(const char* p, std::size_t n) { bytes_.append(p, n); }
  const std::string& str() const { return bytes_; }

 private:
  std::string bytes_;
};

class In {
 public:
  In(std::string bytes, std::string name) : bytes_(std::move(bytes)), name_(std::move(name)) {}
  template <typename T>
  bool get(T& v) {
    if (bytes_.size() - pos_ < sizeof v) return fail();
    v = bytes::load_le<T>(at());
    pos_ += sizeof v;
    return true;
  }
  template <typename T>
  bool get_all(std::vector<T>& v) {
    std::uint64_t n = 0;
    if (!get(n) || n > (bytes_.size() - pos_) / sizeof(T)) return fail();
    v.resize(n);
    bytes::load_le_all(at(), n, v.data());
    pos_ += n * sizeof(T);
    return true;
  }
  bool magic(const char (&m)[8]) {
    if (bytes_.size() < 8 || std::memcmp(bytes_.data(), m, 8) != 0) return fail();
    pos_ = 8;
    return true;
  }
  bool at_end() const { return pos_ == bytes_.size(); }
  Status error() const {
    return Status(ErrorCode::InvalidInput,
                  name_ + ": byte " + std::to_string(pos_) + ": truncated or not a file pare wrote");
  }

 private:
  const std::byte* at() const { return reinterpret_cast<const std::byte*>(bytes_.data()) + pos_; }
  bool fail() { return false; }
  std::string bytes_;
  std::string name_;
  std::size_t pos_ = 0;
};

Result<std::string> slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status(ErrorCode::IoError, path + ": cannot open: " + errno_text(errno));
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) return Status(ErrorCode::IoError, path + ": read failed");
  return s;
}

std::string chunk_file(std::uint32_t c) { return "chunks/" + std::to_string(c) + ".chunk"; }
std::string result_file(std::uint32_t t) { return "results/" + std::to_string(t) + ".result"; }

void put_stats(Out& o, const engine::Stats& s) {
  for (std::uint64_t c : s.initial_classes) o.put(c);
  for (std::uint64_t v : {s.rejected_normal, s.rejected_distance, s.rejected_triangulation, s.rejected_topology,
                          s.kept.locked, s.kept.classification, s.kept.normal, s.kept.distance, s.kept.triangulation,
                          s.kept.topology, s.flips, std::uint64_t(s.peak_engine_bytes), std::uint64_t(s.target_met)})
    o.put(v);
  for (double d : {s.seconds_build, s.seconds_classify, s.seconds_decimate, s.seconds_flip, s.seconds_compact,
                   s.final_threshold, s.max_accumulated_error})
    o.put(d);
}

bool get_stats(In& in, engine::Stats& s) {
  for (std::uint64_t& c : s.initial_classes)
    if (!in.get(c)) return false;
  std::uint64_t peak = 0, met = 0;
  for (std::uint64_t* v : {&s.rejected_normal, &s.rejected_distance, &s.rejected_triangulation, &s.rejected_topology,
                           &s.kept.locked, &s.kept.classification, &s.kept.normal, &s.kept.distance,
                           &s.kept.triangulation, &s.kept.topology, &s.flips, &peak, &met})
    if (!in.get(*v)) return false;
  s.peak_engine_bytes = std::size_t(peak);
  s.target_met = met != 0;
  for (double* d : {&s.seconds_build, &s.seconds_classify, &s.seconds_decimate, &s.seconds_flip, &s.seconds_compact,
                    &s.final_threshold, &s.max_accumulated_error})
    if (!in.get(*d)) return false;
  return true;
}

struct Manifest {
  json j;
  std::string dir;
  DecimateJob job;  // input, chunk and wave sizes, memory
  engine::Parameters params;
  double diagonal = 0;
  std::uint64_t input_triangles = 0, input_vertices = 0;
  std::uint32_t chunks = 0;
  std::vector<Wave> tasks;
};

Result<Manifest> read_manifest(const std::string& dir) {
  const std::string path = dir + "/manifest.json";
  Result<std::string> text = slurp(path);
  if (!text) return text.status();
  Manifest m;
  m.dir = dir;
  try {
    m.j = json::parse(text.value());
    if (m.j.at("format").get<std::string>() != "pare-chunks")
      return Status(ErrorCode::InvalidInput, path + ": not a pare chunk directory manifest");
    if (m.j.at("version").get<int>() != kStepsFormatVersion)
      return Status(ErrorCode::Unsupported, path + ": format version " + m.j.at("version").dump() +
                                                " (this pare reads " + std::to_string(kStepsFormatVersion) + ")");
    m.job.input = m.j.at("input").get<std::string>();
    m.job.chunk_triangles = m.j.at("chunk_triangles").get<std::int64_t>();
    m.job.wave_triangles = m.j.at("wave_triangles").get<std::int64_t>();
    m.job.memory_bytes = m.j.at("memory_bytes").get<std::uint64_t>();
    m.params = parameters_from_json(m.j.at("parameters"));
    m.diagonal = m.j.at("diagonal").get<double>();
    m.input_triangles = m.j.at("input_triangles").get<std::uint64_t>();
    m.input_vertices = m.j.at("input_vertices").get<std::uint64_t>();
    m.chunks = m.j.at("chunks").get<std::uint32_t>();
    for (const json& t : m.j.at("tasks")) {
      Wave w;
      w.chunks = t.at("chunks").get<std::vector<ChunkId>>();
      w.triangles = t.at("triangles").get<std::uint64_t>();
      w.target = t.at("target").get<std::uint64_t>();
      for (ChunkId c : w.chunks)
        if (c >= m.chunks) return Status(ErrorCode::InvalidInput, path + ": a task names chunk " + std::to_string(c));
      m.tasks.push_back(std::move(w));
    }
  } catch (const json::exception& e) {
    return Status(ErrorCode::InvalidInput, path + ": " + e.what());
  }
  return m;
}

Status write_chunk_input(const std::string& path, const ChunkInput& ci) {
  Out o;
  o.raw(kChunkMagic, 8);
  o.put_all(ci.global);
  o.put_all(ci.pos);
  o.put_all(ci.lock);
  o.put_all(ci.carried);
  o.put_all(ci.tris);
  return io::write_file_atomically(path, o.str());
}

Status read_chunk_input(const std::string& path, ChunkInput& ci) {
  Result<std::string> b = slurp(path);
  if (!b) return b.status();
  In in(std::move(b.value()), path);
  if (!in.magic(kChunkMagic) || !in.get_all(ci.global) || !in.get_all(ci.pos) || !in.get_all(ci.lock) ||
      !in.get_all(ci.carried) || !in.get_all(ci.tris) || !in.at_end())
    return in.error();
  const std::size_t n = ci.global.size();
  if (ci.pos.size() != 3 * n || ci.lock.size() != n || ci.carried.size() != n || ci.tris.size() % 3 != 0)
    return Status(ErrorCode::InvalidInput, path + ": inconsistent sizes");
  for (VertexIndex t : ci.tris)
    if (t >= n) return Status(ErrorCode::InvalidInput, path + ": triangle index out of range");
  return Status::ok();
}

Status read_results(const std::string& path, const Wave& w, std::uint64_t vertices, std::vector<ChunkResult>& out) {
  Result<std::string> b = slurp(path);
  if (!b) return b.status();
  In in(std::move(b.value()), path);
  std::uint32_t n = 0;
  if (!in.magic(kResultMagic) || !in.get(n) || n != w.chunks.size()) return in.error();
  for (std::uint32_t i = 0; i < n; ++i) {
    ChunkResult r;
    if (!in.get(r.chunk) || r.chunk != w.chunks[i] || !in.get_all(r.kept) || !in.get_all(r.error) ||
        !in.get_all(r.triangles) || !in.get_all(r.removed) || !in.get_all(r.removed_triangle) ||
        !get_stats(in, r.stats))
      return in.error();
    if (r.error.size() != r.kept.size() || r.triangles.size() % 3 != 0 || r.removed.size() != r.removed_triangle.size())
      return Status(ErrorCode::InvalidInput, path + ": inconsistent sizes");
    for (VertexIndex v : r.removed)
      if (v >= vertices) return Status(ErrorCode::InvalidInput, path + ": vertex id out of range");
    for (std::uint32_t t : r.removed_triangle)
      if (t >= r.triangles.size() / 3) return Status(ErrorCode::InvalidInput, path + ": triangle id out of range");
    for (VertexIndex v : r.kept)
      if (v >= vertices) return Status(ErrorCode::InvalidInput, path + ": vertex id out of range");
    for (VertexIndex v : r.triangles)
      if (v >= vertices) return Status(ErrorCode::InvalidInput, path + ": vertex id out of range");
    out.push_back(std::move(r));
  }
  if (!in.at_end()) return in.error();
  return Status::ok();
}

Status make_dirs(const std::string& dir) {
  std::error_code ec;
  for (const char* sub : {"", "/chunks", "/results"}) {
    fs::create_directories(dir + sub, ec);
    if (ec) return Status(ErrorCode::IoError, dir + sub + ": cannot create: " + ec.message());
  }
  return Status::ok();
}

// Every task's result, read before any work is done so that a missing one
// is named at once.
Result<std::vector<ChunkResult>> read_all_results(const std::string& dir, const Manifest& m) {
  std::vector<ChunkResult> results;
  std::vector<std::uint32_t> missing;
  std::string first_error;
  for (std::uint32_t t = 0; t < m.tasks.size(); ++t) {
    std::vector<ChunkResult> part;
    if (Status s = read_results(dir + "/" + result_file(t), m.tasks[t], m.input_vertices, part); !s) {
      missing.push_back(t);
      if (first_error.empty()) first_error = s.message();
      continue;
    }
    for (ChunkResult& x : part) results.push_back(std::move(x));
  }
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < missing.size() && i < 20; ++i) list += (i ? ", " : "") + std::to_string(missing[i]);
    if (missing.size() > 20) list += ", ...";
    return Status(ErrorCode::InvalidInput, dir + ": " + std::to_string(missing.size()) + " of " +
                                               std::to_string(m.tasks.size()) + " tasks have no result (" + list +
                                               "); run `pare decimate-chunk` for them (" + first_error + ")");
  }
  return results;
}

// The first pass as the tasks left it: their results stitched onto the
// partition step's vertices.
Result<FirstPass> stitch_results(const Manifest& m, const std::string& dir, std::vector<ChunkResult>& results) {
  FirstPass first;
  PARE_ASSIGN_OR_RETURN(first.mesh, io::read_mesh(dir + "/vertices.ply"));
  if (first.mesh.vertex_count() != m.input_vertices)
    return Status(ErrorCode::InvalidInput, dir + "/vertices.ply: " + std::to_string(first.mesh.vertex_count()) +
                                               " vertices, the manifest says " + std::to_string(m.input_vertices));
  release(first.mesh.triangles);
  first.chunks = m.chunks;
  first.chunk_triangles = std::uint64_t(std::max<std::int64_t>(0, m.job.chunk_triangles));
  if (first.chunks > 1) first.tree = first_pass_tree(first.mesh, first.chunk_triangles);
  first.stats.chunks = m.chunks;
  first.stats.triangles_in = m.input_triangles;
  first.stats.locked_vertices = m.j.value("locked_vertices", std::uint64_t{0});
  // note: stitch only reads `locked` for locked_out, which is not asked for.
  const std::vector<std::uint8_t> no_locks;
  partition::stitch(first.mesh, first.error, results, no_locks, first.stats, nullptr, &first.attached);
  return first;
}

}  // namespace

Result<StepsSummary> partition_step(const DecimateJob& job_in, const std::string& dir, const ProgressFn& progress,
                                    const CancelToken* cancel) {
  DecimateJob job = job_in;
  PARE_RETURN_IF_ERROR(make_dirs(dir));
  // The manifest says the directory is complete: an old one goes first.
  std::error_code ec;
  fs::remove(dir + "/manifest.json", ec);
  PARE_ASSIGN_OR_RETURN(Partitioned pr, read_and_partition(job, job.memory_bytes > 0, progress, cancel));
  Partitioned& p = pr;
  const double diagonal = compute_bounds(p.vertices.positions).diagonal();
  const engine::Parameters params = engine::resolve(job.spec, diagonal, p.triangles);
  // The unit of work handed out is a wave; by default each chunk is one.
  if (job.wave_triangles < 0) {
    const std::uint64_t w = first_pass_waves(job, p);
    job.wave_triangles = std::int64_t(w > 0 ? w : p.chunk_triangles);
  }
  const std::uint64_t target1 = first_pass_target(params.target_triangles, p.triangles, p);
  const std::vector<Wave> waves = partition::plan_waves(*p.store, target1, std::uint64_t(job.wave_triangles));

  if (progress) progress("partition", 0);
  const std::uint32_t nc = p.tree.chunk_count;
  const std::vector<float> no_error;
  for (std::uint32_t c = 0; c < nc; ++c) {
    if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");
    ChunkInput ci;
    PARE_RETURN_IF_ERROR(partition::make_chunk_input(*p.store, c, p.vertices, p.locked, no_error, ci));
    p.store->drop(c);
    PARE_RETURN_IF_ERROR(write_chunk_input(dir + "/" + chunk_file(c), ci));
    if (progress) progress("partition", double(c + 1) / double(nc));
  }
  PARE_RETURN_IF_ERROR(io::write_mesh(p.vertices, dir + "/vertices.ply"));

  const Bounds b = compute_bounds(p.vertices.positions);
  json m;
  m["format"] = "pare-chunks";
  m["version"] = kStepsFormatVersion;
  m["input"] = job.input;
  m["input_triangles"] = p.triangles;
  m["input_vertices"] = p.vertices.vertex_count();
  m["bounds_min"] = {b.min[0], b.min[1], b.min[2]};
  m["bounds_max"] = {b.max[0], b.max[1], b.max[2]};
  m["diagonal"] = diagonal;
  m["chunk_triangles"] = std::int64_t(p.chunk_triangles);
  m["wave_triangles"] = job.wave_triangles;
  m["memory_bytes"] = job.memory_bytes;
  m["parameters"] = parameters_to_json(params);
  m["first_pass_target"] = target1;
  std::uint64_t n_locked = 0;
  for (std::uint8_t l : p.locked) n_locked += l;
  m["locked_vertices"] = n_locked;
  m["vertices"] = "vertices.ply";
  m["chunks"] = nc;
  json chunks = json::array();
  for (std::uint32_t c = 0; c < nc; ++c)
    chunks.push_back({{"id", c}, {"triangles", p.store->triangles(c)}, {"file", chunk_file(c)}});
  m["chunk_files"] = chunks;
  json tasks = json::array();
  for (std::size_t t = 0; t < waves.size(); ++t)
    tasks.push_back({{"id", t},
                     {"chunks", waves[t].chunks},
                     {"triangles", waves[t].triangles},
                     {"target", waves[t].target},
                     {"result", result_file(std::uint32_t(t))}});
  m["tasks"] = tasks;
  PARE_RETURN_IF_ERROR(io::write_file_atomically(dir + "/manifest.json", m.dump(1) + "\n"));
  StepsSummary sum;
  sum.chunks = nc;
  sum.tasks = std::uint32_t(waves.size());
  sum.triangles = p.triangles;
  sum.vertices = p.vertices.vertex_count();
  return sum;
}

Result<std::uint32_t> task_count(const std::string& dir) {
  PARE_ASSIGN_OR_RETURN(Manifest m, read_manifest(dir));
  return std::uint32_t(m.tasks.size());
}

Status decimate_task_step(const std::string& dir, std::uint32_t task, int threads, const CancelToken* cancel) {
  PARE_ASSIGN_OR_RETURN(Manifest mr, read_manifest(dir));
  const Manifest& m = mr;
  if (task >= m.tasks.size())
    return Status(ErrorCode::InvalidArgument, dir + ": task " + std::to_string(task) + " does not exist (" +
                                                  std::to_string(m.tasks.size()) + " tasks)");
  const Wave& w = m.tasks[task];
  std::vector<ChunkInput> inputs(w.chunks.size());
  const bool attach = first_pass_attaches(m.job, m.input_vertices, m.chunks, m.params);
  for (std::size_t i = 0; i < w.chunks.size(); ++i) {
    PARE_RETURN_IF_ERROR(read_chunk_input(dir + "/" + chunk_file(w.chunks[i]), inputs[i]));
    inputs[i].report_attached = attach;
  }
  std::vector<ChunkResult> results = partition::decimate_wave(inputs, w, m.params, m.diagonal, threads, {}, cancel);
  if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");
  Out o;
  o.raw(kResultMagic, 8);
  o.put(std::uint32_t(results.size()));
  for (const ChunkResult& r : results) {
    o.put(r.chunk);
    o.put_all(r.kept);
    o.put_all(r.error);
    o.put_all(r.triangles);
    o.put_all(r.removed);
    o.put_all(r.removed_triangle);
    put_stats(o, r.stats);
  }
  return io::write_file_atomically(dir + "/" + result_file(task), o.str());
}

Result<std::vector<std::uint32_t>> missing_tasks(const std::string& dir) {
  PARE_ASSIGN_OR_RETURN(Manifest mr, read_manifest(dir));
  std::vector<std::uint32_t> missing;
  for (std::uint32_t t = 0; t < mr.tasks.size(); ++t) {
    std::vector<ChunkResult> r;
    if (!read_results(dir + "/" + result_file(t), mr.tasks[t], mr.input_vertices, r)) missing.push_back(t);
  }
  return missing;
}

Result<JobReport> stitch_step(const std::string& dir, const std::string& output, const io::WriteOptions& write,
                              int threads, bool measure, const ProgressFn& progress, const CancelToken* cancel) {
  const auto t_start = std::chrono::steady_clock::now();
  PARE_ASSIGN_OR_RETURN(const Manifest m, read_manifest(dir));
  DecimateJob job = m.job;
  job.output = output;
  job.write = write;
  job.threads = threads;
  job.measure = measure;
  const ProgressCountsFn no_counts;
  JobRun run(job, progress, cancel, no_counts);
  run.t_start = t_start;
  JobReport& r = run.report;
  r.input_triangles = m.input_triangles;
  r.input_vertices = m.input_vertices;
  r.diagonal = m.diagonal;
  r.parameters = m.params;
  r.chunks = m.chunks;
  r.chunk_triangles = std::uint64_t(std::max<std::int64_t>(0, m.job.chunk_triangles));

  const StageClock read_clock;  // the tasks' results read and stitched: the read stage here
  PARE_ASSIGN_OR_RETURN(std::vector<ChunkResult> results, read_all_results(dir, m));
  run.t_decimate = std::chrono::steady_clock::now();
  PARE_ASSIGN_OR_RETURN(FirstPass first, stitch_results(m, dir, results));
  r.seconds_read = since(run.t_decimate);
  r.time_read = read_clock.stop();
  StreamOutput stream;
  PARE_RETURN_IF_ERROR(seam_pass(run, first, stream));
  PARE_RETURN_IF_ERROR(write_output(run, first.mesh, stream));
  PARE_RETURN_IF_ERROR(measure_output(run, first.mesh));
  return finish_report(run);
}

}  // namespace pare::pipeline
