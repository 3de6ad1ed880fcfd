#include "extract_command.h"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <chrono>

#include "command_impl.h"
#include "option_checks.h"
#include "pare/extract/iso_names.h"
#include "pare/io/mesh_io.h"
#include "pare/pipeline/job.h"
#include "pare/pipeline/options.h"
#include "progress.h"

namespace pare::cli {
namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

}  // namespace

struct ExtractArgs {
  explicit ExtractArgs(CLI::App& app);
  bool parsed() const;
  int run();

  CLI::App* sub = nullptr;
  std::string input, output, iso;
  io::DicomReadOptions dicom;
  extract::ExtractOptions options;
  bool ascii = false, quiet = false;
};

ExtractArgs::ExtractArgs(CLI::App& app) {
  ExtractArgs& a = *this;
  a.options.threads = 0;
  a.sub =
      app.add_subcommand("extract", "Isosurface of a CT/MRI volume: pare extract head.nii.gz --iso 300 -o skull.ply");
  CLI::App* s = a.sub;
  s->add_option("input", a.input, "Volume (.nii, .nii.gz, .nrrd, .nhdr, a DICOM folder or DICOMDIR)")->required();
  s->add_option("--iso", a.iso,
                "Isovalue in the volume's units (after scl_slope/scl_inter, DICOM RescaleSlope/Intercept); inside is "
                ">= iso. CT in HU also takes a name: " + extract::named_iso_list())
      ->required();
  s->add_option("--series", a.dicom.series_uid,
                "DICOM folder: the SeriesInstanceUID to read (default: the series with the most slices)");
  s->add_option("-o,--output", a.output, "Output mesh; format by extension (.ply, .stl, .obj)")->required();
  s->add_flag("--largest", a.options.largest_component,
              "Keep only the largest connected component (drops noise specks)");
  s->add_option("--smooth", a.options.smooth_sigma_mm, "Gaussian pre-smoothing std-dev in mm (0 = none)")
      ->check(table_check(job_option("smooth")))
      ->capture_default_str();
  s->add_option("--threads", a.options.threads, "Worker threads (0 = all cores); the output does not depend on it")
      ->check(table_check(job_option("threads")))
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

bool ExtractArgs::parsed() const { return sub->parsed(); }

int ExtractArgs::run() {
  ExtractArgs& a = *this;
  if (a.quiet) spdlog::set_level(spdlog::level::warn);
  extract::ExtractOptions options = a.options;
  // --iso reads as the job's does: the option table's parser.
  pipeline::DecimateJob iso;
  if (Status s = pipeline::set_option(iso, *pipeline::find_option("iso"), a.iso); !s) {
    spdlog::error("--iso: '{}' is not {}", a.iso, pipeline::option_range_text(*pipeline::find_option("iso")));
    return kExitUsage;
  }
  if (Status s = pipeline::check_output_path(a.output); !s) {
    spdlog::error("{}", s.message());
    return kExitUsage;
  }
  options.iso = iso.iso.value_or(0.0);
  options.iso_name = iso.iso_name;
  ProgressLine line(a.quiet);
  auto r = pipeline::extract_volume(
      a.input, options, [&](std::string_view st, double f) { line(st, f); }, nullptr, a.dicom);
  line.finish();
  if (!r) {
    spdlog::error("{}", r.status().message());
    return kExitFailure;
  }
  const pipeline::ExtractedSurface& e = r.value();
  if (e.read_info.format == io::VolumeFormat::Dicom) {
    const io::DicomInfo& d = e.read_info.dicom;
    spdlog::info("{}: DICOM series {} ({}, {} slices, {})", a.input, d.series.uid, d.series.modality, d.series.slices,
                 d.transfer_syntax);
  }
  if (!e.read_info.warnings.empty()) spdlog::warn("{}: {}", a.input, e.read_info.warnings);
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
               double(pipeline::peak_rss_bytes()) / double(1 << 20));
  return 0;
}

template class Command<ExtractArgs>;

}  // namespace pare::cli
