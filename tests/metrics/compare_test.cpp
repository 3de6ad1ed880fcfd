// compare_meshes against answers known in closed form (a mesh and itself, a
// plane and its shifted copy, a sphere and its inscribed icosahedron), against
// an independent brute-force computation, and for its invariances (thread
// count, swapping A and B) and errors.
#include "pare/metrics/compare.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "common/shapes.h"

namespace pare::metrics {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Inradius of the icosahedron with circumradius 1: face centres are this far
// from the centre.
constexpr double kIcosahedronInradius = 0.7946544722917661;

class Rng {
 public:
  explicit Rng(std::uint32_t seed) : gen_(seed) {}
  double uniform(double lo, double hi) { return lo + (hi - lo) * (double(gen_() >> 5) * 0x1p-27); }

 private:
  std::mt19937 gen_;
};

Mesh random_soup(int triangles, std::uint32_t seed) {
  Rng rng(seed);
  Mesh m;
  for (int t = 0; t < triangles; ++t) {
    const double cx = rng.uniform(-1, 1), cy = rng.uniform(-1, 1), cz = rng.uniform(-1, 1);
    for (int v = 0; v < 3; ++v) {
      m.positions.push_back(float(cx + rng.uniform(-0.4, 0.4)));
      m.positions.push_back(float(cy + rng.uniform(-0.4, 0.4)));
      m.positions.push_back(float(cz + rng.uniform(-0.4, 0.4)));
      m.triangles.push_back(VertexIndex(3 * t + v));
    }
  }
  return m;
}

Mesh translated(Mesh m, float dx, float dy, float dz) {
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    m.positions[3 * v] += dx;
    m.positions[3 * v + 1] += dy;
    m.positions[3 * v + 2] += dz;
  }
  return m;
}

Mesh flipped(Mesh m) {
  for (std::size_t f = 0; f < m.triangle_count(); ++f) std::swap(m.triangles[3 * f + 1], m.triangles[3 * f + 2]);
  return m;
}

CompareResult compare_ok(const Mesh& a, const Mesh& b, const CompareOptions& o = {}) {
  auto r = compare_meshes(a, b, o);
  EXPECT_TRUE(r.is_ok()) << r.status().message();
  return r.is_ok() ? r.value() : CompareResult{};
}

// ---------------------------------------------------------------------------
// An independent reference, written without looking at bvh.cpp: the closest
// point by projecting onto the plane (barycentric coordinates from the Gram
// matrix, in long double) when the projection falls inside, else the best of
// the three edges.

using L = long double;

L segment_distance2(const L* p, const L* a, const L* b) {
  L ab[3], ap[3], len2 = 0, t = 0;
  for (int k = 0; k < 3; ++k) {
    ab[k] = b[k] - a[k];
    ap[k] = p[k] - a[k];
    len2 += ab[k] * ab[k];
    t += ap[k] * ab[k];
  }
  t = len2 > 0 ? std::clamp(t / len2, L(0), L(1)) : L(0);
  L d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const L e = p[k] - (a[k] + t * ab[k]);
    d2 += e * e;
  }
  return d2;
}

