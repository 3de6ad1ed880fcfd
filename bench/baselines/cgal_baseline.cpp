// cgal_baseline: CGAL's edge-collapse simplification with Lindstrom and Turk's
// cost and placement (Debian's libcgal-dev), on the same inputs as pare, for
// comparison: the topology-keeping edge collapse issue 14 names beside
// OpenMesh's.
//
//   cgal_baseline IN.ply --ratio R | --target-triangles N [--runs N (1)] [-o OUT.ply]
//
// The target is round(tris_in / R) triangles, or N. The mesh is a
// CGAL::Surface_mesh over Simple_cartesian<double>; the simplification is
// Surface_mesh_simplification::edge_collapse with LindstromTurk_cost and
// LindstromTurk_placement (CGAL's defaults, given explicitly) and a stop
// predicate on the face count, so the count alone stops it. Each collapse is
// checked by CGAL for the link condition and for triangles that would flip,
// so the topology is kept; the surviving vertex moves to Lindstrom and Turk's
// position (the vertices are not the input's). An interior collapse removes
// two triangles, so the count may end one below N, and above it when no
// collapse is left that CGAL allows.
//
// Input faces Surface_mesh refuses (a non-manifold edge or vertex) are dropped
// and counted as faces_rejected; 0 means the mesh went in whole. A vertex
// where several fans still meet is split into one per fan
// (Polygon_mesh_processing::duplicate_non_manifold_vertices, untimed), counted
// as vertices_split: the simplification assumes a manifold.
//
// Timed per run (wall and process CPU, cpu_s): edge_collapse() and
// collect_garbage(). Building the Surface_mesh from pare's arrays is not
// timed (build_s, the last run's); each run starts from a freshly built mesh.
// One thread. peak_rss_mb is the process peak (getrusage), reading included;
// call_peak_rss_mb the peak during the timed section alone (largest over the
// runs; the high-water mark is reset before each), against rss_before_mb,
// the RSS just before it (input and the Surface_mesh held).
// The output is compacted and written with pare's PLY writer so
// `pare info --json OUT.ply` can check its topology. One line to stdout:
//   tool=cgal setting=... tris_in=... tris_out=... target_tris=... ratio=... median_s=...
//   min_s=... max_s=... cpu_s=... mtris_per_s=... collapses=... faces_rejected=... build_s=...
//   rss_before_mb=... peak_rss_mb=... call_peak_rss_mb=... vertices_split=...

#include <CGAL/Polygon_mesh_processing/manifoldness.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/LindstromTurk_cost.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/LindstromTurk_placement.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "count_baseline.h"
#include "pare/core/mesh.h"
#include "pare/io/mesh_io.h"

namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using CgMesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace SMS = CGAL::Surface_mesh_simplification;

// Stops once the mesh has at most `target` faces (CGAL's own count predicates
// count edges, which on a mesh with boundaries is not a face count).
struct FaceCountStop {
  const CgMesh* mesh;
  std::size_t target;
  template <class F, class Profile>
  bool operator()(const F&, const Profile&, std::size_t, std::size_t) const {
    return mesh->number_of_faces() <= target;
  }
};

// Fills `cg` with the mesh's vertices (all of them, in order) and triangles;
// returns how many triangles Surface_mesh refused.
std::size_t build(const pare::Mesh& mesh, CgMesh& cg) {
  const std::size_t nv = mesh.vertex_count();
  cg.reserve(static_cast<CgMesh::size_type>(nv), static_cast<CgMesh::size_type>(3 * mesh.triangle_count() / 2 + nv),
             static_cast<CgMesh::size_type>(mesh.triangle_count()));
  std::vector<CgMesh::Vertex_index> vh(nv);
  for (std::size_t v = 0; v < nv; ++v)
    vh[v] = cg.add_vertex(Kernel::Point_3(mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]));
  std::size_t rejected = 0;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const pare::VertexIndex* f = &mesh.triangles[3 * t];
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2] ||
        cg.add_face(vh[f[0]], vh[f[1]], vh[f[2]]) == CgMesh::null_face())
      ++rejected;
  }
  return rejected;
}

}  // namespace

int main(int argc, char** argv) {
  const pare::bench::CountArgs args = pare::bench::parse_count_args(argc, argv, "cgal_baseline");

  auto read = pare::io::read_mesh(args.input);
  if (!read) {
    std::fprintf(stderr, "cgal_baseline: %s\n", read.status().message().c_str());
    return 1;
  }
  const pare::Mesh mesh = std::move(read).value();
  const std::size_t tris_in = mesh.triangle_count();
  const std::size_t target = args.target_for(tris_in);

  std::size_t rejected = 0, split = 0;
  std::size_t collapses = 0;
  std::unique_ptr<CgMesh> held;
  pare::bench::Timed timed = pare::bench::time_runs(
      args.runs,
      [&] {
        held.reset();
        held = std::make_unique<CgMesh>();
        rejected = build(mesh, *held);
        // note: Surface_mesh takes a vertex where two fans meet (it refuses
        // only a face that would make an edge non-manifold), and the
        // simplification's walk around such a vertex never ends: on Wuson
        // at 20:1 it ran for 10 minutes on 3,732 triangles. Each fan gets a
        // vertex of its own, as CGAL's manual asks.
        split = CGAL::Polygon_mesh_processing::duplicate_non_manifold_vertices(*held);
      },
      [&] {
        CgMesh& cg = *held;
        collapses = std::size_t(SMS::edge_collapse(cg, FaceCountStop{&cg, target},
                                                   CGAL::parameters::get_cost(SMS::LindstromTurk_cost<CgMesh>())
                                                       .get_placement(SMS::LindstromTurk_placement<CgMesh>())));
        cg.collect_garbage();
      });

  const CgMesh& cg = *held;
  const std::size_t tris_out = cg.number_of_faces();

  if (!args.output.empty()) {
    // After collect_garbage() the indices are dense; unreferenced vertices
    // (isolated input vertices) are dropped.
    std::vector<pare::VertexIndex> tris;
    tris.reserve(3 * tris_out);
    for (const auto f : cg.faces())
      for (const auto v : CGAL::vertices_around_face(cg.halfedge(f), cg))
        tris.push_back(static_cast<pare::VertexIndex>(v.idx()));
    const pare::Mesh out =
        pare::bench::compacted(std::move(tris), cg.number_of_vertices(), [&](std::size_t v, float* xyz) {
          const auto& p = cg.point(CgMesh::Vertex_index(static_cast<CgMesh::size_type>(v)));
          xyz[0] = static_cast<float>(p.x());
          xyz[1] = static_cast<float>(p.y());
          xyz[2] = static_cast<float>(p.z());
        });
    if (pare::Status st = pare::io::write_mesh(out, args.output); !st) {
      std::fprintf(stderr, "cgal_baseline: %s\n", st.message().c_str());
      return 1;
    }
  }

  pare::bench::print_count_line("cgal", "lindstrom_turk,edge_collapse", tris_in, tris_out, target, timed, collapses,
                                rejected, " vertices_split=" + std::to_string(split));
  return 0;
}
