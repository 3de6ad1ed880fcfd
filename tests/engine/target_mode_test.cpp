// Target mode: a reachable target is reached (every threshold follows the
// level), zero-area input triangles go, and the error the engine reports
// bounds the distance of every original vertex to the output.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "common/shapes.h"
#include "engine_fixtures.h"

using namespace pare;

namespace {

engine::Parameters at_ratio(const Mesh& m, double ratio) {
  engine::ParameterSpec spec;
  spec.ratio = ratio;
  return engine::resolve(spec, compute_bounds(m.positions).diagonal(), m.triangle_count());
}

// A sphere folded like a cortex: radial ridges whose neighbouring normals
// differ by far more than the default 60 degrees of normal variation.
Mesh folded_sphere() {
  Mesh m = test::icosphere(5);
  for (std::size_t i = 0; i < m.positions.size(); i += 3) {
    float* p = &m.positions[i];
    const double r = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]);
    const double theta = std::acos(p[2] / r), phi = std::atan2(p[1], p[0]);
    const double s = 1.0 + 0.12 * std::sin(14 * theta) * std::sin(14 * phi);
    for (int k = 0; k < 3; ++k) p[k] = float(p[k] * s);
  }
  return m;
}

// Moves every `every`-th vertex onto one of its neighbours, as Marching Cubes
// does where a voxel equals the iso value: zero-length edges, and two
// zero-area triangles at each.
Mesh with_coincident_vertices(Mesh m, std::size_t every) {
  std::set<VertexIndex> moved;
  for (std::size_t t = 0; t < m.triangle_count(); ++t) {
    const VertexIndex a = m.triangles[3 * t], b = m.triangles[3 * t + 1];
    if (a % every != 0 || moved.count(a) || moved.count(b)) continue;
    for (int k = 0; k < 3; ++k) m.positions[3 * a + k] = m.positions[3 * b + k];
    moved.insert(a);
    moved.insert(b);
  }
  return m;
}

// Moves the corners of every `every`-th triangle onto its first, apart from
// one another, as Marching Cubes does where a voxel equal to the iso value
// lies on several cube edges: three coincident vertices, a triangle with no
// area at all, and a zero-area triangle beside each of its edges.
Mesh with_collapsed_triangles(Mesh m, std::size_t every) {
  std::vector<std::set<VertexIndex>> ring(m.vertex_count());
  for (std::size_t t = 0; t < m.triangle_count(); ++t)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) ring[m.triangles[3 * t + j]].insert(m.triangles[3 * t + k]);
  std::set<VertexIndex> taken;  // moved, or beside a moved vertex
  for (std::size_t t = 0; t < m.triangle_count(); t += every) {
    const VertexIndex* c = &m.triangles[3 * t];
    if (taken.count(c[0]) || taken.count(c[1]) || taken.count(c[2])) continue;
    for (int j = 1; j < 3; ++j)
      for (int k = 0; k < 3; ++k) m.positions[3 * c[j] + k] = m.positions[3 * c[0] + k];
    for (int j = 0; j < 3; ++j) taken.insert(ring[c[j]].begin(), ring[c[j]].end());
  }
  return m;
}

double distance2_to_triangle(const float* p, const float* a, const float* b, const float* c) {
  // Closest point by barycentric clamping over the three edges and the face.
  auto sub = [](const float* x, const float* y, double* o) {
    for (int k = 0; k < 3; ++k) o[k] = double(x[k]) - double(y[k]);
  };
  auto dot = [](const double* x, const double* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  double ab[3], ac[3], ap[3];
  sub(b, a, ab);
  sub(c, a, ac);
  sub(p, a, ap);
  const double d00 = dot(ab, ab), d01 = dot(ab, ac), d11 = dot(ac, ac), d20 = dot(ap, ab), d21 = dot(ap, ac);
  const double den = d00 * d11 - d01 * d01;
  if (den > 0) {
    const double v = (d11 * d20 - d01 * d21) / den, w = (d00 * d21 - d01 * d20) / den;
    if (v >= 0 && w >= 0 && v + w <= 1) {
      double q[3];
      for (int k = 0; k < 3; ++k) q[k] = ap[k] - v * ab[k] - w * ac[k];
      return dot(q, q);
    }
  }
  auto seg = [&](const float* x, const float* y) {
    double xy[3], xp[3];
    sub(y, x, xy);
    sub(p, x, xp);
    const double l = dot(xy, xy);
    const double t = l > 0 ? std::clamp(dot(xp, xy) / l, 0.0, 1.0) : 0.0;
    double q[3];
    for (int k = 0; k < 3; ++k) q[k] = xp[k] - t * xy[k];
    return dot(q, q);
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

// The distance of point p to the nearest triangle of an output.
double distance_to(const float* p, const engine::Output& o) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < o.triangles.size(); t += 3)
    best =
        std::min(best, distance2_to_triangle(p, &o.positions[3 * o.triangles[t]], &o.positions[3 * o.triangles[t + 1]],
                                             &o.positions[3 * o.triangles[t + 2]]));
  return std::sqrt(best);
}

}  // namespace

