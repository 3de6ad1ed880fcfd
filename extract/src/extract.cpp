// The slab driver of the extraction: the volume is cut into slabs of cell
// layers along k; each slab is triangulated on its own (possibly in parallel)
// with slab-local vertex ids, and a serial, in-order stage turns them into
// global ids and hands them to the sink. Vertex numbering depends only on
// the data, never on the slab cut:
//   group 0 = slice 0's x then y edges;
//   group k = layer k-1's z edges, then slice k's x then y edges, then layer
//   k-1's centre vertices (cube_table.h),
// each in (j, i) order. A slab of layers [k0, k1) makes groups k0+1 .. k1 (and
// group 0 if k0 = 0); slice k0's edges are the tail of the previous slab.
#include "pare/extract/extract.h"
#include "pare/extract/iso_names.h"

#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <vector>

#include "cube_table.h"
#include "slices.h"

namespace pare::extract {
namespace {

using detail::Grid;
using detail::SliceSource;

// Slab-local ids: own vertices count from 0; ids with this bit refer to the
// previous slab's last slice (index into its x-then-y edge order).
constexpr std::uint32_t kTailBit = 0x80000000u;
// note: keeps interpolated vertices off the voxels, so a voxel equal to iso
// does not pile several vertices onto one point (zero-area triangles).
constexpr double kMinT = 1.0 / 1024.0;
// Three sigma beyond this many voxels is a different operation (a blur of the
// whole scan) and would pad every slice by as much.
constexpr std::int64_t kMaxKernelRadius = 64;

struct SlabOutput {
  std::vector<float> xyz;
  std::vector<std::uint32_t> tris;
  std::uint32_t own = 0;         // vertices made by this slab
  std::uint32_t tail = 0;        // of which the last slice's x and y edges (the next slab's head)
  std::uint32_t after_tail = 0;  // and the last layer's centre vertices, numbered after them
  bool overflow = false;
};

struct Setup {
  const Volume* volume = nullptr;
  Grid grid;
  double sigma_vox[3] = {0, 0, 0};
  double iso = 0;
  bool flip = false;  // mirroring affine: reverse winding
  std::int64_t layers = 0, slab = 32;
};

class SlabWorker {
 public:
  SlabWorker(const Setup& s, std::int64_t k0, std::int64_t k1)
      : s_(s), g_(s.grid), k0_(k0), k1_(k1), src_(*s.volume, s.grid, s.sigma_vox) {
    const std::size_t n = g_.slice_size();
    for (int b = 0; b < 2; ++b) {
      val_[b].resize(n);
      in_[b].resize(n);
      xid_[b].assign(n, 0);
      yid_[b].assign(n, 0);
    }
    zid_.assign(n, 0);
  }

  SlabOutput run() {
    const std::int64_t nx = g_.nx;
    load(k0_, 0);
    if (k0_ == 0) {
      number_xy(0, 0);
    } else {
      // Number slice k0 exactly as the previous slab did, but as references.
      std::uint32_t t = 0;
      for (int pass = 0; pass < 2; ++pass)
        for (std::int64_t j = 0; j < g_.ny; ++j)
          for (std::int64_t i = 0; i < nx; ++i) {
            const std::size_t at = std::size_t(j * nx + i);
            if (pass == 0 && i + 1 < nx && in_[0][at] != in_[0][at + 1]) xid_[0][at] = kTailBit | t++;
            if (pass == 1 && j + 1 < g_.ny && in_[0][at] != in_[0][at + nx]) yid_[0][at] = kTailBit | t++;
          }
    }
    for (std::int64_t k = k0_; k < k1_; ++k) {
      load(k + 1, 1);
      number_z(k);
      const std::uint32_t before = out_.own;
      number_xy(k + 1, 1);
      out_.tail = out_.own - before;
      const std::uint32_t centers = out_.own;
      triangulate_layer(k);
      out_.after_tail = out_.own - centers;
      std::swap(val_[0], val_[1]);
      std::swap(in_[0], in_[1]);
      std::swap(xid_[0], xid_[1]);
      std::swap(yid_[0], yid_[1]);
    }
    return std::move(out_);
  }

