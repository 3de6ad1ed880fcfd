// Decimation of a voxel staircase: a Marching Cubes surface of a binary
// volume, where every step is a 45 or 90 degree turn between triangles. Fans
// (half-edge collapses) that lay a triangle across the steps follow the
// surface's distance but not its orientation; the engine weighs how far a
// fan's triangles turn from the ones they replace, and this is where it shows.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "engine/engine_fixtures.h"
#include "pare/core/volume.h"
#include "pare/engine/decimate.h"
#include "pare/extract/extract.h"
#include "pare/metrics/compare.h"
#include "pare/metrics/topology.h"

namespace pare {
namespace {

// An ellipsoid of voxels, 1 inside and 0 outside: its iso-0.5 surface is all steps.
Volume binary_ellipsoid(std::uint64_t n) {
  Volume v;
  v.dims = {n, n, n};
  v.type = ScalarType::Float32;
  v.data.resize(n * n * n * sizeof(float));
  float* p = reinterpret_cast<float*>(v.data.data());
  const double c = 0.5 * double(n - 1);
  for (std::uint64_t k = 0; k < n; ++k)
    for (std::uint64_t j = 0; j < n; ++j)
      for (std::uint64_t i = 0; i < n; ++i) {
        const double x = (double(i) - c) / (0.45 * double(n)), y = (double(j) - c) / (0.35 * double(n)),
                     z = (double(k) - c) / (0.28 * double(n));
        *p++ = x * x + y * y + z * z <= 1.0 ? 1.0f : 0.0f;
      }
  return v;
}

// Target mode's normal criterion is that weight; --no-normal-criterion drops it.
TEST(StaircaseDecimation, TheStepsKeepTheirOrientationAtATarget) {
  extract::ExtractOptions o;
  o.iso = 0.5;
  auto extracted = extract::extract_mesh(binary_ellipsoid(64), o);
  ASSERT_TRUE(extracted) << extracted.status().message();
  const Mesh& in = extracted.value();
  struct Measured {
    double normal_deg = 0, mean = 0;
  };
  const auto decimate_at = [&](double ratio, bool criterion) {
    SCOPED_TRACE(testing::Message() << ratio << ":1, " << (criterion ? "normal criterion" : "no normal criterion"));
    engine::ParameterSpec spec;
    spec.ratio = ratio;
    spec.normal_criterion = criterion;
    const engine::Parameters p = engine::resolve(spec, compute_bounds(in.positions).diagonal(), in.triangle_count());
    const engine::Output out = engine::decimate(test::input_of(in), p);
    EXPECT_TRUE(out.stats.target_met);
    const Mesh dec = test::mesh_of(out);
    auto cmp = metrics::compare_meshes(in, dec);
    EXPECT_TRUE(cmp) << cmp.status().message();
    if (!cmp) return Measured{};
    EXPECT_EQ(cmp->b.euler, cmp->a.euler);
    EXPECT_EQ(cmp->b.non_manifold_edges, 0u);
    return Measured{cmp->normal_deviation_mean_deg.symmetric, cmp->mean_distance.symmetric};
  };
  const Measured at8 = decimate_at(8.5, true), with20 = decimate_at(20, true), without20 = decimate_at(20, false);
  std::printf(
      "8.5:1: normal deviation %.2f degrees, mean %.4f; 20:1: %.2f / %.2f degrees, mean %.4f / %.4f (with / "
      "without the criterion)\n",
      at8.normal_deg, at8.mean, with20.normal_deg, without20.normal_deg, with20.mean, without20.mean);
  // Measured when the new surface's samples joined the cost (19,612 ->
  // 2,306 triangles): 11.35 degrees and 0.0402 with the weight, 11.41 and
  // 0.0393 without. The samples took most of what the weight did here: under
  // the attached points alone it was 12.35 degrees and 0.0427 with, 13.27 and
  // 0.0444 without. Since the fans are tried first and the split planes' fill
  // only after a fan that turns: 11.43 and 0.0408 with, 11.44 and 0.0393
  // without; since the distances are measured in vectors (other ties, and
  // triangles in a line measured right), 11.43 and 0.0405 with, 11.49 and
  // 0.0398 without. At 8.5:1 the weight is within rounding here, so it is
  // checked at 20:1 (980 triangles), where it was 16.85 against 17.41
  // degrees and is 16.82 against 17.33. On MRI surfaces the weight still
  // counts (the scalp at 3.5:1, mean 0.0033 and normal 1.94 degrees with it,
  // 0.0041 and 2.55 without).
  EXPECT_LT(at8.normal_deg, 11.8);
  EXPECT_LT(at8.mean, 0.0420);
  EXPECT_GT(without20.normal_deg, with20.normal_deg + 0.2) << "--no-normal-criterion no longer drops the weight";
}

}  // namespace
}  // namespace pare