TEST(TargetMode, AFoldedSurfaceReachesItsTargetWithTheNormalCriterionOn) {
  const Mesh in = folded_sphere();
  for (double ratio : {8.5, 20.0}) {
    const engine::Parameters p = at_ratio(in, ratio);
    ASSERT_TRUE(p.normal_criterion);
    const engine::Output o = engine::decimate(test::input_of(in), p);
    EXPECT_TRUE(o.stats.target_met) << ratio;
    EXPECT_LE(o.triangles.size() / 3, p.target_triangles) << ratio;
    const auto a = metrics::analyze_topology(in), b = metrics::analyze_topology(test::mesh_of(o));
    EXPECT_EQ(b.euler, a.euler) << ratio;
    EXPECT_EQ(b.non_manifold_edges, 0u) << ratio;
  }
}

TEST(TargetMode, CornersGoWhenTheTargetNeedsThem) {
  // At a 2 degree feature angle every vertex of a coarse sphere is a CORNER:
  // the fixed mode removes nothing, target mode relaxes the angle until it can.
  const Mesh in = test::icosphere(2);
  engine::Parameters p = at_ratio(in, 4.0);
  p.feature_angle = 2;
  const auto classes = engine::classify_vertices(test::input_of(in), p);
  std::size_t corners = 0;
  for (engine::VertexClass c : classes) corners += c == engine::VertexClass::Corner;
  ASSERT_EQ(corners, in.vertex_count());
  const engine::Output o = engine::decimate(test::input_of(in), p);
  EXPECT_TRUE(o.stats.target_met);
  EXPECT_LE(o.triangles.size() / 3, p.target_triangles);
  EXPECT_EQ(metrics::analyze_topology(test::mesh_of(o)).euler, 2);

  engine::Parameters fixed = p;
  fixed.target_triangles = 0;
  EXPECT_EQ(engine::decimate(test::input_of(in), fixed).triangles.size(), in.triangles.size());
}

// The input's zero-area triangles go at 2:1 and 8.5:1 (and with fixed
// thresholds too, if `fixed`), with the topology kept.
void expect_zero_area_triangles_go(const Mesh& in, bool fixed) {
  const auto a = metrics::analyze_topology(in);
  ASSERT_GT(a.degenerate_triangles, 100u);
  std::vector<engine::Parameters> runs = {at_ratio(in, 2.0), at_ratio(in, 8.5), at_ratio(in, 8.5)};
  // On a quantized output's grid (Draco's), whose fills have a test of their own.
  const Bounds box = compute_bounds(in.positions);
  for (int k = 0; k < 3; ++k) runs.back().output_grid.origin[k] = box.min[k];
  runs.back().output_grid.inverse_step = float(2047.0 / box.diagonal());
  if (fixed) {
    runs.push_back(at_ratio(in, 2.0));
    runs.back().target_triangles = 0;
  }
  for (const engine::Parameters& p : runs) {
    const engine::Output o = engine::decimate(test::input_of(in), p);
    const std::string what = p.target_triangles ? std::to_string(p.target_triangles) + " triangles" : "fixed";
    if (p.target_triangles) {
      EXPECT_TRUE(o.stats.target_met) << what;
    }
    EXPECT_LT(o.triangles.size(), in.triangles.size()) << what;
    const auto b = metrics::analyze_topology(test::mesh_of(o));
    EXPECT_EQ(b.degenerate_triangles, 0u) << what;
    EXPECT_EQ(b.euler, a.euler) << what;
    EXPECT_EQ(b.non_manifold_edges, 0u) << what;
    EXPECT_EQ(b.non_manifold_vertices, 0u) << what;
    EXPECT_EQ(b.duplicate_triangles, 0u) << what;
  }
}

TEST(TargetMode, ZeroAreaTrianglesOfTheInputGo) {
  expect_zero_area_triangles_go(with_coincident_vertices(test::icosphere(4), 5), false);
}

