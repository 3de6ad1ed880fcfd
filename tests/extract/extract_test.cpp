// Isosurface extraction: topology and accuracy on analytic distance fields,
// orientation, exact-iso and random stress volumes, world transforms, and the
// streaming contract (slab and thread count never change the output).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <vector>

#include "cube_table.h"  // extract's documented internal header
#include "pare/core/volume.h"
#include "pare/extract/extract.h"
#include "pare/io/volume_io.h"
#include "pare/metrics/topology.h"

namespace pare::extract {
namespace {

// A float volume of dims n with f(i, j, k) evaluated at voxel indices.
Volume field(std::uint64_t nx, std::uint64_t ny, std::uint64_t nz,
             const std::function<double(double, double, double)>& f) {
  Volume v;
  v.dims = {nx, ny, nz};
  v.type = ScalarType::Float32;
  v.data.resize(nx * ny * nz * sizeof(float));
  float* p = reinterpret_cast<float*>(v.data.data());
  for (std::uint64_t k = 0; k < nz; ++k)
    for (std::uint64_t j = 0; j < ny; ++j)
      for (std::uint64_t i = 0; i < nx; ++i) *p++ = float(f(double(i), double(j), double(k)));
  return v;
}

double signed_volume(const Mesh& m) {
  double s = 0;
  for (std::size_t t = 0; t < m.triangle_count(); ++t) {
    const float* a = &m.positions[3 * m.triangles[3 * t]];
    const float* b = &m.positions[3 * m.triangles[3 * t + 1]];
    const float* c = &m.positions[3 * m.triangles[3 * t + 2]];
    s += (double(a[0]) * (double(b[1]) * c[2] - double(b[2]) * c[1]) -
          double(a[1]) * (double(b[0]) * c[2] - double(b[2]) * c[0]) +
          double(a[2]) * (double(b[0]) * c[1] - double(b[1]) * c[0])) /
         6.0;
  }
  return s;
}

// Closed, manifold, consistently oriented, no collapsed triangles.
void expect_clean_closed(const metrics::TopologyStats& t) {
  EXPECT_GT(t.triangles, 0u);
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_EQ(t.non_manifold_edges, 0u);
  EXPECT_EQ(t.non_manifold_vertices, 0u);
  EXPECT_EQ(t.inconsistently_oriented_edges, 0u);
  EXPECT_EQ(t.degenerate_triangles, 0u);
  EXPECT_EQ(t.duplicate_triangles, 0u);
  EXPECT_EQ(t.unreferenced_vertices, 0u);
}

Mesh extract_ok(const Volume& v, ExtractOptions o) {
  auto r = extract_mesh(v, o);
  EXPECT_TRUE(r.is_ok()) << r.status().message();
  return r ? std::move(r).value() : Mesh{};
}

TEST(CubeTable, EveryCaseTriangulatesWithCellPrivateDiagonals) {
  const auto& t = detail::cube_table();
  EXPECT_TRUE(t.all_manifold);
  // Centre vertices are the exception (a sheet crossing one ambiguous face twice).
  EXPECT_GT(t.centered_cases, 0);
  EXPECT_LT(t.centered_cases, 200);
  for (int c = 0; c < 256; ++c) EXPECT_EQ(t.cases[std::size_t(c)].centers, 0) << "no ambiguity, no centre: " << c;
  for (int c = 1; c < 255; ++c) EXPECT_GT(t.cases[std::size_t(c)].triangles, 0) << "case " << c;
  EXPECT_EQ(t.cases[0].triangles, 0);
  EXPECT_EQ(t.cases[255].triangles, 0);
  // One corner inside: one triangle; a whole face inside: a quad.
  EXPECT_EQ(t.cases[1].triangles, 1);
  EXPECT_EQ(t.cases[0x0F].triangles, 2);
}

// Sphere of radius 10 voxels as f = R - |x - c|, inside positive. The error of
// linear interpolation of f along an edge is at most h^2 max|f''| / 8 = 1 / (8 R)
// voxel in f, and f is a distance, so vertices lie within 1/80 voxel of the
// sphere; the bound checked is 0.02 voxel (0.2% of the radius).
TEST(Extract, SphereIsClosedGenusZeroAndAccurate) {
  const double R = 10, c = 15.3;
  const Volume v = field(32, 32, 32, [&](double x, double y, double z) {
    return R - std::sqrt((x - c) * (x - c) + (y - c) * (y - c) + (z - c) * (z - c));
  });
  const Mesh m = extract_ok(v, {});
  const auto t = metrics::analyze_topology(m);
  expect_clean_closed(t);
  EXPECT_EQ(t.euler, 2);
  EXPECT_EQ(t.components, 1u);
  double worst = 0;
  for (std::size_t i = 0; i < m.vertex_count(); ++i) {
    const double dx = m.positions[3 * i] - c, dy = m.positions[3 * i + 1] - c, dz = m.positions[3 * i + 2] - c;
    worst = std::max(worst, std::fabs(std::sqrt(dx * dx + dy * dy + dz * dz) - R));
  }
  EXPECT_LT(worst, 0.02);
  const double vol = signed_volume(m);
  EXPECT_GT(vol, 0) << "outward orientation gives a positive signed volume";
  EXPECT_NEAR(vol, 4.0 / 3.0 * M_PI * R * R * R, 0.01 * 4.0 / 3.0 * M_PI * R * R * R);
}

// Torus, major radius 12, minor 5 voxels: genus 1. Same bound as the sphere
// with the tube's radius: 1 / (8 * 5) = 0.025; checked 0.035 voxel.
TEST(Extract, TorusIsClosedGenusOneAndAccurate) {
  const double R = 12, r = 5, cx = 20.2, cy = 19.7, cz = 9.6;
  auto dist = [&](double x, double y, double z) {
    const double q = std::sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy)) - R;
    return std::sqrt(q * q + (z - cz) * (z - cz));
  };
  const Volume v = field(41, 40, 20, [&](double x, double y, double z) { return r - dist(x, y, z); });
  const Mesh m = extract_ok(v, {});
  const auto t = metrics::analyze_topology(m);
  expect_clean_closed(t);
  EXPECT_EQ(t.euler, 0);
  EXPECT_EQ(t.components, 1u);
  double worst = 0;
  for (std::size_t i = 0; i < m.vertex_count(); ++i)
    worst = std::max(worst, std::fabs(dist(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]) - r));
  EXPECT_LT(worst, 0.035);
  EXPECT_GT(signed_volume(m), 0);
}

