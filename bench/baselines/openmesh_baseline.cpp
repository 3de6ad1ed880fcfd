// openmesh_baseline: OpenMesh's decimater (Debian's libopenmesh-dev) with the
// quadric module alone, on the same inputs as pare, for comparison.
//
//   openmesh_baseline IN.ply --ratio R | --target-triangles N [--runs N (1)] [-o OUT.ply]
//
// The target is round(tris_in / R) triangles, or N. The mesh is an
// OpenMesh::TriMesh_ArrayKernelT (float points); the decimater is
// OpenMesh::Decimater::DecimaterT with ModQuadricT as its only module, used as
// the priority (no error bound, so nothing but the count stops it), then
// decimate_to_faces(0, N) and garbage_collection(). The collapses are
// OpenMesh's halfedge collapses (v0 moves onto v1; no optimal placement), each
// checked by BaseDecimaterT::is_collapse_legal (the link condition through
// is_collapse_ok, no boundary vertex pulled inwards, no valence-3 pair
// removed), so the topology is kept; nothing else is enabled. On a closed mesh
// every collapse removes two triangles, so an odd N ends one below it, and
// the decimater may stop above N when no legal collapse is left.
//
// Input faces OpenMesh's halfedge structure refuses (a non-manifold edge or
// vertex) are dropped and counted as faces_rejected; 0 means the mesh went in
// whole.
//
// Timed per run (wall and process CPU, cpu_s): the DecimaterT construction,
// adding the module, initialize() (the quadrics), decimate_to_faces() and
// garbage_collection(). Building the OpenMesh mesh from pare's arrays is not
// timed (build_s, the last run's); each run starts from a freshly built mesh.
// One thread. peak_rss_mb is the process peak (getrusage), reading included;
// call_peak_rss_mb the peak during the timed section alone (largest over the
// runs; the high-water mark is reset through /proc/self/clear_refs before
// each), against rss_before_mb, the RSS just before it (input and the
// OpenMesh mesh held).
// The output is compacted (unreferenced vertices dropped) and written with
// pare's PLY writer so `pare info --json OUT.ply` can check its topology.
// One line to stdout:
//   tool=openmesh setting=... tris_in=... tris_out=... target_tris=... ratio=... median_s=...
//   min_s=... max_s=... cpu_s=... mtris_per_s=... collapses=... faces_rejected=... build_s=...
//   rss_before_mb=... peak_rss_mb=... call_peak_rss_mb=...

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "count_baseline.h"
#include "pare/core/mesh.h"
#include "pare/io/mesh_io.h"

namespace {

using OmMesh = OpenMesh::TriMesh_ArrayKernelT<>;
using Decimater = OpenMesh::Decimater::DecimaterT<OmMesh>;
using QuadricModule = OpenMesh::Decimater::ModQuadricT<OmMesh>::Handle;

// Fills `om` with the mesh's vertices (all of them, in order, so handle index
// == pare index) and triangles; returns how many triangles OpenMesh refused.
std::size_t build(const pare::Mesh& mesh, OmMesh& om) {
  const std::size_t nv = mesh.vertex_count();
  om.reserve(nv, 3 * mesh.triangle_count() / 2 + nv, mesh.triangle_count());
  std::vector<OmMesh::VertexHandle> vh(nv);
  for (std::size_t v = 0; v < nv; ++v)
    vh[v] = om.add_vertex(OmMesh::Point(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]));
  std::size_t rejected = 0;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const pare::VertexIndex* f = &mesh.triangles[3 * t];
    if (!om.add_face(vh[f[0]], vh[f[1]], vh[f[2]]).is_valid()) ++rejected;
  }
  return rejected;
}

}  // namespace

int main(int argc, char** argv) {
  const pare::bench::CountArgs args = pare::bench::parse_count_args(argc, argv, "openmesh_baseline");

  auto read = pare::io::read_mesh(args.input);
  if (!read) {
    std::fprintf(stderr, "openmesh_baseline: %s\n", read.status().message().c_str());
    return 1;
  }
  const pare::Mesh mesh = std::move(read).value();
  const std::size_t tris_in = mesh.triangle_count();
  const std::size_t target = args.target_for(tris_in);

  std::size_t rejected = 0;
  std::size_t collapses = 0;
  std::unique_ptr<OmMesh> held;
  pare::bench::Timed timed = pare::bench::time_runs(
      args.runs,
      [&] {
        held.reset();
        held = std::make_unique<OmMesh>();
        rejected = build(mesh, *held);
      },
      [&] {
        OmMesh& om = *held;
        Decimater decimater(om);
        QuadricModule quadric;
        decimater.add(quadric);
        decimater.module(quadric).unset_max_err();  // priority only: the count decides
        if (!decimater.initialize()) {
          std::fprintf(stderr, "openmesh_baseline: the decimater did not initialize\n");
          std::exit(1);
        }
        collapses = decimater.decimate_to_faces(0, target);
        om.garbage_collection();  // while the decimater still holds the status flags
      });

  const OmMesh& om = *held;
  // garbage_collection() removed the deleted faces; the status flags went with
  // the decimater, so nothing here may ask for them.
  const std::size_t tris_out = om.n_faces();

  if (!args.output.empty()) {
    // Referenced vertices in OpenMesh's (post-collection) order.
    std::vector<pare::VertexIndex> tris;
    tris.reserve(3 * tris_out);
    for (const auto fh : om.faces())
      for (const auto vh : om.fv_range(fh)) tris.push_back(static_cast<pare::VertexIndex>(vh.idx()));
    const pare::Mesh out = pare::bench::compacted(std::move(tris), om.n_vertices(), [&](std::size_t v, float* xyz) {
      const auto& p = om.point(OmMesh::VertexHandle(static_cast<int>(v)));
      for (int j = 0; j < 3; ++j) xyz[j] = p[j];
    });
    if (pare::Status st = pare::io::write_mesh(out, args.output); !st) {
      std::fprintf(stderr, "openmesh_baseline: %s\n", st.message().c_str());
      return 1;
    }
  }

  pare::bench::print_count_line("openmesh", "quadric,halfedge_collapse", tris_in, tris_out, target, timed, collapses,
                                rejected);
  return 0;
}
