// compare_meshes: the phases are plan (where the samples go), build (a BVH
// per mesh, topology), measure (each direction), combine. See compare.h for
// the definitions; this file adds how they are computed in parallel without
// the thread count reaching the numbers:
// - samples are numbered globally on their surface and drawn from a
//   counter-based generator (splitmix64 of seed and number), so a block of
//   triangles draws the same points whichever thread runs it;
// - each block keeps compensated partial sums; blocks are combined in block
//   order; the max is order-free; the p95 comes from the angles stored by
//   sample number.
// Sampling by area is stratified: sample i of n sits on the triangle whose
// share of the cumulative area contains i * total / n, uniform inside it (the
// sampled-surface approach of Metro: Cignoni, Rocchini, Scopigno, "Metro:
// measuring error on simplified surfaces", 1998).
#include "pare/metrics/compare.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <numbers>
#include <optional>

#include "large_vector.h"
#include "pare/metrics/bvh.h"

namespace pare::metrics {
namespace {

constexpr std::size_t kTrianglesPerBlock = 512;
constexpr std::size_t kVerticesPerBlock = 2048;
constexpr double kDegrees = 180.0 / std::numbers::pi;

// Where the samples of one surface go: area sample indices
// first[f] .. first[f + 1] - 1 lie on triangle f, then one sample per
// referenced vertex.
struct SamplePlan {
  LargeVector<std::uint64_t> first;  // triangle_count + 1
  LargeVector<std::uint32_t> vertices;
  std::uint64_t area_samples = 0;
};

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

void corners(const Mesh& m, std::size_t f, double v[3][3]) {
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) v[i][k] = m.positions[3 * std::size_t{m.triangles[3 * f + i]} + k];
}

// The unit face normal; false for a zero-area triangle.
bool face_normal(const Mesh& m, std::size_t f, double n[3]) {
  double v[3][3];
  corners(m, f, v);
  const double e1[3] = {v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]};
  const double e2[3] = {v[2][0] - v[0][0], v[2][1] - v[0][1], v[2][2] - v[0][2]};
  n[0] = e1[1] * e2[2] - e1[2] * e2[1];
  n[1] = e1[2] * e2[0] - e1[0] * e2[2];
  n[2] = e1[0] * e2[1] - e1[1] * e2[0];
  const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (!(len > 0) || !std::isfinite(len)) return false;
  for (int k = 0; k < 3; ++k) n[k] /= len;
  return true;
}

double triangle_area2(const Mesh& m, std::size_t f) {  // twice the area
  double v[3][3];
  corners(m, f, v);
  const double e1[3] = {v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]};
  const double e2[3] = {v[2][0] - v[0][0], v[2][1] - v[0][1], v[2][2] - v[0][2]};
  const double c[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
  return std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
}

// Area sample number `index` (global on the surface) on triangle f: uniform in
// the triangle, from a counter-based generator, so it does not depend on
// which thread or block draws it.
void area_sample(const Mesh& m, std::size_t f, std::uint64_t index, std::uint64_t seed, double p[3]) {
  const std::uint64_t h = splitmix64(index ^ splitmix64(seed));
  double u = static_cast<double>(h >> 32) * 0x1p-32;
  double v = static_cast<double>(h & 0xFFFFFFFFull) * 0x1p-32;
  if (u + v > 1.0) {
    u = 1.0 - u;
    v = 1.0 - v;
  }
  double c[3][3];
  corners(m, f, c);
  for (int k = 0; k < 3; ++k) p[k] = c[0][k] + u * (c[1][k] - c[0][k]) + v * (c[2][k] - c[0][k]);
}