L reference_distance2(const double* pd, const float* af, const float* bf, const float* cf) {
  const L p[3] = {pd[0], pd[1], pd[2]}, a[3] = {af[0], af[1], af[2]}, b[3] = {bf[0], bf[1], bf[2]},
          c[3] = {cf[0], cf[1], cf[2]};
  L e0[3], e1[3], w[3];
  for (int k = 0; k < 3; ++k) {
    e0[k] = b[k] - a[k];
    e1[k] = c[k] - a[k];
    w[k] = p[k] - a[k];
  }
  const auto dot = [](const L* x, const L* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  const L g00 = dot(e0, e0), g01 = dot(e0, e1), g11 = dot(e1, e1), r0 = dot(w, e0), r1 = dot(w, e1);
  const L det = g00 * g11 - g01 * g01;
  if (det > 1e-20L * g00 * g11) {
    const L u = (g11 * r0 - g01 * r1) / det, v = (g00 * r1 - g01 * r0) / det;
    if (u >= 0 && v >= 0 && u + v <= 1) {
      L d2 = 0;
      for (int k = 0; k < 3; ++k) {
        const L e = w[k] - u * e0[k] - v * e1[k];
        d2 += e * e;
      }
      return d2;
    }
  }
  return std::min({segment_distance2(p, a, b), segment_distance2(p, b, c), segment_distance2(p, c, a)});
}

struct Reference {
  double max = 0, mean = 0, rms = 0, normal_mean = 0;
  std::uint64_t n = 0, normal_n = 0;
};

// Every sample of `x` (the same points compare_meshes uses) against every
// triangle of `y`.
Reference brute_force(const Mesh& x, const Mesh& y, const CompareOptions& o) {
  std::vector<std::uint32_t> tri_of;
  const std::vector<double> pts = sample_surface(x, o, &tri_of);
  const auto normal = [](const Mesh& m, std::size_t f, L* n) {
    const float* a = &m.positions[3 * std::size_t{m.triangles[3 * f]}];
    const float* b = &m.positions[3 * std::size_t{m.triangles[3 * f + 1]}];
    const float* c = &m.positions[3 * std::size_t{m.triangles[3 * f + 2]}];
    const L u[3] = {L(b[0]) - a[0], L(b[1]) - a[1], L(b[2]) - a[2]};
    const L v[3] = {L(c[0]) - a[0], L(c[1]) - a[1], L(c[2]) - a[2]};
    n[0] = u[1] * v[2] - u[2] * v[1];
    n[1] = u[2] * v[0] - u[0] * v[2];
    n[2] = u[0] * v[1] - u[1] * v[0];
    const L len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; ++k) n[k] /= len;
  };
  Reference r;
  L sum = 0, sum2 = 0, angle_sum = 0;
  for (std::size_t i = 0; i < pts.size() / 3; ++i) {
    L best = std::numeric_limits<L>::infinity();
    std::size_t best_f = 0;
    for (std::size_t f = 0; f < y.triangle_count(); ++f) {
      const L d2 = reference_distance2(&pts[3 * i], &y.positions[3 * std::size_t{y.triangles[3 * f]}],
                                       &y.positions[3 * std::size_t{y.triangles[3 * f + 1]}],
                                       &y.positions[3 * std::size_t{y.triangles[3 * f + 2]}]);
      if (d2 < best) {
        best = d2;
        best_f = f;
      }
    }
    const L d = std::sqrt(best);
    sum += d;
    sum2 += best;
    r.max = std::max(r.max, double(d));
    ++r.n;
    if (i < tri_of.size()) {  // an area sample: normals too
      L nx[3], ny[3];
      normal(x, tri_of[i], nx);
      normal(y, best_f, ny);
      const L c = std::clamp(nx[0] * ny[0] + nx[1] * ny[1] + nx[2] * ny[2], L(-1), L(1));
      angle_sum += std::acos(c) * 180 / L(kPi);
      ++r.normal_n;
    }
  }
  r.mean = double(sum / L(r.n));
  r.rms = double(std::sqrt(sum2 / L(r.n)));
  r.normal_mean = r.normal_n ? double(angle_sum / L(r.normal_n)) : 0.0;
  return r;
}

void expect_rel(double got, double want, double rel, const char* what) {
  EXPECT_NEAR(got, want, rel * std::fabs(want)) << what;
}

// ---------------------------------------------------------------------------

TEST(Compare, MeshAgainstItselfIsZero) {
  Mesh m = test::icosphere(4);
  test::jitter_radial(m, 0.02f, 1);
  const CompareResult r = compare_ok(m, m);
  for (const Symmetric* s : {&r.hausdorff, &r.mean_distance, &r.rms_distance}) {
    EXPECT_LE(s->a_to_b, 1e-12);
    EXPECT_LE(s->b_to_a, 1e-12);
    EXPECT_LE(s->symmetric, 1e-12);
  }
  EXPECT_EQ(r.normal_deviation_mean_deg.symmetric, 0.0);
  EXPECT_EQ(r.normal_deviation_p95_deg.symmetric, 0.0);
  EXPECT_EQ(r.samples_a_to_b, 100000u + m.vertex_count());  // the 100,000 floor, plus the vertices
  EXPECT_EQ(r.normal_samples_a_to_b, 100000u);
  EXPECT_NEAR(r.diagonal, compute_bounds(m.positions).diagonal(), 1e-6);
  EXPECT_EQ(r.a.triangles, m.triangle_count());
  EXPECT_EQ(r.a.euler, 2);
}

