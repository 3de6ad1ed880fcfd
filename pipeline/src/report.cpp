// The job's report as JSON (README "Report"); the parameters are named by
// the option table (parameters.h).
#include <nlohmann/json.hpp>

#include "parameters.h"
#include "pare/pipeline/job.h"

namespace pare::pipeline {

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
  // Wall and CPU seconds per stage; cpu_use is CPU over wall, the cores busy.
  auto use = [](double cpu, double wall) { return wall > 0 ? cpu / wall : 0.0; };
  auto stage = [&](const StageTime& t) {
    return ordered_json{{"seconds", t.seconds}, {"cpu_seconds", t.cpu_seconds}, {"cpu_use", use(t.cpu_seconds, t.seconds)}};
  };
  j["stages"] = {{"read", stage(r.time_read)},
                 {"first_pass", stage(r.time_first_pass)},
                 {"seam_pass", stage(r.time_seam_pass)},
                 {"write", stage(r.time_write)},
                 {"measure", stage(r.time_measure)}};
  j["cpu_seconds"] = r.cpu_seconds;
  j["cpu_use"] = use(r.cpu_seconds, r.seconds);
  j["peak_rss_bytes"] = r.peak_rss_bytes;
  j["temp_disk_bytes"] = r.temp_disk_bytes;
  j["threads"] = r.threads;
  j["chunks"] = r.chunks;
  j["chunk_triangles"] = r.chunk_triangles;
  j["parameters"] = parameters_to_json(r.parameters);
  // note: target mode's schedule is stored as given (0: derived from the
  // diagonal); the report says the levels the job climbed, in mm.
  if (r.parameters.target_triangles > 0) {
    const engine::Schedule s = engine::target_schedule(r.parameters, r.diagonal);
    j["parameters"]["initial_error_mm"] = s.initial;
    j["parameters"]["error_increment_mm"] = s.step;
    j["parameters"]["max_error_mm"] = s.max;
  }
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
  j["kept_by"] = {{"locked", k.locked},     {"classification", k.classification}, {"normal", k.normal},
                  {"distance", k.distance}, {"triangulation", k.triangulation},   {"topology", k.topology}};
  ordered_json passes = ordered_json::array();
  for (const PassReport& p : r.passes)
    passes.push_back({{"chunks", p.chunks},
                      {"locked_vertices", p.locked_vertices},
                      {"triangles_in", p.triangles_in},
                      {"triangles_out", p.triangles_out},
                      {"final_threshold_mm", p.final_threshold},
                      {"points_in", p.points_in}});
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
                           {"flip", r.stats.seconds_flip},
                           {"compact", r.stats.seconds_compact}};
  j["flips"] = r.stats.flips;
  j["engine_peak_bytes"] = r.stats.peak_engine_bytes;
  if (r.read_info.welded_vertices) j["welded_vertices"] = r.read_info.welded_vertices;
  if (r.measured) {
    j["measure"] = ordered_json::parse(r.measurement.json);
    const Measurement& m = r.measurement;
    j["measure"]["measured"] = m.decoded ? "the output decoded from its file" : "the output before encoding";
    if (m.decoded) {
      j["measure"]["quantization_bits"] = m.quantization_bits;
      j["measure"]["quantization_error_mm"] = m.quantization_error_mm;
      j["measure"]["zero_area_before_encoding"] = m.zero_area_before_encoding;
    }
    j["measure"]["measured_triangles"] = m.measured_triangles;
    j["measure"]["zero_area_triangles"] = m.zero_area_triangles;
  }
  return j.dump(2);
}

}  // namespace pare::pipeline
