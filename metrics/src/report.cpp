// JSON and text renderings of a CompareResult. nlohmann_json stays private to
// this file.
#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>

#include "pare/metrics/compare.h"

namespace pare::metrics {
namespace {

using nlohmann::ordered_json;

ordered_json sym(const Symmetric& s) {
  return ordered_json{{"a_to_b", s.a_to_b}, {"b_to_a", s.b_to_a}, {"symmetric", s.symmetric}};
}

ordered_json topology(const TopologyStats& t) {
  return ordered_json{{"vertices", t.vertices},
                      {"unreferenced_vertices", t.unreferenced_vertices},
                      {"triangles", t.triangles},
                      {"edges", t.edges},
                      {"components", t.components},
                      {"boundary_edges", t.boundary_edges},
                      {"boundary_loops", t.boundary_loops},
                      {"euler", t.euler},
                      {"non_manifold_edges", t.non_manifold_edges},
                      {"non_manifold_vertices", t.non_manifold_vertices},
                      {"inconsistently_oriented_edges", t.inconsistently_oriented_edges},
                      {"degenerate_triangles", t.degenerate_triangles},
                      {"duplicate_triangles", t.duplicate_triangles},
                      {"manifold", t.is_manifold()},
                      {"closed", t.is_closed()}};
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string pad(std::string s, std::size_t width, bool right) {
  if (s.size() >= width) return s;
  return right ? std::string(width - s.size(), ' ') + s : s + std::string(width - s.size(), ' ');
}

}  // namespace

std::string topology_to_json(const TopologyStats& stats) { return topology(stats).dump(); }

std::string compare_to_json(const CompareResult& r) { return compare_to_json(r, {}, {}); }

std::string compare_to_json(const CompareResult& r, std::string_view file_a, std::string_view file_b) {
  ordered_json j;
  if (!file_a.empty() || !file_b.empty()) j["files"] = ordered_json{{"a", file_a}, {"b", file_b}};
  j["hausdorff"] = sym(r.hausdorff);
  j["mean_distance"] = sym(r.mean_distance);
  j["rms_distance"] = sym(r.rms_distance);
  j["diagonal"] = r.diagonal;
  j["percent_of_diagonal"] = ordered_json{{"hausdorff", sym(r.hausdorff_percent)},
                                          {"mean_distance", sym(r.mean_distance_percent)},
                                          {"rms_distance", sym(r.rms_distance_percent)}};
  j["normal_deviation_mean_deg"] = sym(r.normal_deviation_mean_deg);
  j["normal_deviation_p95_deg"] = sym(r.normal_deviation_p95_deg);
  j["samples"] = ordered_json{{"a_to_b", r.samples_a_to_b},
                              {"b_to_a", r.samples_b_to_a},
                              {"normal_a_to_b", r.normal_samples_a_to_b},
                              {"normal_b_to_a", r.normal_samples_b_to_a}};
  j["a"] = topology(r.a);
  j["b"] = topology(r.b);
  return j.dump(2);
}

std::string compare_to_text(const CompareResult& r) {
  std::string out;
  const auto row = [&out](const std::string& label, const std::string& x, const std::string& y, const std::string& z) {
    out += pad(label, 26, false) + pad(x, 14, true) + pad(y, 14, true) + pad(z, 14, true) + "\n";
  };
  const auto dist_rows = [&](const char* label, const Symmetric& v, const Symmetric& pct) {
    row(label, fmt("%.6g", v.a_to_b), fmt("%.6g", v.b_to_a), fmt("%.6g", v.symmetric));
    row("  % of diagonal", fmt("%.4g%%", pct.a_to_b), fmt("%.4g%%", pct.b_to_a), fmt("%.4g%%", pct.symmetric));
  };
  row("Surface distance", "A -> B", "B -> A", "symmetric");
  dist_rows("Hausdorff (max)", r.hausdorff, r.hausdorff_percent);
  dist_rows("Mean", r.mean_distance, r.mean_distance_percent);
  dist_rows("RMS", r.rms_distance, r.rms_distance_percent);
  row("Normal deviation mean", fmt("%.3f deg", r.normal_deviation_mean_deg.a_to_b),
      fmt("%.3f deg", r.normal_deviation_mean_deg.b_to_a), fmt("%.3f deg", r.normal_deviation_mean_deg.symmetric));
  row("Normal deviation p95", fmt("%.3f deg", r.normal_deviation_p95_deg.a_to_b),
      fmt("%.3f deg", r.normal_deviation_p95_deg.b_to_a), fmt("%.3f deg", r.normal_deviation_p95_deg.symmetric));
  row("Samples", std::to_string(r.samples_a_to_b), std::to_string(r.samples_b_to_a), "");
  out += "Bounding-box diagonal (A and B): " + fmt("%.6g", r.diagonal) + "\n\n";

  const auto trow = [&out](const std::string& label, const std::string& x, const std::string& y) {
    out += pad(label, 26, false) + pad(x, 14, true) + pad(y, 14, true) + "\n";
  };
  const auto count = [&](const char* label, auto ta, auto tb) { trow(label, std::to_string(ta), std::to_string(tb)); };
  trow("Topology", "A", "B");
  count("Vertices", r.a.vertices, r.b.vertices);
  count("Unreferenced vertices", r.a.unreferenced_vertices, r.b.unreferenced_vertices);
  count("Triangles", r.a.triangles, r.b.triangles);
  count("Edges", r.a.edges, r.b.edges);
  count("Components", r.a.components, r.b.components);
  count("Boundary edges", r.a.boundary_edges, r.b.boundary_edges);
  count("Boundary loops", r.a.boundary_loops, r.b.boundary_loops);
  count("Euler characteristic", r.a.euler, r.b.euler);
  count("Non-manifold edges", r.a.non_manifold_edges, r.b.non_manifold_edges);
  count("Non-manifold vertices", r.a.non_manifold_vertices, r.b.non_manifold_vertices);
  count("Inconsistent orientation", r.a.inconsistently_oriented_edges, r.b.inconsistently_oriented_edges);
  count("Degenerate triangles", r.a.degenerate_triangles, r.b.degenerate_triangles);
  count("Duplicate triangles", r.a.duplicate_triangles, r.b.duplicate_triangles);
  return out;
}

}  // namespace pare::metrics
