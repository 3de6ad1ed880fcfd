// PreparedTriangle's batch of distances, compiled apart so that it can have
// a copy for each instruction set.
#include "geometry.h"

namespace pare::engine {
namespace {

// note: on x86-64, one copy per instruction set, chosen when the program
// loads (a portable build has only SSE2's two doubles a vector); each does
// the same operations in the same order, with no fused multiply-add
// (-ffp-contract=off) and no sum across the vector, so every copy gives the
// same bits.
// note: not under ThreadSanitizer: the copy is chosen by a resolver that
// runs while the program is relocated, before TSan's runtime is up, and a
// TSan build crashed there before main (ASan and UBSan are fine).
#if defined(__SANITIZE_THREAD__)
#define PARE_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define PARE_TSAN 1
#endif
#endif
#if defined(__x86_64__) && defined(__GNUC__) && !defined(PARE_ONE_COPY) && !defined(PARE_TSAN)
#define PARE_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define PARE_CLONES
#endif

PARE_CLONES void closer(const PreparedTriangle& tri, std::uint64_t index, const double* __restrict xs,
                        const double* __restrict ys, const double* __restrict zs, std::size_t count,
                        double* __restrict best, std::uint64_t* __restrict nearest) {
  const Vec3 a = tri.a, e0 = tri.e0, e1 = tri.e1, n = tri.n;
  const double d00 = tri.d00, d01 = tri.d01, d11 = tri.d11, det = tri.det, inv_nn = tri.inv_nn;
  const double inv_l0 = tri.inv_l0, inv_l1 = tri.inv_l1, inv_l2 = tri.inv_l2, d22 = tri.d22, d02 = tri.d02;
  constexpr double kInf = __builtin_inf();
  for (std::size_t j = 0; j < count; ++j) {
    const double wx = xs[j] - a.x, wy = ys[j] - a.y, wz = zs[j] - a.z;
    const double ww = wx * wx + wy * wy + wz * wz;
    const double p0 = wx * e0.x + wy * e0.y + wz * e0.z;
    const double p1 = wx * e1.x + wy * e1.y + wz * e1.z;
    const double h = wx * n.x + wy * n.y + wz * n.z;
    const double s = d11 * p0 - d01 * p1, t = d00 * p1 - d01 * p0;
    const bool inside = (s >= 0) & (t >= 0) & (s + t <= det) & (inv_nn > 0);
    // note: the plane's distance is always computed, the outside's
    // infinity added: a select of it alone let the compiler sink its
    // arithmetic into a branch, which (FP ops may trap) stops the
    // vectoriser.
    const double plane = h * h * inv_nn + (inside ? 0.0 : kInf);
    // Each edge's clamped parameter, and the squared distance from its
    // foot |w - t e|^2 = |w|^2 - t (2 w.e - t |e|^2), from the dot products
    // already taken; bc's from b: w - ab, whose dot with bc is p1 - p0 - ab.bc.
    // note: against the feet computed as points, 0.965 of the engine's time
    // on a 350k cortex at 8.5:1; on 13 surface and ratio cases the means moved
    // by -0.3% to +0.5% (Wuson's by -6% and +3%), a rounding's worth.
    const double t0 = std::min(std::max(p0 * inv_l0, 0.0), 1.0);
    const double s0 = ww - t0 * (2.0 * p0 - t0 * d00);
    const double t1 = std::min(std::max(p1 * inv_l1, 0.0), 1.0);
    const double s1 = ww - t1 * (2.0 * p1 - t1 * d11);
    const double p2 = (p1 - p0) - d02;
    const double uu = ww - 2.0 * p0 + d00;
    const double t2 = std::min(std::max(p2 * inv_l2, 0.0), 1.0);
    const double s2 = uu - t2 * (2.0 * p2 - t2 * d22);
    // note: the differences may round below 0 for a point on an edge.
    const double d2 = std::max(std::min(std::min(plane, s0), std::min(s1, s2)), 0.0);
    const bool nearer = d2 < best[j];
    best[j] = nearer ? d2 : best[j];
    nearest[j] = nearer ? index : nearest[j];
  }
}

}  // namespace

void PreparedTriangle::closer(std::uint64_t index, const double* xs, const double* ys, const double* zs,
                              std::size_t count, double* best, std::uint64_t* nearest) const {
  pare::engine::closer(*this, index, xs, ys, zs, count, best, nearest);
}

}  // namespace pare::engine