// Values 0, 1, 2 at random with iso 1: a third of the voxels sit exactly on
// the isovalue, and every face and interior ambiguity occurs many times.
TEST(Extract, VoxelsExactlyAtIsoStayManifold) {
  std::uint32_t seed = 12345;
  const Volume v = field(24, 20, 22, [&](double, double, double) {
    seed = seed * 1664525u + 1013904223u;
    return double((seed >> 16) % 3);
  });
  ExtractOptions o;
  o.iso = 1.0;
  const Mesh m = extract_ok(v, o);
  const auto t = metrics::analyze_topology(m);
  expect_clean_closed(t);
  EXPECT_GT(t.components, 1u);
  // Each component is closed, so the Euler characteristic is even.
  EXPECT_EQ(t.euler % 2, 0);
}

// Continuous random values exercise the asymptotic decider on every face kind.
TEST(Extract, RandomFieldIsManifoldAndDeterministic) {
  std::uint32_t seed = 99;
  const Volume v = field(30, 25, 28, [&](double, double, double) {
    seed = seed * 1664525u + 1013904223u;
    return double(seed >> 8) / double(1u << 24);
  });
  ExtractOptions o;
  o.iso = 0.5;
  const Mesh a = extract_ok(v, o);
  expect_clean_closed(metrics::analyze_topology(a));
  o.threads = 0;
  o.slab_slices = 3;
  const Mesh b = extract_ok(v, o);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.triangles, b.triangles);
}

// A surface touching the volume's edge still closes there (outside the volume is outside).
TEST(Extract, SolidTouchingTheBoundaryIsClosed) {
  const Volume v = field(6, 5, 4, [](double, double, double) { return 7.0; });
  ExtractOptions o;
  o.iso = 3.0;
  const Mesh m = extract_ok(v, o);
  const auto t = metrics::analyze_topology(m);
  expect_clean_closed(t);
  EXPECT_EQ(t.euler, 2);
  EXPECT_GT(signed_volume(m), 0);
}