 private:
  void load(std::int64_t k, int b) {
    src_.slice(k, val_[b].data());
    const std::size_t n = g_.slice_size();
    const float* v = val_[b].data();
    std::uint8_t* in = in_[b].data();
    for (std::size_t i = 0; i < n; ++i) in[i] = double(v[i]) >= s_.iso ? 1 : 0;
    // note: the outermost ring is outside whatever the smoothing made of it, so
    // the surface is closed even if rounding lifted a border value.
    if (k == 0 || k == g_.nz - 1) {
      std::fill(in, in + n, 0);
      return;
    }
    for (std::int64_t i = 0; i < g_.nx; ++i) in[i] = 0, in[std::size_t((g_.ny - 1) * g_.nx + i)] = 0;
    for (std::int64_t j = 0; j < g_.ny; ++j) in[std::size_t(j * g_.nx)] = 0, in[std::size_t(j * g_.nx + g_.nx - 1)] = 0;
  }

  std::uint32_t add_vertex(double gi, double gj, double gk) {
    const double p = double(g_.pad);
    const auto w = s_.volume->to_world(gi - p, gj - p, gk - p);
    out_.xyz.push_back(float(w[0]));
    out_.xyz.push_back(float(w[1]));
    out_.xyz.push_back(float(w[2]));
    if (out_.own >= kTailBit - 1) out_.overflow = true;
    return out_.own++;
  }

  double crossing(float a, float b) const {
    const double t = (s_.iso - double(a)) / (double(b) - double(a));
    return std::isfinite(t) ? std::clamp(t, kMinT, 1.0 - kMinT) : 0.5;
  }

  void number_xy(std::int64_t k, int b) {
    const std::int64_t nx = g_.nx, ny = g_.ny;
    const float* v = val_[b].data();
    const std::uint8_t* in = in_[b].data();
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i + 1 < nx; ++i) {
        const std::size_t at = std::size_t(j * nx + i);
        if (in[at] != in[at + 1])
          xid_[b][at] = add_vertex(double(i) + crossing(v[at], v[at + 1]), double(j), double(k));
      }
    for (std::int64_t j = 0; j + 1 < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) {
        const std::size_t at = std::size_t(j * nx + i);
        if (in[at] != in[at + nx])
          yid_[b][at] = add_vertex(double(i), double(j) + crossing(v[at], v[at + nx]), double(k));
      }
  }

  void number_z(std::int64_t k) {
    const std::int64_t nx = g_.nx, ny = g_.ny;
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) {
        const std::size_t at = std::size_t(j * nx + i);
        if (in_[0][at] != in_[1][at])
          zid_[at] = add_vertex(double(i), double(j), double(k) + crossing(val_[0][at], val_[1][at]));
      }
  }

  // A centre vertex at the centroid of the crossings in `edges`, computed
  // from the values as the edge vertices were (they may belong to another slab).
  std::uint32_t add_center(std::uint16_t edges, const std::size_t c[8], std::int64_t i, std::int64_t j,
                           std::int64_t k) {
    const auto& table = detail::cube_table();
    double sum[3] = {0, 0, 0};
    int n = 0;
    for (int e = 0; e < 12; ++e) {
      if (!((edges >> e) & 1)) continue;
      const int lo = table.edge_corners[std::size_t(e)][0], hi = table.edge_corners[std::size_t(e)][1];
      const float vlo = (lo < 4 ? val_[0] : val_[1])[c[lo]], vhi = (hi < 4 ? val_[0] : val_[1])[c[hi]];
      const double t = crossing(vlo, vhi);
      for (int d = 0; d < 3; ++d) sum[d] += ((lo >> d) & 1) + t * (((hi >> d) & 1) - ((lo >> d) & 1));
      ++n;
    }
    return add_vertex(double(i) + sum[0] / n, double(j) + sum[1] / n, double(k) + sum[2] / n);
  }

  // The asymptotic decider on one face: are its inside corners connected?
  // Values are relative to iso, in canonical order (q0 q2 one diagonal).
  static bool joined(double q0, double q1, double q2, double q3, bool q0_inside) {
    // note: the bilinear saddle is inside iff the inside diagonal's product is at
    // least the outside one's; equality joins, as a voxel equal to iso is inside.
    return q0_inside ? q0 * q2 >= q1 * q3 : q1 * q3 >= q0 * q2;
  }