// Every point of a unit grid is exactly d from its copy shifted by d along
// the normal, and the normals agree.
TEST(Compare, PlaneAgainstShiftedPlaneIsTheShift) {
  for (const float d : {0.25f, 0.1f, 3.0f}) {
    const Mesh a = test::grid(16);
    const Mesh b = translated(a, 0, 0, d);
    const CompareResult r = compare_ok(a, b);
    const double want = d;
    for (const Symmetric* s : {&r.hausdorff, &r.mean_distance, &r.rms_distance}) {
      expect_rel(s->a_to_b, want, 1e-12, "a_to_b");
      expect_rel(s->b_to_a, want, 1e-12, "b_to_a");
      expect_rel(s->symmetric, want, 1e-12, "symmetric");
    }
    const double diagonal = std::sqrt(2.0 + want * want);
    expect_rel(r.diagonal, diagonal, 1e-7, "diagonal");
    expect_rel(r.hausdorff_percent.symmetric, 100.0 * want / diagonal, 1e-6, "percent");
    expect_rel(r.mean_distance_percent.a_to_b, 100.0 * want / diagonal, 1e-6, "percent");
    EXPECT_NEAR(r.normal_deviation_mean_deg.symmetric, 0.0, 1e-9);
    EXPECT_NEAR(r.normal_deviation_p95_deg.symmetric, 0.0, 1e-9);
    EXPECT_EQ(r.a.boundary_loops, 1u);
    EXPECT_EQ(r.b.boundary_loops, 1u);
  }
}

// Orientation counts: the same plane facing the other way deviates by 180 degrees.
TEST(Compare, FlippedOrientationDeviates180Degrees) {
  const Mesh a = test::grid(8);
  const CompareResult r = compare_ok(a, flipped(translated(a, 0, 0, 0.5f)));
  EXPECT_NEAR(r.normal_deviation_mean_deg.a_to_b, 180.0, 1e-9);
  EXPECT_NEAR(r.normal_deviation_p95_deg.b_to_a, 180.0, 1e-9);
  expect_rel(r.hausdorff.symmetric, 0.5, 1e-12, "distance unaffected by orientation");
}

// A tilted copy: every normal deviates by the tilt, and distances grow
// linearly across the plane (mean over the unit square known in closed form).
TEST(Compare, TiltedPlaneDeviatesByTheTilt) {
  const double angle = 10.0 * kPi / 180.0;
  Mesh a = test::grid(20);
  Mesh b = a;
  for (std::size_t v = 0; v < b.vertex_count(); ++v) {
    const double x = b.positions[3 * v];
    b.positions[3 * v] = float(x * std::cos(angle));
    b.positions[3 * v + 2] = float(x * std::sin(angle));
  }
  CompareOptions o;
  o.include_vertices = false;
  o.total_samples = 400000;
  const CompareResult r = compare_ok(b, a, o);
  // From the tilted plane down to z = 0: the point at grid parameter x in
  // [0, 1] is x sin(angle) above its projection (x cos(angle), y), which stays
  // on the grid. x is uniform, so the mean is sin/2 and the RMS sin/sqrt(3).
  const double s = std::sin(angle);
  EXPECT_NEAR(r.hausdorff.a_to_b, s, 1e-4);
  EXPECT_NEAR(r.mean_distance.a_to_b, s / 2, 2e-4);
  EXPECT_NEAR(r.rms_distance.a_to_b, s / std::sqrt(3.0), 2e-4);
  EXPECT_NEAR(r.normal_deviation_mean_deg.a_to_b, 10.0, 1e-4);
  EXPECT_NEAR(r.normal_deviation_p95_deg.a_to_b, 10.0, 1e-4);
}

