// The daemon's page (docs/api.md, "The page"): the single-page app and its
// libraries from the web directory, and the meshes its viewer draws.
//
// GET /                        index.html (the access rules of access.h apply first)
// GET /web/PATH                a file of the web directory (app.js, lib/three/...)
// GET /jobs/ID/view/WHAT       a finished job's mesh for display, Draco glTF binary:
//                              WHAT = result, input, or error (the result coloured
//                              by each vertex's distance to the input, metrics/error_map.h)
// A view is made once and kept in the job's directory. A mesh above
// kDisplayTriangles is decimated by the pipeline to that many for display;
// the reply's X-Pare-* headers say so, and give the error map's scale.
#pragma once

#include <cstdint>
#include <string>

#include <httplib.h>

#include "job_manager.h"

namespace pare::server::detail {

inline constexpr std::uint64_t kDisplayTriangles = 1'000'000;

// `explicit_dir` if given, else $PARE_WEB_DIR, else BINDIR/../share/pare/web
// (installed), else BINDIR/../web (the build tree, where the build copies it).
// "" when none holds an index.html.
std::string find_web_dir(const std::string& explicit_dir);

void install_page_routes(httplib::Server& server, JobManager& jobs, const std::string& web_dir);

}  // namespace pare::server::detail
