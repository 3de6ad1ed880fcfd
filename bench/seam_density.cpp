// Does a chunked decimation leave bands along its chunk seams? Given the input
// and a decimated output, re-plans the first pass's chunks on the input (the
// same plan the pipeline makes for --chunk-triangles N), and compares the
// output's triangle density (output triangles per mm^2 of input surface)
// within a band around the seams with the density elsewhere.
//
//   pare_seam_density INPUT OUTPUT --chunk-triangles N [--band-mm W]
//
// The band defaults to twice the output's mean edge length. One line out:
//   seam_vertices=... band_mm=... density_band=... density_elsewhere=... ratio=...
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unordered_map>
#include <vector>

#include "pare/io/mesh_io.h"
#include "pare/partition/chunks.h"

using namespace pare;

namespace {

struct Grid {
  double cell;
  std::unordered_map<std::uint64_t, std::vector<std::array<float, 3>>> cells;
  static std::uint64_t key(std::int64_t x, std::int64_t y, std::int64_t z) {
    return (std::uint64_t(x & 0x1FFFFF) << 42) | (std::uint64_t(y & 0x1FFFFF) << 21) | std::uint64_t(z & 0x1FFFFF);
  }
  void add(const float* p) {
    cells[key(std::int64_t(std::floor(p[0] / cell)), std::int64_t(std::floor(p[1] / cell)),
              std::int64_t(std::floor(p[2] / cell)))]
        .push_back({p[0], p[1], p[2]});
  }
  bool near(const double* p, double r) const {
    const auto cx = std::int64_t(std::floor(p[0] / cell)), cy = std::int64_t(std::floor(p[1] / cell)),
               cz = std::int64_t(std::floor(p[2] / cell));
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find(key(cx + dx, cy + dy, cz + dz));
          if (it == cells.end()) continue;
          for (const auto& q : it->second) {
            const double a = p[0] - q[0], b = p[1] - q[1], c = p[2] - q[2];
            if (a * a + b * b + c * c <= r * r) return true;
          }
        }
    return false;
  }
};

void centroid(const Mesh& m, std::size_t t, double* c) {
  for (int k = 0; k < 3; ++k) {
    c[k] = 0;
    for (int j = 0; j < 3; ++j) c[k] += m.positions[3 * std::size_t(m.triangles[3 * t + j]) + k] / 3.0;
  }
}

double area(const Mesh& m, std::size_t t) {
  const float* a = &m.positions[3 * std::size_t(m.triangles[3 * t])];
  const float* b = &m.positions[3 * std::size_t(m.triangles[3 * t + 1])];
  const float* c = &m.positions[3 * std::size_t(m.triangles[3 * t + 2])];
  const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  const double v[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
  const double x = u[1] * v[2] - u[2] * v[1], y = u[2] * v[0] - u[0] * v[2], z = u[0] * v[1] - u[1] * v[0];
  return 0.5 * std::sqrt(x * x + y * y + z * z);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s INPUT OUTPUT --chunk-triangles N [--band-mm W]\n", argv[0]);
    return 2;
  }
  std::uint64_t chunk = 0;
  double band = 0;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--chunk-triangles")
      chunk = std::strtoull(argv[i + 1], nullptr, 10);
    else if (a == "--band-mm")
      band = std::atof(argv[i + 1]);
  }
  auto in = io::read_mesh(argv[1]);
  auto out = io::read_mesh(argv[2]);
  if (!in || !out) {
    std::fprintf(stderr, "error: %s\n", (!in ? in.status() : out.status()).message().c_str());
    return 1;
  }
  const Mesh& a = in.value();
  const Mesh& b = out.value();
  if (band <= 0) {
    double sum = 0;
    for (std::size_t t = 0; t < b.triangle_count(); ++t)
      for (int j = 0; j < 3; ++j) {
        const float* p = &b.positions[3 * std::size_t(b.triangles[3 * t + j])];
        const float* q = &b.positions[3 * std::size_t(b.triangles[3 * t + (j + 1) % 3])];
        sum += std::sqrt(double(p[0] - q[0]) * (p[0] - q[0]) + double(p[1] - q[1]) * (p[1] - q[1]) +
                         double(p[2] - q[2]) * (p[2] - q[2]));
      }
    band = 2.0 * sum / double(3 * b.triangle_count());
  }
  const auto plan = partition::plan_chunks(a, chunk, false);
  const auto shared = partition::shared_vertices(a, plan);
  Grid grid{band, {}};
  std::size_t seam = 0;
  for (std::size_t v = 0; v < shared.size(); ++v)
    if (shared[v]) {
      grid.add(&a.positions[3 * v]);
      ++seam;
    }
  double area_band = 0, area_else = 0;
  for (std::size_t t = 0; t < a.triangle_count(); ++t) {
    double c[3];
    centroid(a, t, c);
    (grid.near(c, band) ? area_band : area_else) += area(a, t);
  }
  std::size_t tris_band = 0, tris_else = 0;
  for (std::size_t t = 0; t < b.triangle_count(); ++t) {
    double c[3];
    centroid(b, t, c);
    ++(grid.near(c, band) ? tris_band : tris_else);
  }
  const double d_band = area_band > 0 ? double(tris_band) / area_band : 0;
  const double d_else = area_else > 0 ? double(tris_else) / area_else : 0;
  std::printf(
      "chunks=%u seam_vertices=%zu band_mm=%.3f tris_band=%zu tris_elsewhere=%zu density_band=%.5f "
      "density_elsewhere=%.5f ratio=%.3f\n",
      plan.chunk_count, seam, band, tris_band, tris_else, d_band, d_else, d_else > 0 ? d_band / d_else : 0);
  return 0;
}
