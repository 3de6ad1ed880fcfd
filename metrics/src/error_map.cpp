#include "pare/metrics/error_map.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "pare/metrics/bvh.h"

namespace pare::metrics {
namespace {

Status check(const Mesh& m, const char* name) {
  const std::size_t nv = m.vertex_count();
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    if (m.triangles[i] >= nv)
      return {ErrorCode::InvalidInput, std::string(name) + ": triangle " + std::to_string(i / 3) +
                                           " refers to vertex " + std::to_string(m.triangles[i]) + " of " +
                                           std::to_string(nv)};
  for (std::size_t i = 0; i < m.positions.size(); ++i)
    if (!std::isfinite(m.positions[i]))
      return {ErrorCode::InvalidInput,
              std::string(name) + ": vertex " + std::to_string(i / 3) + " has a non-finite coordinate"};
  return Status::ok();
}

std::vector<bool> used_vertices(const Mesh& m) {
  std::vector<bool> used(m.vertex_count(), false);
  for (VertexIndex v : m.triangles) used[v] = true;
  return used;
}

}  // namespace

Result<std::vector<float>> vertex_distances(const Mesh& mesh, const Mesh& reference) {
  if (reference.triangle_count() == 0) return Status(ErrorCode::InvalidArgument, "reference mesh: has no triangles");
  PARE_RETURN_IF_ERROR(check(mesh, "mesh"));
  PARE_RETURN_IF_ERROR(check(reference, "reference mesh"));
  const TriangleBvh bvh(reference);
  const std::vector<bool> used = used_vertices(mesh);
  std::vector<float> d(mesh.vertex_count(), 0.0f);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, d.size(), 2048), [&](const tbb::blocked_range<std::size_t>& r) {
    // note: neighbouring vertices are usually close, so the last hit's slot is a tight first bound.
    std::uint32_t hint = TriangleBvh::kNoHint;
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      if (!used[v]) continue;
      const double p[3] = {mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]};
      const ClosestHit hit = bvh.closest(p, hint);
      hint = hit.slot;
      d[v] = float(std::sqrt(hit.distance_squared));
    }
  });
  return d;
}

Result<std::vector<float>> vertex_errors(const Mesh& mesh, const Mesh& reference) {
  Result<std::vector<float>> own = vertex_distances(mesh, reference);
  if (!own) return own.status();
  if (mesh.triangle_count() == 0) return Status(ErrorCode::InvalidArgument, "mesh: has no triangles");
  // Each reference vertex's closest triangle of `mesh` and its distance, in parallel; then the
  // maxima gathered in vertex order.
  const TriangleBvh bvh(mesh);
  const std::size_t n = reference.vertex_count();
  std::vector<ClosestHit> hits(n);
  const std::vector<bool> used = used_vertices(reference);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048), [&](const tbb::blocked_range<std::size_t>& r) {
    std::uint32_t hint = TriangleBvh::kNoHint;
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      if (!used[v]) continue;
      const double p[3] = {reference.positions[3 * v], reference.positions[3 * v + 1], reference.positions[3 * v + 2]};
      hits[v] = bvh.closest(p, hint);
      hint = hits[v].slot;
    }
  });
  std::vector<float> e = std::move(own.value());
  for (std::size_t v = 0; v < n; ++v) {
    if (!used[v]) continue;
    const float d = float(std::sqrt(hits[v].distance_squared));
    for (int k = 0; k < 3; ++k) {
      float& slot = e[mesh.triangles[3 * std::size_t(hits[v].triangle) + std::size_t(k)]];
      slot = std::max(slot, d);
    }
  }
  return e;
}

std::array<std::uint8_t, 3> error_colour(double distance_mm, double scale_mm) {
  // Blue, cyan, green, yellow, red at equal steps: a ramp that reads without a legend's help.
  static constexpr double kStops[5][3] = {
      {0.15, 0.25, 0.85}, {0.1, 0.75, 0.9}, {0.2, 0.8, 0.2}, {0.95, 0.85, 0.1}, {0.85, 0.1, 0.1}};
  double t = scale_mm > 0 && std::isfinite(distance_mm) ? std::clamp(distance_mm / scale_mm, 0.0, 1.0) : 0.0;
  t *= 4;
  const int i = std::min(3, int(t));
  const double f = t - i;
  std::array<std::uint8_t, 3> c{};
  for (int k = 0; k < 3; ++k)
    c[std::size_t(k)] = std::uint8_t(std::lround(255 * (kStops[i][k] * (1 - f) + kStops[i + 1][k] * f)));
  return c;
}

Result<ErrorMap> error_map(const Mesh& mesh, const Mesh& reference, double scale_mm) {
  Result<std::vector<float>> d = vertex_errors(mesh, reference);
  if (!d) return d.status();
  ErrorMap out;
  const std::vector<bool> used = used_vertices(mesh);
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t v = 0; v < d->size(); ++v) {
    if (!used[v]) continue;
    out.max_mm = std::max(out.max_mm, double((*d)[v]));
    sum += (*d)[v];
    ++n;
  }
  out.mean_mm = n ? sum / double(n) : 0;
  out.scale_mm = scale_mm > 0 ? scale_mm : out.max_mm;

  out.mesh = mesh;
  std::erase_if(out.mesh.attributes, [](const VertexAttribute& a) {
    return a.semantic == AttributeSemantic::Color || (a.semantic == AttributeSemantic::Generic && a.name == "distance");
  });
  VertexAttribute dist;
  dist.name = "distance";
  dist.semantic = AttributeSemantic::Generic;
  dist.type = ScalarType::Float32;
  dist.components = 1;
  dist.component_names = {"distance"};
  dist.data.resize(d->size() * sizeof(float));
  std::memcpy(dist.data.data(), d->data(), dist.data.size());
  VertexAttribute colour;
  colour.name = "color";
  colour.semantic = AttributeSemantic::Color;
  colour.type = ScalarType::UInt8;
  colour.components = 3;
  colour.data.resize(d->size() * 3);
  for (std::size_t v = 0; v < d->size(); ++v) {
    const auto c = error_colour((*d)[v], out.scale_mm);
    for (std::size_t k = 0; k < 3; ++k) colour.data[3 * v + k] = std::byte(c[k]);
  }
  out.mesh.attributes.push_back(std::move(dist));
  out.mesh.attributes.push_back(std::move(colour));
  return out;
}

}  // namespace pare::metrics