// Anisotropic spacing and a mirrored axis: the sphere is round in mm, centred
// where the affine puts it, and still outward.
TEST(Extract, AnisotropicSpacingAndFlippedAffine) {
  const double sx = 0.8, sy = 1.1, sz = 1.6, R = 9.0;
  Volume v;
  const double ox = 30, oy = -5, oz = 2;  // world of voxel (0,0,0); x runs toward -x
  auto world = [&](double i, double j, double k) {
    return std::array<double, 3>{ox - sx * i, oy + sy * j, oz + sz * k};
  };
  const double cw[3] = {ox - sx * 15.2, oy + sy * 12.1, oz + sz * 7.7};
  v = field(32, 26, 17, [&](double i, double j, double k) {
    const auto w = world(i, j, k);
    return R - std::sqrt((w[0] - cw[0]) * (w[0] - cw[0]) + (w[1] - cw[1]) * (w[1] - cw[1]) +
                         (w[2] - cw[2]) * (w[2] - cw[2]));
  });
  v.affine = {-sx, 0, 0, ox, 0, sy, 0, oy, 0, 0, sz, oz};
  v.update_spacing();
  ASSERT_LT(v.determinant(), 0);
  const Mesh m = extract_ok(v, {});
  const auto t = metrics::analyze_topology(m);
  expect_clean_closed(t);
  EXPECT_EQ(t.euler, 2);
  EXPECT_GT(signed_volume(m), 0) << "the winding is flipped with the mirroring affine";
  double worst = 0;
  for (std::size_t i = 0; i < m.vertex_count(); ++i) {
    double d2 = 0;
    for (int a = 0; a < 3; ++a) d2 += (m.positions[3 * i + a] - cw[a]) * (m.positions[3 * i + a] - cw[a]);
    worst = std::max(worst, std::fabs(std::sqrt(d2) - R));
  }
  // 1 / (8 R) per unit edge, scaled by the longest edge squared: 1.6^2 / 72 = 0.036 mm.
  EXPECT_LT(worst, 0.05);
}

// A sink that checks the streaming contract and records what it got.
class CheckingSink final : public SurfaceSink {
 public:
  Status add_vertices(VertexIndex first, std::span<const float> xyz) override {
    EXPECT_EQ(first, mesh.vertex_count());
    EXPECT_EQ(xyz.size() % 3, 0u);
    mesh.positions.insert(mesh.positions.end(), xyz.begin(), xyz.end());
    return Status::ok();
  }
  Status add_triangles(std::span<const VertexIndex> abc) override {
    for (VertexIndex v : abc) {
      EXPECT_LT(v, mesh.vertex_count());
      EXPECT_GE(v, first_live) << "a triangle refers to a vertex the sink was told is finished";
    }
    mesh.triangles.insert(mesh.triangles.end(), abc.begin(), abc.end());
    return Status::ok();
  }
  Status slab_done(VertexIndex live) override {
    EXPECT_GE(live, first_live);
    EXPECT_LE(live, mesh.vertex_count());
    first_live = live;
    ++slabs;
    return Status::ok();
  }
  Mesh mesh;
  VertexIndex first_live = 0;
  int slabs = 0;
};

TEST(Extract, StreamingOutputEqualsInCoreForAnySlabAndThreads) {
  const double c = 11.4;
  const Volume v = field(24, 23, 26, [&](double x, double y, double z) {
    return 9 - std::sqrt((x - c) * (x - c) + 1.3 * (y - c) * (y - c) + (z - 12.7) * (z - 12.7)) +
           0.8 * std::sin(x) * std::cos(y * 0.7);
  });
  for (double sigma : {0.0, 1.2}) {
    ExtractOptions o;
    o.smooth_sigma_mm = sigma;
    const Mesh ref = extract_ok(v, o);
    expect_clean_closed(metrics::analyze_topology(ref));
    for (std::uint32_t slab : {1u, 4u, 7u, 100u})
      for (int threads : {1, 2, 0}) {
        o.slab_slices = slab;
        o.threads = threads;
        CheckingSink sink;
        auto r = extract_surface(v, o, sink);
        ASSERT_TRUE(r.is_ok()) << r.status().message();
        EXPECT_EQ(sink.mesh.positions, ref.positions)
            << "sigma " << sigma << " slab " << slab << " threads " << threads;
        EXPECT_EQ(sink.mesh.triangles, ref.triangles)
            << "sigma " << sigma << " slab " << slab << " threads " << threads;
        EXPECT_EQ(std::uint64_t(sink.slabs), r->slabs);
        EXPECT_EQ(r->triangles, ref.triangle_count());
      }
  }
}

TEST(Extract, SmoothedNoisyBallIsOneClosedSphere) {
  std::uint32_t seed = 7;
  const double c = 12;
  const Volume v = field(25, 25, 25, [&](double x, double y, double z) {
    seed = seed * 1664525u + 1013904223u;
    const double noise = (double(seed >> 8) / double(1u << 24) - 0.5) * 3.0;
    return 100.0 * (9 - std::sqrt((x - c) * (x - c) + (y - c) * (y - c) + (z - c) * (z - c)) > 0) + noise;
  });
  ExtractOptions o;
  o.iso = 50;
  o.smooth_sigma_mm = 1.0;
  const Mesh smooth = extract_ok(v, o);
  const auto t = metrics::analyze_topology(smooth);
  expect_clean_closed(t);
  EXPECT_EQ(t.components, 1u);
  EXPECT_EQ(t.euler, 2);
  EXPECT_GT(signed_volume(smooth), 0);
}