// The fine sphere is farthest from its inscribed icosahedron above the face
// centres (1 - inradius), and so is the icosahedron from the sphere.
TEST(Compare, SphereAgainstInscribedIcosahedron) {
  const Mesh sphere = test::icosphere(6);  // 81,920 triangles, vertices on the unit sphere
  const Mesh ico = test::icosphere(0);     // its 20 faces, vertices on the same sphere
  const double h = 1.0 - kIcosahedronInradius;
  const CompareResult r = compare_ok(sphere, ico);
  // Sampling can only come short of the maximum; the fine sphere's facets sit
  // at most its sagitta (< 5e-5) inside the true sphere.
  EXPECT_LE(r.hausdorff.a_to_b, h + 1e-6);
  EXPECT_GE(r.hausdorff.a_to_b, h - 2e-4);
  EXPECT_LE(r.hausdorff.b_to_a, h + 1e-6);
  EXPECT_GE(r.hausdorff.b_to_a, h - 2e-4);
  EXPECT_EQ(r.hausdorff.symmetric, std::max(r.hausdorff.a_to_b, r.hausdorff.b_to_a));
  // Within one face of the icosahedron, the normal of the sphere above turns
  // away by at most the angle to a corner, acos(inradius) = 37.38 degrees.
  const double corner = std::acos(kIcosahedronInradius) * 180.0 / kPi;
  EXPECT_GT(r.normal_deviation_mean_deg.a_to_b, 5.0);
  EXPECT_LT(r.normal_deviation_p95_deg.a_to_b, corner + 0.5);
  EXPECT_EQ(r.a.components, 1u);
  EXPECT_EQ(r.b.triangles, 20u);

  // The icosahedron's mean distance to the sphere, 1 - |x| averaged over a
  // face, by a midpoint rule on 250,000 sub-triangles of one face.
  const float* v = ico.positions.data();
  const VertexIndex* t = ico.triangles.data();
  const int n = 500;
  double sum = 0;
  std::size_t count = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; i + j < n; ++j) {
      for (int up = 0; up < (i + j + 1 < n ? 2 : 1); ++up) {
        const double u = (i + (up ? 2.0 : 1.0) / 3.0) / n, w = (j + (up ? 2.0 : 1.0) / 3.0) / n;
        double q[3];
        for (int k = 0; k < 3; ++k)
          q[k] = v[3 * t[0] + k] + u * (v[3 * t[1] + k] - v[3 * t[0] + k]) + w * (v[3 * t[2] + k] - v[3 * t[0] + k]);
        sum += 1.0 - std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
        ++count;
      }
    }
  }
  // 300,000 area samples: the standard error of the mean is below 1e-4 (the
  // distance varies by ~0.045 over a face), and the fine sphere's facets
  // lower it by at most their sagitta.
  CompareOptions o;
  o.include_vertices = false;
  o.total_samples = 300000;
  const CompareResult area_only = compare_ok(sphere, ico, o);
  EXPECT_NEAR(area_only.mean_distance.b_to_a, sum / double(count), 4e-4);
}