SamplePlan make_plan(const Mesh& m, const CompareOptions& opt) {
  SamplePlan plan;
  const std::size_t nf = m.triangle_count();
  LargeVector<double> cumulative(nf + 1);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) cumulative[f + 1] = triangle_area2(m, f);
  });
  // Serial prefix sum: the same rounding whatever the thread count.
  cumulative[0] = 0;
  for (std::size_t f = 0; f < nf; ++f) cumulative[f + 1] += cumulative[f];
  const double total = cumulative[nf];
  std::uint64_t n = opt.total_samples;
  if (n == 0) {
    const double want = std::round(opt.samples_per_triangle * static_cast<double>(nf));
    n = std::max(opt.min_samples, static_cast<std::uint64_t>(std::min(want, 1e15)));
  }
  if (!(total > 0)) n = 0;  // no area to sample: vertices only
  plan.area_samples = n;
  // Stratified by cumulative area: triangle f gets the sample numbers whose
  // slots [i, i + 1) * total / n start inside its share of the area.
  plan.first.resize(nf + 1);
  const double scale = total > 0 ? static_cast<double>(n) / total : 0.0;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf + 1, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const double x = std::ceil(cumulative[f] * scale);
      plan.first[f] = std::min(n, static_cast<std::uint64_t>(std::max(x, 0.0)));
    }
  });
  plan.first[nf] = n;
  for (std::size_t f = nf; f-- > 0;) plan.first[f] = std::min(plan.first[f], plan.first[f + 1]);
  if (opt.include_vertices) {
    LargeVector<std::uint8_t> used(m.vertex_count(), 0);
    for (VertexIndex v : m.triangles) used[v] = 1;
    for (std::size_t v = 0; v < used.size(); ++v)
      if (used[v]) plan.vertices.push_back(static_cast<std::uint32_t>(v));
  }
  return plan;
}

// A compensated sum (Neumaier): millions of nearly equal distances add up
// without the ~n * 1e-16 relative drift of a plain running sum.
struct Sum {
  double s = 0, c = 0;
  void add(double x) {
    const double t = s + x;
    c += std::fabs(s) >= std::fabs(x) ? (s - t) + x : (x - t) + s;
    s = t;
  }
  void add(const Sum& o) {
    add(o.s);
    add(o.c);
  }
  double value() const { return s + c; }
};

struct Partial {
  Sum sum, sum2, angle_sum;
  double max = 0;
  std::uint64_t n = 0, angle_n = 0;
};

struct Directed {
  double max = 0, mean = 0, rms = 0, normal_mean = 0, normal_p95 = 0;
  std::uint64_t n = 0, normal_n = 0;
};

// Distances from the samples of x to the surface of y.
Directed measure(const Mesh& x, const SamplePlan& plan, const Mesh& y, const TriangleBvh& bvh, std::uint64_t seed) {
  const std::size_t nf = x.triangle_count();
  const std::size_t area_blocks = (nf + kTrianglesPerBlock - 1) / kTrianglesPerBlock;
  const std::size_t vertex_blocks = (plan.vertices.size() + kVerticesPerBlock - 1) / kVerticesPerBlock;
  std::vector<Partial> partial(area_blocks + vertex_blocks);
  LargeVector<float> angle(plan.area_samples, -1.0f);  // -1: no normal for this sample

  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, partial.size(), 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t b = r.begin(); b != r.end(); ++b) {
                        Partial acc;
                        std::uint32_t hint = TriangleBvh::kNoHint;
                        std::uint32_t normal_of = 0xFFFFFFFFu;  // the triangle of y whose normal `ny` holds
                        double ny[3] = {0, 0, 0};
                        bool has_ny = false;
                        const auto add = [&acc](double d2) {
                          const double d = std::sqrt(d2);
                          acc.sum.add(d);
                          acc.sum2.add(d2);
                          acc.max = std::max(acc.max, d);
                          ++acc.n;
                        };
                        if (b < area_blocks) {
                          const std::size_t f_end = std::min(nf, (b + 1) * kTrianglesPerBlock);
                          for (std::size_t f = b * kTrianglesPerBlock; f < f_end; ++f) {
                            if (plan.first[f] == plan.first[f + 1]) continue;
                            double nx[3];
                            const bool has_normal = face_normal(x, f, nx);
                            for (std::uint64_t s = plan.first[f]; s < plan.first[f + 1]; ++s) {
                              double p[3];
                              area_sample(x, f, s, seed, p);
                              const ClosestHit hit = bvh.closest(p, hint);
                              hint = hit.slot;
                              add(hit.distance_squared);
                              if (hit.triangle != normal_of) {
                                normal_of = hit.triangle;
                                has_ny = face_normal(y, hit.triangle, ny);
                              }
                              if (has_normal && has_ny) {
                                const double c[3] = {nx[1] * ny[2] - nx[2] * ny[1], nx[2] * ny[0] - nx[0] * ny[2],
                                                     nx[0] * ny[1] - nx[1] * ny[0]};
                                const double sin_t = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
                                const double cos_t = nx[0] * ny[0] + nx[1] * ny[1] + nx[2] * ny[2];
                                const double deg = std::atan2(sin_t, cos_t) * kDegrees;
                                angle[s] = static_cast<float>(deg);
                                acc.angle_sum.add(deg);
                                ++acc.angle_n;
                              }
                            }
                          }
                        } else {
                          const std::size_t first = (b - area_blocks) * kVerticesPerBlock;
                          const std::size_t last = std::min(plan.vertices.size(), first + kVerticesPerBlock);
                          for (std::size_t i = first; i < last; ++i) {
                            const float* q = &x.positions[3 * std::size_t{plan.vertices[i]}];
                            const double p[3] = {q[0], q[1], q[2]};
                            const ClosestHit hit = bvh.closest(p, hint);
                            hint = hit.slot;
                            add(hit.distance_squared);
                          }
                        }
                        partial[b] = acc;
                      }
                    });

  Partial total;  // combined in block order: the same sums for any thread count
  for (const Partial& p : partial) {
    total.sum.add(p.sum);
    total.sum2.add(p.sum2);
    total.max = std::max(total.max, p.max);
    total.n += p.n;
    total.angle_sum.add(p.angle_sum);
    total.angle_n += p.angle_n;
  }
  Directed d;
  d.n = total.n;
  d.normal_n = total.angle_n;
  if (total.n > 0) {
    d.max = total.max;
    d.mean = total.sum.value() / static_cast<double>(total.n);
    d.rms = std::sqrt(total.sum2.value() / static_cast<double>(total.n));
  }
  if (total.angle_n > 0) {
    d.normal_mean = total.angle_sum.value() / static_cast<double>(total.angle_n);
    angle.erase(std::remove(angle.begin(), angle.end(), -1.0f), angle.end());
    // Nearest rank: the smallest value with at least 95% of the samples at or below it.
    const auto rank = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(angle.size())));
    const std::size_t k = std::max<std::size_t>(rank, 1) - 1;
    std::nth_element(angle.begin(), angle.begin() + static_cast<std::ptrdiff_t>(k), angle.end());
    d.normal_p95 = angle[k];
  }
  return d;
}