// Three coincident vertices held one another (every fill of one had a
// triangle on the zero-length edge between the other two, which was refused
// for its zero area), and with them every vertex around them. With the
// paper's fixed thresholds too: a split line may end at a vertex whose twin
// is beside it, and a twin goes onto its twin whatever its distance.
TEST(TargetMode, ThreeCoincidentVerticesGoToo) {
  expect_zero_area_triangles_go(with_collapsed_triangles(test::icosphere(4), 7), true);
}

TEST(TargetMode, TheReportedErrorBoundsEveryOriginalVertex) {
  Mesh in = test::icosphere(4);
  test::jitter_radial(in, 0.02f, 9);
  const engine::Output o = engine::decimate(test::input_of(in), at_ratio(in, 10.0));
  ASSERT_TRUE(o.stats.target_met);
  const double bound = o.stats.max_accumulated_error;
  ASSERT_GT(bound, 0.0);
  double worst = 0;
  for (std::size_t v = 0; v < in.vertex_count(); ++v) worst = std::max(worst, distance_to(&in.positions[3 * v], o));
  EXPECT_LE(worst, bound * (1 + 1e-6) + 1e-7);
  // The bound is the measured error, not a sum of steps: it is met closely.
  EXPECT_GT(worst, 0.5 * bound);
}

namespace {

// The largest distance of the given points to a mesh.
double farthest(const float* pts, std::size_t n, const engine::Output& o) {
  double worst = 0;
  for (std::size_t v = 0; v < n; ++v) worst = std::max(worst, distance_to(&pts[3 * v], o));
  return worst;
}

}  // namespace

// A second pass (a chunk seam pass) given the vertices the first removed,
// each under the triangle it was attached to, bounds their distance too;
// without them it measures against the first pass's output alone.
TEST(TargetMode, AnEarlierPassesAttachedVerticesCountInTheError) {
  Mesh in = test::icosphere(4);
  test::jitter_radial(in, 0.02f, 9);
  const std::size_t nv = in.vertex_count();
  engine::Input first_in = test::input_of(in);
  first_in.report_attached = true;
  const engine::Output first = engine::decimate(first_in, at_ratio(in, 3.0));
  ASSERT_EQ(first.attached_to.size(), nv);
  std::vector<float> pos = first.positions;
  std::vector<std::uint32_t> attached(first.positions.size() / 3, kInvalidVertex);
  for (std::size_t v = 0; v < nv; ++v) {
    if (first.vertex_map[v] != kInvalidVertex) {
      EXPECT_EQ(first.attached_to[v], kInvalidVertex) << v;
      continue;
    }
    ASSERT_LT(first.attached_to[v], first.triangles.size() / 3) << "removed vertex " << v << " is under no triangle";
    pos.insert(pos.end(), &in.positions[3 * v], &in.positions[3 * v] + 3);
    attached.push_back(first.attached_to[v]);
  }
  ASSERT_GT(attached.size(), first.positions.size() / 3);

  engine::Parameters p = at_ratio(in, 10.0);
  double measured[2] = {0, 0};  // the second pass's largest removal cost, without and with the points
  for (bool hand_on : {true, false}) {
    engine::Input second_in;
    second_in.positions = pos;
    second_in.triangles = first.triangles;
    if (hand_on) second_in.attached_to = attached;
    second_in.report_attached = true;
    second_in.reference_diagonal = compute_bounds(in.positions).diagonal();
    const engine::Output second = engine::decimate(second_in, p);
    ASSERT_TRUE(second.stats.target_met);
    const double bound = std::max(first.stats.max_accumulated_error, second.stats.max_accumulated_error);
    measured[hand_on] = second.stats.max_accumulated_error;
    if (hand_on) {
      EXPECT_LE(farthest(in.positions.data(), nv, second), bound * (1 + 1e-6) + 1e-7);
      // The points go on to the second pass's triangles.
      for (std::size_t v = first.positions.size() / 3; v < pos.size() / 3; ++v)
        ASSERT_LT(second.attached_to[v], second.triangles.size() / 3) << v;
    }
  }
  // note: a removal costs the root of its points' summed squared distances,
  // which bounds the farthest by a margin, so a pass that ignores the points
  // still stays within the bound here; what shows they count is the cost
  // they add (measured: 0.0496 mm with them, 0.0311 mm without, when the
  // test was written; 0.0570 and 0.0433 before the distances were measured
  // in vectors, 0.0563 and 0.0436 since).
  EXPECT_GT(measured[1], 1.2 * measured[0]) << "the first pass's removed vertices went unmeasured";
}