// compare_meshes agrees with the independent reference over the very same
// sample points, to 1e-9 relative.
TEST(Compare, AgreesWithIndependentBruteForce) {
  struct Case {
    Mesh a, b;
    bool normals;  // random soups have no ties between triangles, so normals can be checked too
  };
  std::vector<Case> cases;
  cases.push_back({random_soup(40, 1), random_soup(60, 2), true});
  cases.push_back({random_soup(200, 3), random_soup(7, 4), true});
  {
    Mesh a = test::icosphere(2);
    Mesh b = test::uv_sphere(9, 13, 1.1f);
    test::jitter_radial(a, 0.05f, 5);
    test::jitter_radial(b, 0.05f, 6);
    cases.push_back({a, b, false});
  }
  cases.push_back({test::torus(16, 8), translated(test::torus(10, 6, 2.1f, 0.4f), 0.1f, 0.0f, 0.05f), false});
  CompareOptions o;
  o.min_samples = 3000;
  o.seed = 77;
  for (std::size_t c = 0; c < cases.size(); ++c) {
    SCOPED_TRACE("case " + std::to_string(c));
    const CompareResult r = compare_ok(cases[c].a, cases[c].b, o);
    const Reference ab = brute_force(cases[c].a, cases[c].b, o);
    const Reference ba = brute_force(cases[c].b, cases[c].a, o);
    EXPECT_EQ(r.samples_a_to_b, ab.n);
    EXPECT_EQ(r.samples_b_to_a, ba.n);
    expect_rel(r.hausdorff.a_to_b, ab.max, 1e-9, "hausdorff a_to_b");
    expect_rel(r.hausdorff.b_to_a, ba.max, 1e-9, "hausdorff b_to_a");
    expect_rel(r.mean_distance.a_to_b, ab.mean, 1e-9, "mean a_to_b");
    expect_rel(r.mean_distance.b_to_a, ba.mean, 1e-9, "mean b_to_a");
    expect_rel(r.rms_distance.a_to_b, ab.rms, 1e-9, "rms a_to_b");
    expect_rel(r.rms_distance.b_to_a, ba.rms, 1e-9, "rms b_to_a");
    expect_rel(r.mean_distance.symmetric, 0.5 * (ab.mean + ba.mean), 1e-9, "mean symmetric");
    expect_rel(r.rms_distance.symmetric, 0.5 * (ab.rms + ba.rms), 1e-9, "rms symmetric");
    expect_rel(r.hausdorff.symmetric, std::max(ab.max, ba.max), 1e-9, "hausdorff symmetric");
    if (cases[c].normals) {
      EXPECT_EQ(r.normal_samples_a_to_b, ab.normal_n);
      expect_rel(r.normal_deviation_mean_deg.a_to_b, ab.normal_mean, 1e-9, "normal mean a_to_b");
      expect_rel(r.normal_deviation_mean_deg.b_to_a, ba.normal_mean, 1e-9, "normal mean b_to_a");
    }
  }
}

// Large enough for the parallel BVH build and thousands of sample blocks.
TEST(Compare, SameResultForAnyThreadCount) {
  Mesh a = test::uv_sphere(160, 200);
  Mesh b = test::icosphere(5);
  test::jitter_radial(a, 0.01f, 8);
  test::jitter_radial(b, 0.01f, 9);
  CompareOptions o;
  o.threads = 1;
  const CompareResult one = compare_ok(a, b, o);
  const std::string want = compare_to_json(one);
  for (const int threads : {2, 3, 0}) {
    o.threads = threads;
    const CompareResult r = compare_ok(a, b, o);
    EXPECT_EQ(compare_to_json(r), want) << threads << " threads";
    EXPECT_EQ(r.hausdorff.a_to_b, one.hausdorff.a_to_b);
    EXPECT_EQ(r.mean_distance.a_to_b, one.mean_distance.a_to_b);
    EXPECT_EQ(r.rms_distance.b_to_a, one.rms_distance.b_to_a);
    EXPECT_EQ(r.normal_deviation_mean_deg.b_to_a, one.normal_deviation_mean_deg.b_to_a);
    EXPECT_EQ(r.normal_deviation_p95_deg.a_to_b, one.normal_deviation_p95_deg.a_to_b);
  }
}

TEST(Compare, SwappingMeshesSwapsDirections) {
  Mesh a = test::torus(40, 20);
  Mesh b = test::grid_with_hole(30, 10);
  test::jitter_radial(a, 0.02f, 3);
  const CompareResult ab = compare_ok(a, b);
  const CompareResult ba = compare_ok(b, a);
  const auto swapped = [](const Symmetric& x, const Symmetric& y) {
    EXPECT_EQ(x.a_to_b, y.b_to_a);
    EXPECT_EQ(x.b_to_a, y.a_to_b);
    EXPECT_EQ(x.symmetric, y.symmetric);
  };
  swapped(ab.hausdorff, ba.hausdorff);
  swapped(ab.mean_distance, ba.mean_distance);
  swapped(ab.rms_distance, ba.rms_distance);
  swapped(ab.hausdorff_percent, ba.hausdorff_percent);
  swapped(ab.normal_deviation_mean_deg, ba.normal_deviation_mean_deg);
  swapped(ab.normal_deviation_p95_deg, ba.normal_deviation_p95_deg);
  EXPECT_EQ(ab.diagonal, ba.diagonal);
  EXPECT_EQ(ab.samples_a_to_b, ba.samples_b_to_a);
  EXPECT_NE(ab.hausdorff.a_to_b, ab.hausdorff.b_to_a);  // the two directions really differ here
  EXPECT_EQ(ab.a.euler, 0);                             // torus
  EXPECT_EQ(ab.b.boundary_loops, 2u);                   // grid with a hole
  EXPECT_EQ(ba.a.boundary_loops, 2u);
  EXPECT_EQ(ba.b.euler, 0);
}