  void triangulate_layer(std::int64_t k) {
    const auto& table = detail::cube_table();
    const std::int64_t nx = g_.nx, ny = g_.ny;
    const std::uint8_t* in0 = in_[0].data();
    const std::uint8_t* in1 = in_[1].data();
    for (std::int64_t j = 0; j + 1 < ny; ++j)
      for (std::int64_t i = 0; i + 1 < nx; ++i) {
        const std::size_t a = std::size_t(j * nx + i);
        const std::size_t c[8] = {a, a + 1, a + std::size_t(nx), a + std::size_t(nx) + 1,
                                  a, a + 1, a + std::size_t(nx), a + std::size_t(nx) + 1};
        const int cs = in0[c[0]] | in0[c[1]] << 1 | in0[c[2]] << 2 | in0[c[3]] << 3 | in1[c[4]] << 4 | in1[c[5]] << 5 |
                       in1[c[6]] << 6 | in1[c[7]] << 7;
        if (cs == 0 || cs == 255) continue;
        int joined_faces = 0;
        if (const int amb = table.ambiguous_faces[std::size_t(cs)]) {
          double q[8];
          for (int n = 0; n < 8; ++n) q[n] = double((n < 4 ? val_[0] : val_[1])[c[n]]) - s_.iso;
          for (int f = 0; f < 6; ++f) {
            if (!((amb >> f) & 1)) continue;
            const auto& fc = table.face_corners[std::size_t(f)];
            if (joined(q[fc[0]], q[fc[1]], q[fc[2]], q[fc[3]], (cs >> fc[0]) & 1)) joined_faces |= 1 << f;
          }
        }
        const auto& cc = table.cases[std::size_t(cs | joined_faces << 8)];
        std::uint32_t ids[12 + detail::kMaxCellCenters];
        ids[0] = xid_[0][a];
        ids[1] = xid_[0][a + std::size_t(nx)];
        ids[2] = xid_[1][a];
        ids[3] = xid_[1][a + std::size_t(nx)];
        ids[4] = yid_[0][a];
        ids[5] = yid_[0][a + 1];
        ids[6] = yid_[1][a];
        ids[7] = yid_[1][a + 1];
        ids[8] = zid_[a];
        ids[9] = zid_[a + 1];
        ids[10] = zid_[a + std::size_t(nx)];
        ids[11] = zid_[a + std::size_t(nx) + 1];
        for (int n = 0; n < cc.centers; ++n) ids[12 + n] = add_center(cc.center_edges[std::size_t(n)], c, i, j, k);
        for (int t = 0; t < cc.triangles; ++t) {
          const std::uint32_t p0 = ids[cc.edges[3 * t]], p1 = ids[cc.edges[3 * t + 1]], p2 = ids[cc.edges[3 * t + 2]];
          out_.tris.push_back(p0);
          out_.tris.push_back(s_.flip ? p2 : p1);
          out_.tris.push_back(s_.flip ? p1 : p2);
        }
      }
  }

  const Setup& s_;
  const Grid& g_;
  std::int64_t k0_, k1_;
  SliceSource src_;
  std::vector<float> val_[2];
  std::vector<std::uint8_t> in_[2];
  std::vector<std::uint32_t> xid_[2], yid_[2], zid_;
  SlabOutput out_;
};

// The serial, in-order half: global ids and delivery.
class Assembler {
 public:
  Assembler(SurfaceSink& sink, std::int64_t slabs, const ProgressFn& progress)
      : sink_(sink), slabs_(slabs), progress_(progress) {}

