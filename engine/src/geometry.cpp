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
  const Vec3 a = tri.a, e0 = tri.e0, e1 = tri.e1, e2 = tri.e2, n = tri.n;
  const double d00 = tri.d00, d01 = tri.d01, d11 = tri.d11, det = tri.det, inv_nn = tri.inv_nn;
  const double inv_l0 = tri.inv_l0, inv_l1 = tri.inv_l1, inv_l2 = tri.inv_l2;
  constexpr double kInf = __builtin_inf();
  for (std::size_t j = 0; j < count; ++j) {
    const double wx = xs[j] - a.x, wy = ys[j] - a.y, wz = zs[j] - a.z;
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
    double t0 = p0 * inv_l0;
    t0 = std::min(std::max(t0, 0.0), 1.0);
    const double r0x = wx - t0 * e0.x, r0y = wy - t0 * e0.y, r0z = wz - t0 * e0.z;
    const double s0 = r0x * r0x + r0y * r0y + r0z * r0z;
    double t1 = p1 * inv_l1;
    t1 = std::min(std::max(t1, 0.0), 1.0);
    const double r1x = wx - t1 * e1.x, r1y = wy - t1 * e1.y, r1z = wz - t1 * e1.z;
    const double s1 = r1x * r1x + r1y * r1y + r1z * r1z;
    const double ux = wx - e0.x, uy = wy - e0.y, uz = wz - e0.z;  // from b
    double t2 = (ux * e2.x + uy * e2.y + uz * e2.z) * inv_l2;
    t2 = std::min(std::max(t2, 0.0), 1.0);
    const double r2x = ux - t2 * e2.x, r2y = uy - t2 * e2.y, r2z = uz - t2 * e2.z;
    const double s2 = r2x * r2x + r2y * r2y + r2z * r2z;
    const double d2 = std::min(std::min(plane, s0), std::min(s1, s2));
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