Status validate(const Mesh& m, const std::string& name) {
  if (m.positions.size() % 3 != 0) return {ErrorCode::InvalidInput, name + ": position array is not a multiple of 3"};
  if (m.triangles.size() % 3 != 0) return {ErrorCode::InvalidInput, name + ": index array is not a multiple of 3"};
  if (m.triangle_count() == 0) return {ErrorCode::InvalidArgument, name + ": has no triangles"};
  if (m.triangle_count() > 0xFFFFFFF0u) return {ErrorCode::Unsupported, name + ": too many triangles"};
  const std::size_t nv = m.vertex_count();
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    if (m.triangles[i] >= nv)
      return {ErrorCode::InvalidInput, name + ": triangle " + std::to_string(i / 3) + " refers to vertex " +
                                           std::to_string(m.triangles[i]) + " of " + std::to_string(nv)};
  for (std::size_t i = 0; i < m.positions.size(); ++i)
    if (!std::isfinite(m.positions[i]))
      return {ErrorCode::InvalidInput, name + ": vertex " + std::to_string(i / 3) + " has a non-finite coordinate"};
  return Status::ok();
}

void extend_bounds(const Mesh& m, const SamplePlan& plan, const CompareOptions& opt, double lo[3], double hi[3]) {
  const auto add = [&](std::size_t v) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], double(m.positions[3 * v + k]));
      hi[k] = std::max(hi[k], double(m.positions[3 * v + k]));
    }
  };
  if (opt.include_vertices) {
    for (std::uint32_t v : plan.vertices) add(v);
  } else {
    for (VertexIndex v : m.triangles) add(v);
  }
}

Symmetric sym_max(double ab, double ba) { return {ab, ba, std::max(ab, ba)}; }
Symmetric sym_mean(double ab, double ba) { return {ab, ba, 0.5 * (ab + ba)}; }
Symmetric percent(const Symmetric& s, double diagonal) {
  const double f = diagonal > 0 ? 100.0 / diagonal : 0.0;
  return {s.a_to_b * f, s.b_to_a * f, s.symmetric * f};
}