TEST(Extract, LargestComponentKeepsTheBigSphere) {
  const Volume v = field(40, 20, 20, [](double x, double y, double z) {
    const double a = 7 - std::sqrt((x - 10) * (x - 10) + (y - 10) * (y - 10) + (z - 10) * (z - 10));
    const double b = 3 - std::sqrt((x - 30) * (x - 30) + (y - 10) * (y - 10) + (z - 10) * (z - 10));
    return std::max(a, b);
  });
  ExtractOptions o;
  const Mesh both = extract_ok(v, o);
  EXPECT_EQ(metrics::analyze_topology(both).components, 2u);
  o.largest_component = true;
  ExtractStats st;
  auto r = extract_mesh(v, o, &st);
  ASSERT_TRUE(r.is_ok());
  const auto t = metrics::analyze_topology(r.value());
  expect_clean_closed(t);
  EXPECT_EQ(t.components, 1u);
  EXPECT_EQ(st.components, 2u);
  EXPECT_GT(st.dropped_triangles, 0u);
  for (std::size_t i = 0; i < r->vertex_count(); ++i) EXPECT_LT(r->positions[3 * i], 20.0f);
}

TEST(Extract, ScaledIntegerVolumeUsesScaledIso) {
  // int16 with slope 0.5 and intercept -100: raw 300 means 50.
  Volume v;
  v.dims = {12, 12, 12};
  v.type = ScalarType::Int16;
  v.slope = 0.5;
  v.intercept = -100;
  v.data.resize(12 * 12 * 12 * 2);
  for (std::uint64_t n = 0; n < v.voxel_count(); ++n) {
    const std::uint64_t i = n % 12, j = (n / 12) % 12, k = n / 144;
    const std::int16_t raw = (i > 3 && i < 8 && j > 3 && j < 8 && k > 3 && k < 8) ? 400 : 0;
    std::memcpy(v.data.data() + 2 * n, &raw, 2);
  }
  ExtractOptions o;
  o.iso = 40;  // raw 280
  const Mesh m = extract_ok(v, o);
  const auto t = metrics::analyze_topology(m);
  expect_clean_closed(t);
  EXPECT_EQ(t.euler, 2);
  // raw 0 -> -100, raw 400 -> 100: the crossing sits 0.7 of the way from outside.
  const Bounds b = compute_bounds(m.positions);
  EXPECT_NEAR(b.min[0], 3.7, 1e-4);
  EXPECT_NEAR(b.max[0], 7.3, 1e-4);
}

TEST(Extract, BadArgumentsAreErrors) {
  const Volume v = field(4, 4, 4, [](double, double, double) { return 1.0; });
  ExtractOptions o;
  o.iso = std::nan("");
  EXPECT_EQ(extract_mesh(v, o).status().code(), ErrorCode::InvalidArgument);
  o.iso = 0;
  o.smooth_sigma_mm = -1;
  EXPECT_EQ(extract_mesh(v, o).status().code(), ErrorCode::InvalidArgument);
  o.smooth_sigma_mm = 1000;
  EXPECT_EQ(extract_mesh(v, o).status().code(), ErrorCode::InvalidArgument);
  Volume empty;
  EXPECT_EQ(extract_mesh(empty, {}).status().code(), ErrorCode::InvalidArgument);
  CancelToken cancel;
  cancel.cancel();
  EXPECT_EQ(extract_mesh(v, {}, nullptr, {}, &cancel).status().code(), ErrorCode::Cancelled);
}

// The demo's input: the skin of the Colin27 MRI head (Debian's mricron-data).
TEST(ExtractRealData, Ch2SkinIsClosedAndManifold) {
  const std::string path = "/usr/share/mricron/templates/ch2.nii.gz";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "mricron-data is not installed";
  auto vol = io::read_volume(path);
  ASSERT_TRUE(vol.is_ok()) << vol.status().message();
  ExtractOptions o;
  o.iso = 25;
  o.smooth_sigma_mm = 1.1;  // as `pare demo`
  o.largest_component = true;
  o.threads = 0;
  auto m = extract_mesh(vol.value(), o);
  ASSERT_TRUE(m.is_ok());
  const auto t = metrics::analyze_topology(m.value());
  expect_clean_closed(t);
  EXPECT_EQ(t.components, 1u);
  EXPECT_GT(t.triangles, 700000u);
  EXPECT_LT(t.triangles, 1100000u);
  EXPECT_GT(signed_volume(m.value()), 0);
}

}  // namespace
}  // namespace pare::extract