TEST(Compare, TopologySideBySide) {
  Mesh two = test::icosphere(1);
  const Mesh second = translated(test::icosphere(1), 5, 0, 0);
  const auto nv = static_cast<VertexIndex>(two.vertex_count());
  two.positions.insert(two.positions.end(), second.positions.begin(), second.positions.end());
  for (VertexIndex v : second.triangles) two.triangles.push_back(v + nv);
  const CompareResult r = compare_ok(two, test::grid_with_hole(10, 4));
  EXPECT_EQ(r.a.components, 2u);
  EXPECT_EQ(r.a.euler, 4);
  EXPECT_EQ(r.a.boundary_loops, 0u);
  EXPECT_EQ(r.b.components, 1u);
  EXPECT_EQ(r.b.boundary_loops, 2u);
  EXPECT_EQ(r.b.euler, 0);
  EXPECT_EQ(r.a.non_manifold_edges, 0u);
  CompareOptions o;
  o.topology = false;
  EXPECT_EQ(compare_ok(two, two, o).a.triangles, 0u);  // not computed
}

TEST(Compare, ErrorsNameTheMesh) {
  const Mesh good = test::icosphere(1);
  Mesh no_triangles;
  no_triangles.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  CompareOptions o;
  o.name_a = "first.ply";
  o.name_b = "second.ply";

  auto r = compare_meshes(Mesh{}, good, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(r.status().message().find("first.ply"), std::string::npos) << r.status().message();

  r = compare_meshes(good, no_triangles, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument);
  EXPECT_NE(r.status().message().find("second.ply"), std::string::npos) << r.status().message();

  Mesh bad_index = good;
  bad_index.triangles[4] = 1000;
  r = compare_meshes(good, bad_index, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidInput);
  EXPECT_NE(r.status().message().find("second.ply"), std::string::npos);

  Mesh nan = good;
  nan.positions[7] = std::numeric_limits<float>::quiet_NaN();
  r = compare_meshes(nan, good, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidInput);

  Mesh inf = good;
  inf.positions[0] = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(compare_meshes(good, inf, o).is_ok());

  CompareOptions negative;
  negative.samples_per_triangle = -1;
  EXPECT_EQ(compare_meshes(good, good, negative).status().code(), ErrorCode::InvalidArgument);
  CompareOptions threads;
  threads.threads = -2;
  EXPECT_EQ(compare_meshes(good, good, threads).status().code(), ErrorCode::InvalidArgument);
}

// A triangle with three times the area of another gets three times the samples.
TEST(Sampling, ProportionalToArea) {
  Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 10, 0, 0, 13, 0, 0, 10, 1, 0};
  m.triangles = {0, 1, 2, 3, 4, 5};
  CompareOptions o;
  o.total_samples = 4000;
  o.include_vertices = false;
  std::vector<std::uint32_t> tri_of;
  const std::vector<double> pts = sample_surface(m, o, &tri_of);
  ASSERT_EQ(pts.size(), 3u * 4000);
  ASSERT_EQ(tri_of.size(), 4000u);
  EXPECT_NEAR(double(std::count(tri_of.begin(), tri_of.end(), 0u)), 1000.0, 1.0);
  EXPECT_NEAR(double(std::count(tri_of.begin(), tri_of.end(), 1u)), 3000.0, 1.0);
  // Each point lies in its triangle (z = 0, and x inside the right one).
  for (std::size_t i = 0; i < tri_of.size(); ++i) {
    EXPECT_EQ(pts[3 * i + 2], 0.0);
    if (tri_of[i] == 0)
      EXPECT_LE(pts[3 * i] + pts[3 * i + 1], 1.0 + 1e-12);
    else
      EXPECT_GE(pts[3 * i], 10.0);
  }
  // Uniform inside the triangle: the mean is the centroid.
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < 1000; ++i) {
    mx += pts[3 * i];
    my += pts[3 * i + 1];
  }
  EXPECT_NEAR(mx / 1000, 1.0 / 3.0, 0.03);
  EXPECT_NEAR(my / 1000, 1.0 / 3.0, 0.03);
}