TEST(TargetMode, TheCheapestVertexGoesFirst) {
  // A flat grid with one bump: at a mild ratio the bump keeps its vertices
  // and the flat part pays for the whole target.
  Mesh in = test::grid(60);
  std::vector<std::uint8_t> bump(in.vertex_count(), 0);
  for (std::size_t v = 0; v < in.vertex_count(); ++v) {
    float* p = &in.positions[3 * v];
    const double dx = p[0] - 0.5, dy = p[1] - 0.5, r2 = dx * dx + dy * dy;
    if (r2 < 0.01) {
      p[2] = float(0.05 * std::cos(r2 * 157.0));
      bump[v] = 1;
    }
  }
  const engine::Output o = engine::decimate(test::input_of(in), at_ratio(in, 3.0));
  ASSERT_TRUE(o.stats.target_met);
  std::size_t bump_in = 0, bump_kept = 0;
  for (std::size_t v = 0; v < in.vertex_count(); ++v)
    if (bump[v]) {
      ++bump_in;
      bump_kept += o.vertex_map[v] != kInvalidVertex;
    }
  EXPECT_GT(double(bump_kept), 0.9 * double(bump_in));
}

// After each level and at the end, an edge whose other diagonal lies nearer
// the removed vertices attached to its two triangles is swapped: the output
// lies nearer the input, and the topology stays exact.
TEST(TargetMode, EdgeSwapsBringTheSurfaceNearerTheRemovedVertices) {
  for (const bool folded : {false, true}) {
    Mesh in = folded ? folded_sphere() : test::icosphere(4);
    if (!folded) test::jitter_radial(in, 0.02f, 9);
    engine::Parameters p = at_ratio(in, 8.5);
    ASSERT_TRUE(p.flip_edges);
    const engine::Output with = engine::decimate(test::input_of(in), p);
    p.flip_edges = false;
    const engine::Output without = engine::decimate(test::input_of(in), p);
    EXPECT_GT(with.stats.flips, 0u) << folded;
    EXPECT_EQ(without.stats.flips, 0u) << folded;
    auto mean_distance = [&](const engine::Output& o) {
      double sum = 0;
      for (std::size_t v = 0; v < in.vertex_count(); ++v) sum += distance_to(&in.positions[3 * v], o);
      return sum / double(in.vertex_count());
    };
    const double m_with = mean_distance(with), m_without = mean_distance(without);
    std::printf("%s: mean distance %.6f with swaps, %.6f without (%llu swaps)\n", folded ? "folded" : "jittered",
                m_with, m_without, static_cast<unsigned long long>(with.stats.flips));
    EXPECT_LT(m_with, m_without) << folded;
    EXPECT_TRUE(with.stats.target_met) << folded;
    const auto a = metrics::analyze_topology(in), b = metrics::analyze_topology(test::mesh_of(with));
    EXPECT_EQ(b.euler, a.euler) << folded;
    EXPECT_EQ(b.boundary_loops, a.boundary_loops) << folded;
    EXPECT_EQ(b.non_manifold_edges, 0u) << folded;
    EXPECT_EQ(b.duplicate_triangles, 0u) << folded;
    EXPECT_EQ(b.degenerate_triangles, 0u) << folded;
  }
}

// A level can hold most of the work, so a Stepper tells its live triangles
// as it goes: every few thousand vertices tried, falling, never below the
// stop, and the output is the same bytes with or without the listener.
TEST(TargetMode, AStepperReportsItsTrianglesWithinALevel) {
  const Mesh in = test::icosphere(6);  // 81,920 triangles
  engine::Parameters p = at_ratio(in, 4.0);
  const engine::Schedule sch = engine::target_schedule(p, compute_bounds(in.positions).diagonal());
  engine::Stepper quiet(test::input_of(in), p, sch.initial), told(test::input_of(in), p, sch.initial);
  const std::uint64_t stop = p.target_triangles;
  std::vector<std::uint64_t> heard;
  double level = sch.initial;
  while (told.live_triangles() > stop && level < sch.max) {
    quiet.run_level(level, stop);
    told.run_level(level, stop, nullptr, [&](std::uint64_t n) { heard.push_back(n); });
    level += sch.step;
  }
  ASSERT_GE(heard.size(), 4u) << "one report per few thousand vertices tried";
  for (std::size_t i = 0; i < heard.size(); ++i) {
    EXPECT_GE(heard[i], stop);
    EXPECT_LE(heard[i], in.triangle_count());
    if (i > 0) {
      EXPECT_LE(heard[i], heard[i - 1]);
    }
  }
  EXPECT_GE(heard.back(), told.live_triangles());
  const engine::Output a = quiet.finish(), b = told.finish();
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.vertex_map, b.vertex_map);
}
