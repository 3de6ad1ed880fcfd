#include "pare/partition/pipeline.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "pare/metrics/topology.h"

namespace pare::partition {
namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

std::uint64_t peak_rss_bytes() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::strtoull(line.c_str() + 6, nullptr, 10) * 1024;
  return 0;
}

Result<JobReport> run_decimate(const DecimateJob& job, const ProgressFn& progress, const CancelToken* cancel) {
  const auto t_start = std::chrono::steady_clock::now();
  JobReport r;
  r.input = job.input;
  r.output = job.output;
  r.threads = job.threads > 0 ? job.threads : int(std::max(1u, std::thread::hardware_concurrency()));

  if (progress) progress("read", 0);
  auto t0 = std::chrono::steady_clock::now();
  Result<Mesh> read = io::read_mesh(job.input, &r.read_info);
  if (!read) return read.status();
  Mesh mesh = std::move(read.value());
  r.seconds_read = since(t0);
  r.input_triangles = mesh.triangle_count();
  r.input_vertices = mesh.vertex_count();
  if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");

  r.diagonal = compute_bounds(mesh.positions).diagonal();
  r.parameters = engine::resolve(job.spec, r.diagonal, r.input_triangles);

  t0 = std::chrono::steady_clock::now();
  engine::Input in{mesh.positions, mesh.triangles, {}, r.diagonal};
  engine::Output out = engine::decimate(in, r.parameters, progress, cancel);
  if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "cancelled");
  r.stats = out.stats;
  r.seconds_decimate = since(t0);

  Mesh original;
  if (job.measure) original = mesh;  // the comparison needs the input surface
  engine::apply_output(mesh, std::move(out));
  r.output_triangles = mesh.triangle_count();
  r.output_vertices = mesh.vertex_count();
  r.ratio = r.output_triangles ? double(r.input_triangles) / double(r.output_triangles) : 0.0;

  if (progress) progress("write", 0);
  t0 = std::chrono::steady_clock::now();
  if (Status s = io::write_mesh(mesh, job.output, job.write); !s) return s;
  r.seconds_write = since(t0);

  r.seconds = since(t_start);
  r.peak_rss_bytes = peak_rss_bytes();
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