TEST(Sampling, CountsSeedsAndVertices) {
  const Mesh m = test::icosphere(5);  // 20,480 triangles, 10,242 vertices
  CompareOptions o;
  EXPECT_EQ(sample_surface(m, o).size(), 3u * (100000 + m.vertex_count()));  // the floor
  o.samples_per_triangle = 10;
  EXPECT_EQ(sample_surface(m, o).size(), 3u * (204800 + m.vertex_count()));
  o.include_vertices = false;
  EXPECT_EQ(sample_surface(m, o).size(), 3u * 204800);
  const std::vector<double> first = sample_surface(m, o);
  EXPECT_EQ(sample_surface(m, o), first);  // deterministic
  o.seed = 12345;
  EXPECT_NE(sample_surface(m, o), first);  // but seeded
  // An unreferenced vertex is not sampled.
  Mesh extra = m;
  extra.positions.insert(extra.positions.end(), {9, 9, 9});
  o.include_vertices = true;
  EXPECT_EQ(sample_surface(extra, o).size(), sample_surface(m, o).size());
}

// An unreferenced far-away vertex does not change the diagonal.
TEST(Compare, DiagonalIgnoresUnreferencedVertices) {
  const Mesh a = test::grid(4);
  Mesh b = translated(a, 0, 0, 1);
  const double want = compare_ok(a, b).diagonal;
  b.positions.insert(b.positions.end(), {100, 100, 100});
  EXPECT_EQ(compare_ok(a, b).diagonal, want);
  EXPECT_NEAR(want, std::sqrt(3.0), 1e-7);
}

TEST(CompareJson, HasTheDocumentedKeys) {
  const Mesh a = test::grid(6);
  const CompareResult r = compare_ok(a, translated(a, 0, 0, 0.5f));
  const auto j = nlohmann::json::parse(compare_to_json(r));
  for (const char* key :
       {"hausdorff", "mean_distance", "rms_distance", "normal_deviation_mean_deg", "normal_deviation_p95_deg"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    for (const char* dir : {"a_to_b", "b_to_a", "symmetric"}) ASSERT_TRUE(j[key].contains(dir)) << key << "." << dir;
  }
  EXPECT_DOUBLE_EQ(j["hausdorff"]["symmetric"].get<double>(), r.hausdorff.symmetric);
  EXPECT_DOUBLE_EQ(j["mean_distance"]["a_to_b"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["percent_of_diagonal"]["hausdorff"]["symmetric"].get<double>(), r.hausdorff_percent.symmetric);
  EXPECT_DOUBLE_EQ(j["diagonal"].get<double>(), r.diagonal);
  for (const char* side : {"a", "b"}) {
    ASSERT_TRUE(j.contains(side));
    for (const char* key : {"components", "boundary_loops", "euler", "non_manifold_edges", "triangles", "vertices"})
      EXPECT_TRUE(j[side].contains(key)) << side << "." << key;
  }
  EXPECT_EQ(j["a"]["boundary_loops"].get<int>(), 1);
  EXPECT_EQ(j["b"]["euler"].get<int>(), 1);
  const std::string text = compare_to_text(r);
  for (const char* row :
       {"Hausdorff", "Mean", "RMS", "Normal deviation", "Boundary loops", "Euler", "Components", "Non-manifold edges"})
    EXPECT_NE(text.find(row), std::string::npos) << row;
}

}  // namespace
}  // namespace pare::metrics
