#include "extract_command.h"

#include <CLI/CLI.hpp>
#include <charconv>
#include <chrono>
#include <spdlog/spdlog.h>

#include "pare/extract/iso_names.h"
#include "pare/io/mesh_io.h"
#include "pare/partition/pipeline.h"
#include "progress.h"

namespace pare::cli {
namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

bool parse_iso_arg(const std::string& text, double& iso, std::string& name, std::string& error) {
  const char* end = text.data() + text.size();
  double v = 0;
  if (auto r = std::from_chars(text.data(), end, v); r.ec == std::errc() && r.ptr == end) {
    iso = v;
    name.clear();
    return true;
  }
  if (extract::find_named_iso(text)) {
    name = text;
    return true;
  }
  error = "--iso " + text + ": not a number and not a named CT value (" + extract::named_iso_list() + ")";
  return false;
}

void log_dicom_read(const std::string& path, const io::VolumeReadInfo& info) {
  if (info.format != io::VolumeFormat::Dicom) return;
  const io::DicomInfo& d = info.dicom;
  spdlog::info("{}: DICOM series {} ({}, {} slices, {})", path, d.series.uid, d.series.modality, d.series.slices,
               d.transfer_syntax);
}

Result<ExtractedSurface> read_and_extract(const std::string& path, const extract::ExtractOptions& options,
                                          const ProgressFn& progress, const io::DicomReadOptions& dicom) {
  ExtractedSurface out;
  const auto t0 = std::chrono::steady_clock::now();
  auto volume = io::read_volume(path, &out.read_info, dicom);
  if (!volume) return volume.status();
  out.seconds_read = seconds_since(t0);
  log_dicom_read(path, out.read_info);
  if (!out.read_info.warnings.empty()) spdlog::warn("{}: {}", path, out.read_info.warnings);
  out.dims = volume->dims;
  out.spacing = volume->spacing;
  const auto t1 = std::chrono::steady_clock::now();
  auto mesh = extract::extract_mesh(volume.value(), options, &out.stats, progress);
  if (!mesh) return Status(mesh.status().code(), path + ": " + mesh.status().message());
  out.seconds_extract = seconds_since(t1);
  out.mesh = std::move(mesh).value();
  return out;
}

struct ExtractCommand::Args {
  CLI::App* sub = nullptr;
  std::string input, output, iso;
  io::DicomReadOptions dicom;
  extract::ExtractOptions options;
  bool ascii = false, quiet = false;
};

ExtractCommand::ExtractCommand(CLI::App& app) : args_(std::make_unique<Args>()) {
  Args& a = *args_;
  a.options.threads = 0;
  a.sub = app.add_subcommand("extract", "Isosurface of a CT/MRI volume: pare extract head.nii.gz --iso 300 -o skull.ply");
  CLI::App* s = a.sub;
  s->add_option("input", a.input, "Volume (.nii, .nii.gz, .nrrd, .nhdr, a DICOM folder or DICOMDIR)")->required();
  s->add_option("--iso", a.iso,
                "Isovalue in the volume's units (after scl_slope/scl_inter, DICOM RescaleSlope/Intercept); inside is "
                ">= iso. CT in HU also takes a name: " + extract::named_iso_list())
      ->required();
  s->add_option("--series", a.dicom.series_uid,
                "DICOM folder: the SeriesInstanceUID to read (default: the series with the most slices)");
  s->add_option("-o,--output", a.output, "Output mesh; format by extension (.ply, .stl, .obj)")->required();
  s->add_flag("--largest", a.options.largest_component, "Keep only the largest connected component (drops noise specks)");
  s->add_option("--smooth", a.options.smooth_sigma_mm, "Gaussian pre-smoothing std-dev in mm (0 = none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  s->add_option("--threads", a.options.threads, "Worker threads (0 = all cores); the output does not depend on it")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  s->add_flag("--ascii", a.ascii, "Write ASCII PLY/STL instead of binary");
  s->add_flag("-q,--quiet", a.quiet, "No progress, only errors");
  s->footer(
      "Marching Cubes with shared vertices and the asymptotic decider on ambiguous faces: the surface\n"
      "is closed, manifold and oriented outward (normals toward values below iso). Coordinates are\n"
      "world millimetres (NIfTI sform/qform, NRRD space directions/origin, RAS+). The volume is\n"
      "processed in slabs of slices; beyond its edge everything counts as outside, so surfaces\n"
      "touching the edge close there.\n");
}

ExtractCommand::~ExtractCommand() = default;

bool ExtractCommand::parsed() const { return args_->sub->parsed(); }

int ExtractCommand::run() const {
  const Args& a = *args_;
  if (a.quiet) spdlog::set_level(spdlog::level::warn);
  extract::ExtractOptions options = a.options;
  if (std::string error; !parse_iso_arg(a.iso, options.iso, options.iso_name, error)) {
    spdlog::error("{}", error);
    return kExitUsage;
  }
  ProgressLine line(a.quiet);
  auto r = read_and_extract(a.input, options, [&](std::string_view st, double f) { line(st, f); }, a.dicom);
  line.finish();
  if (!r) {
    spdlog::error("{}", r.status().message());
    return kExitFailure;
  }
  const ExtractedSurface& e = r.value();
  if (e.mesh.triangle_count() == 0)
    spdlog::warn("{}: no voxel is on both sides of iso {}: the surface is empty", a.input, e.stats.iso);
  io::WriteOptions w;
  if (a.ascii) w.encoding = io::Encoding::Ascii;
  const auto t0 = std::chrono::steady_clock::now();
  if (Status s = io::write_mesh(e.mesh, a.output, w); !s) {
    spdlog::error("{}", s.message());
    return kExitFailure;
  }
  const double t_write = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("{}: {}x{}x{} voxels of {:.3g}x{:.3g}x{:.3g} mm, iso {}, smoothing {} mm", a.input, e.dims[0], e.dims[1],
               e.dims[2], e.spacing[0], e.spacing[1], e.spacing[2], e.stats.iso, a.options.smooth_sigma_mm);
  if (a.options.largest_component)
    spdlog::info("kept the largest of {} components ({} triangles dropped)", e.stats.components,
                 e.stats.dropped_triangles);
  spdlog::info("{}: {} triangles, {} vertices; read {:.2f} s, extract {:.2f} s, write {:.2f} s, peak {:.1f} MiB",
               a.output, e.mesh.triangle_count(), e.mesh.vertex_count(), e.seconds_read, e.seconds_extract, t_write,
               double(partition::peak_rss_bytes()) / double(1 << 20));
  return 0;
}

}  // namespace pare::cli