CompareResult run(const Mesh& a, const Mesh& b, const CompareOptions& opt) {
  CompareResult res;
  std::optional<TriangleBvh> bvh_a, bvh_b;
  SamplePlan plan_a, plan_b;
  tbb::task_group group;
  if (opt.topology) {
    group.run([&] { res.a = analyze_topology(a); });
    group.run([&] { res.b = analyze_topology(b); });
  }
  group.run([&] { bvh_a.emplace(a); });
  group.run([&] { bvh_b.emplace(b); });
  group.run([&] { plan_a = make_plan(a, opt); });
  group.run([&] { plan_b = make_plan(b, opt); });
  group.wait();

  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::numeric_limits<double>::infinity();
    hi[k] = -std::numeric_limits<double>::infinity();
  }
  extend_bounds(a, plan_a, opt, lo, hi);
  extend_bounds(b, plan_b, opt, lo, hi);
  double diag2 = 0;
  for (int k = 0; k < 3; ++k) diag2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
  res.diagonal = std::sqrt(diag2);

  const Directed ab = measure(a, plan_a, b, *bvh_b, opt.seed);
  bvh_b.reset();  // note: lowers the peak; each direction needs only the other mesh's tree
  plan_a = {};
  const Directed ba = measure(b, plan_b, a, *bvh_a, opt.seed);

  res.hausdorff = sym_max(ab.max, ba.max);
  res.mean_distance = sym_mean(ab.mean, ba.mean);
  res.rms_distance = sym_mean(ab.rms, ba.rms);
  res.hausdorff_percent = percent(res.hausdorff, res.diagonal);
  res.mean_distance_percent = percent(res.mean_distance, res.diagonal);
  res.rms_distance_percent = percent(res.rms_distance, res.diagonal);
  res.normal_deviation_mean_deg = sym_mean(ab.normal_mean, ba.normal_mean);
  res.normal_deviation_p95_deg = sym_max(ab.normal_p95, ba.normal_p95);
  res.samples_a_to_b = ab.n;
  res.samples_b_to_a = ba.n;
  res.normal_samples_a_to_b = ab.normal_n;
  res.normal_samples_b_to_a = ba.normal_n;
  return res;
}

Status validate_options(const CompareOptions& opt) {
  if (!std::isfinite(opt.samples_per_triangle) || opt.samples_per_triangle < 0)
    return {ErrorCode::InvalidArgument, "samples per triangle must be a finite number >= 0"};
  if (opt.threads < 0) return {ErrorCode::InvalidArgument, "threads must be >= 0"};
  return Status::ok();
}

}  // namespace

Result<CompareResult> compare_meshes(const Mesh& a, const Mesh& b, const CompareOptions& options) {
  PARE_RETURN_IF_ERROR(validate_options(options));
  PARE_RETURN_IF_ERROR(validate(a, options.name_a));
  PARE_RETURN_IF_ERROR(validate(b, options.name_b));
  try {
    if (options.threads > 0) {
      tbb::task_arena arena(options.threads);
      return arena.execute([&] { return run(a, b, options); });
    }
    return run(a, b, options);
  } catch (const std::bad_alloc&) {
    return Status(ErrorCode::Internal, "out of memory comparing meshes");
  }
}

std::vector<double> sample_surface(const Mesh& mesh, const CompareOptions& options,
                                   std::vector<std::uint32_t>* triangle_of) {
  std::vector<double> out;
  if (!validate_options(options) || !validate(mesh, options.name_a)) return out;
  const SamplePlan plan = make_plan(mesh, options);
  out.reserve(3 * (plan.area_samples + plan.vertices.size()));
  if (triangle_of) triangle_of->clear();
  for (std::size_t f = 0; f < mesh.triangle_count(); ++f) {
    for (std::uint64_t s = plan.first[f]; s < plan.first[f + 1]; ++s) {
      double p[3];
      area_sample(mesh, f, s, options.seed, p);
      out.insert(out.end(), p, p + 3);
      if (triangle_of) triangle_of->push_back(static_cast<std::uint32_t>(f));
    }
  }
  for (std::uint32_t v : plan.vertices)
    for (int k = 0; k < 3; ++k) out.push_back(mesh.positions[3 * std::size_t{v} + k]);
  return out;
}

}  // namespace pare::metrics