  Status take(SlabOutput& o) {
    if (o.overflow || next_ + std::uint64_t(o.own) >= std::uint64_t(kInvalidVertex))
      return Status(ErrorCode::InvalidArgument, "the isosurface has more than 2^32 - 1 vertices");
    const auto base = VertexIndex(next_);
    const auto head = VertexIndex(next_ - prev_tail_ - prev_after_);
    for (std::uint32_t& id : o.tris) id = (id & kTailBit) ? head + (id & ~kTailBit) : base + id;
    if (!o.xyz.empty()) PARE_RETURN_IF_ERROR(sink_.add_vertices(base, o.xyz));
    if (!o.tris.empty()) PARE_RETURN_IF_ERROR(sink_.add_triangles(o.tris));
    next_ += o.own;
    prev_tail_ = o.tail;
    prev_after_ = o.after_tail;
    triangles_ += o.tris.size() / 3;
    PARE_RETURN_IF_ERROR(sink_.slab_done(VertexIndex(next_ - o.tail - o.after_tail)));
    ++done_;
    if (progress_) progress_("extract", double(done_) / double(slabs_));
    return Status::ok();
  }
  std::uint64_t vertices() const { return next_; }
  std::uint64_t triangles() const { return triangles_; }

 private:
  SurfaceSink& sink_;
  std::int64_t slabs_;
  const ProgressFn& progress_;
  std::uint64_t next_ = 0, triangles_ = 0;
  std::uint32_t prev_tail_ = 0, prev_after_ = 0;
  std::int64_t done_ = 0;
};

class MeshSink final : public SurfaceSink {
 public:
  explicit MeshSink(Mesh& m) : m_(m) {}
  Status add_vertices(VertexIndex, std::span<const float> xyz) override {
    m_.positions.insert(m_.positions.end(), xyz.begin(), xyz.end());
    return Status::ok();
  }
  Status add_triangles(std::span<const VertexIndex> abc) override {
    m_.triangles.insert(m_.triangles.end(), abc.begin(), abc.end());
    return Status::ok();
  }

