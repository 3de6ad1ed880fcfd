// A volume input becomes a surface in one of two ways: whole in memory
// (extract_volume: `pare extract`, `pare demo`, --largest, --measure), or
// slab by slab into the chunk partitioner with its triangles spooled to a
// temporary file (stream_volume), so a large volume's surface is never in
// memory as a whole.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "pare/core/errno_text.h"
#include "pare/core/release.h"
#include "stages.h"

namespace pare::pipeline {
namespace {

extract::ExtractOptions extract_options(const DecimateJob& job) {
  extract::ExtractOptions o;
  o.iso = job.iso.value_or(0.0);
  o.iso_name = job.iso_name;
  o.smooth_sigma_mm = job.smooth_sigma_mm;
  o.largest_component = job.largest_component;
  o.threads = job.threads;
  return o;
}

// Collects the vertices in memory (the pipeline holds them anyway) and
// spools the triangles to a temporary file as the slabs come.
class SpoolSink final : public extract::SurfaceSink {
 public:
  explicit SpoolSink(std::FILE* f) : f_(f) {}
  Status add_vertices(VertexIndex, std::span<const float> xyz) override {
    positions.insert(positions.end(), xyz.begin(), xyz.end());
    return Status::ok();
  }
  Status add_triangles(std::span<const VertexIndex> abc) override {
    if (std::fwrite(abc.data(), sizeof(VertexIndex), abc.size(), f_) != abc.size())
      return Status(ErrorCode::IoError, "extracted surface spool: write failed: " + errno_text(errno));
    triangles += abc.size() / 3;
    return Status::ok();
  }
  std::vector<float> positions;
  std::uint64_t triangles = 0;

 private:
  std::FILE* f_;
};

// note: an isovalue outside the volume's values finds no surface; an error
// that gives the values beats an empty mesh and exit code 0.
Status no_surface(const std::string& path, const Volume& v, double iso) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::uint64_t n = 0, N = v.voxel_count(); n < N; ++n) {
    const double x = v.raw(n) * v.slope + v.intercept;
    if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, ": no voxel is on both sides of iso %g: the values run from %g to %g", iso, lo, hi);
  return Status(ErrorCode::InvalidInput, path + buf + " (`pare info " + path + "` suggests isovalues)");
}

}  // namespace

io::DicomReadOptions dicom_options(const DecimateJob& job) {
  io::DicomReadOptions dicom;
  dicom.series_uid = job.dicom_series;
  return dicom;
}

Result<ExtractedSurface> extract_volume(const std::string& path, const extract::ExtractOptions& options,
                                        const ProgressFn& progress, const CancelToken* cancel,
                                        const io::DicomReadOptions& dicom) {
  ExtractedSurface out;
  const auto t0 = std::chrono::steady_clock::now();
  PARE_ASSIGN_OR_RETURN(Volume volume, io::read_volume(path, &out.read_info, dicom));
  out.seconds_read = since(t0);
  out.dims = volume.dims;
  out.spacing = volume.spacing;
  const auto t1 = std::chrono::steady_clock::now();
  Result<Mesh> mesh = extract::extract_mesh(volume, options, &out.stats, progress, cancel);
  if (!mesh) {
    if (mesh.status().code() == ErrorCode::Cancelled) return mesh.status();
    return Status(mesh.status().code(), path + ": " + mesh.status().message());
  }
  out.seconds_extract = since(t1);
  out.mesh = std::move(mesh).value();
  if (out.mesh.triangle_count() == 0) return no_surface(path, volume, out.stats.iso);
  return out;
}

Result<Mesh> extract_volume_mesh(const DecimateJob& job, const ProgressFn& progress, const CancelToken* cancel) {
  PARE_ASSIGN_OR_RETURN(ExtractedSurface s,
                        extract_volume(job.input, extract_options(job), progress, cancel, dicom_options(job)));
  return std::move(s.mesh);
}

Status stream_volume(const DecimateJob& job, const io::MeshStreamSink& sink, const ProgressFn& progress,
                     const CancelToken* cancel) {
  if (!job.iso && job.iso_name.empty())
    return Status(ErrorCode::InvalidArgument, job.input + ": a volume needs an isovalue (--iso)");
  if (job.largest_component) {
    // Components are a property of the whole surface: in memory.
    PARE_ASSIGN_OR_RETURN(Mesh m, extract_volume_mesh(job, progress, cancel));
    std::vector<VertexIndex> tris = std::move(m.triangles);
    release(m.triangles);
    PARE_RETURN_IF_ERROR(sink.vertices(m));
    return sink.triangles(tris);
  }
  PARE_ASSIGN_OR_RETURN(Volume v, io::read_volume(job.input, nullptr, dicom_options(job)));
  std::FILE* f = std::tmpfile();
  if (!f) return Status(ErrorCode::IoError, "cannot make a temporary file: " + errno_text(errno));
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  SpoolSink spool(f);
  PARE_ASSIGN_OR_RETURN(const extract::ExtractStats stats,
                        extract::extract_surface(v, extract_options(job), spool, progress, cancel));
  if (spool.triangles == 0) return no_surface(job.input, v, stats.iso);
  v = Volume{};
  Mesh vertices;
  vertices.positions = std::move(spool.positions);
  PARE_RETURN_IF_ERROR(sink.vertices(vertices));
  if (std::fflush(f) != 0 || std::fseek(f, 0, SEEK_SET) != 0)
    return Status(ErrorCode::IoError, "extracted surface spool: " + errno_text(errno));
  std::vector<VertexIndex> block(3 * std::max<std::size_t>(1, sink.block_triangles));
  for (std::uint64_t left = spool.triangles; left > 0;) {
    const std::size_t n = std::size_t(std::min<std::uint64_t>(left, block.size() / 3));
    if (std::fread(block.data(), 3 * sizeof(VertexIndex), n, f) != n)
      return Status(ErrorCode::IoError, "extracted surface spool: read failed");
    PARE_RETURN_IF_ERROR(sink.triangles(std::span<const VertexIndex>(block.data(), 3 * n)));
    left -= n;
  }
  return Status::ok();
}

}  // namespace pare::pipeline