 private:
  Mesh& m_;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

Result<ExtractStats> extract_surface(const Volume& volume, const ExtractOptions& options, SurfaceSink& sink,
                                     const ProgressFn& progress, const CancelToken* cancel) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!options.iso_name.empty()) {
    Result<double> hu = resolve_named_iso(options.iso_name, volume);
    if (!hu) return hu.status();
    ExtractOptions numeric = options;
    numeric.iso = hu.value();
    numeric.iso_name.clear();
    return extract_surface(volume, numeric, sink, progress, cancel);
  }
  if (!std::isfinite(options.iso)) return Status(ErrorCode::InvalidArgument, "the isovalue is not finite");
  if (!std::isfinite(options.smooth_sigma_mm) || options.smooth_sigma_mm < 0)
    return Status(ErrorCode::InvalidArgument, "the smoothing sigma must be a finite number of mm, at least 0");
  if (volume.voxel_count() == 0 || volume.data.size() != volume.voxel_count() * volume.voxel_bytes())
    return Status(ErrorCode::InvalidArgument, "the volume is empty or its data does not match its dimensions");
  for (auto d : volume.dims)
    if (d > (std::uint64_t(1) << 24))
      return Status(ErrorCode::InvalidArgument, "a volume dimension above 2^24 voxels is not supported");

  Setup s;
  s.volume = &volume;
  s.iso = options.iso;
  s.flip = volume.determinant() < 0;
  std::int64_t radius = 0;
  for (int a = 0; a < 3; ++a) {
    // The step along each voxel axis from the affine itself, which is what places the vertices.
    const auto& m = volume.affine;
    const double step =
        std::sqrt(m[std::size_t(a)] * m[std::size_t(a)] + m[std::size_t(4 + a)] * m[std::size_t(4 + a)] +
                  m[std::size_t(8 + a)] * m[std::size_t(8 + a)]);
    if (!(step > 0) || !std::isfinite(step))
      return Status(ErrorCode::InvalidArgument, "the volume's affine has a zero or non-finite axis");
    s.sigma_vox[a] = options.smooth_sigma_mm / step;
    radius = std::max(radius, SliceSource::kernel_radius(std::min(s.sigma_vox[a], 1e6)));
  }
  if (radius > kMaxKernelRadius)
    return Status(ErrorCode::InvalidArgument, "the smoothing sigma reaches over more than 64 voxels (3 sigma)");
  // The outside value: the volume's minimum if it lies below iso (as a zero
  // border around a scan), else just below iso.
  double rmin = std::numeric_limits<double>::infinity(), rmax = -rmin;
  for (std::uint64_t n = 0, N = volume.voxel_count(); n < N; ++n) {
    const double r = volume.raw(n);
    if (!std::isfinite(r)) continue;
    rmin = std::min(rmin, r), rmax = std::max(rmax, r);
  }
  const double lo = rmin <= rmax ? std::min(rmin * volume.slope, rmax * volume.slope) + volume.intercept : s.iso;
  double outside = lo < s.iso ? lo : s.iso - std::max(1.0, std::fabs(s.iso) * 1e-3);
  if (!(float(outside) < s.iso)) outside = std::nextafter(float(s.iso), -std::numeric_limits<float>::infinity());
  s.grid.outside = float(outside);
  s.grid.pad = 1 + radius;
  s.grid.nx = std::int64_t(volume.dims[0]) + 2 * s.grid.pad;
  s.grid.ny = std::int64_t(volume.dims[1]) + 2 * s.grid.pad;
  s.grid.nz = std::int64_t(volume.dims[2]) + 2 * s.grid.pad;
  s.layers = s.grid.nz - 1;
  s.slab = std::max<std::int64_t>(1, options.slab_slices);
  const std::int64_t slabs = (s.layers + s.slab - 1) / s.slab;

  ExtractStats st;
  st.iso = options.iso;
  st.slabs = std::uint32_t(slabs);
  Assembler asmb(sink, slabs, progress);
  Status failed;
  const int threads =
      options.threads == 1 ? 1 : (options.threads <= 0 ? tbb::info::default_concurrency() : options.threads);
  st.threads = threads;
  if (threads == 1) {
    for (std::int64_t b = 0; b < slabs && failed; ++b) {
      if (cancel && cancel->cancelled()) return Status(ErrorCode::Cancelled, "extraction cancelled");
      SlabOutput o = SlabWorker(s, b * s.slab, std::min(s.layers, (b + 1) * s.slab)).run();
      failed = asmb.take(o);
    }
  } else {
    std::atomic<bool> stop{false};
    bool cancelled = false;
    tbb::task_arena arena(threads);
    arena.execute([&] {
      std::int64_t next = 0;
      tbb::parallel_pipeline(
          std::size_t(2 * threads),
          tbb::make_filter<void,
                           std::int64_t>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) -> std::int64_t {
            if (cancel && cancel->cancelled()) cancelled = true;
            if (next >= slabs || stop.load() || cancelled) {
              fc.stop();
              return 0;
            }
            return next++;
          }) & tbb::make_filter<std::int64_t, SlabOutput>(tbb::filter_mode::parallel, [&](std::int64_t b) {
            return SlabWorker(s, b * s.slab, std::min(s.layers, (b + 1) * s.slab)).run();
          }) & tbb::make_filter<SlabOutput, void>(tbb::filter_mode::serial_in_order, [&](SlabOutput o) {
            if (stop.load()) return;
            if (Status r = asmb.take(o); !r) {
              failed = r;
              stop.store(true);
            }
          }));
    });
    if (cancelled) return Status(ErrorCode::Cancelled, "extraction cancelled");
  }
  if (!failed) return failed;
  st.vertices = asmb.vertices();
  st.triangles = asmb.triangles();
  st.seconds_smooth_and_extract = seconds_since(t0);
  return st;
}

Result<Mesh> extract_mesh(const Volume& volume, const ExtractOptions& options, ExtractStats* stats,
                          const ProgressFn& progress, const CancelToken* cancel) {
  Mesh mesh;
  MeshSink sink(mesh);
  auto r = extract_surface(volume, options, sink, progress, cancel);
  if (!r) return r.status();
  ExtractStats st = r.value();
  if (options.largest_component) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::uint64_t before = mesh.triangle_count();
    st.components = keep_largest_component(mesh);
    st.dropped_triangles = before - mesh.triangle_count();
    st.vertices = mesh.vertex_count();
    st.triangles = mesh.triangle_count();
    st.seconds_components = seconds_since(t0);
  }
  if (stats) *stats = st;
  return mesh;
}

}  // namespace pare::extract
