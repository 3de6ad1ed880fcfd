#include "page.h"

#include <unistd.h>

#include <spdlog/spdlog.h>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>

#include "pare/io/mesh_io.h"
#include "pare/metrics/error_map.h"
#include "pare/pipeline/job.h"
#include "util.h"

namespace pare::server::detail {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr std::size_t kMaxWebFile = 32u << 20;

bool has_index(const fs::path& dir) {
  std::error_code ec;
  return !dir.empty() && fs::is_regular_file(dir / "index.html", ec);
}

const char* content_type(const std::string& path) {
  static constexpr std::pair<const char*, const char*> kTypes[] = {
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},   {".wasm", "application/wasm"},
      {".json", "application/json"},         {".svg", "image/svg+xml"}};
  const std::string ext = fs::path(path).extension().string();
  for (const auto& [e, type] : kTypes)
    if (ext == e) return type;
  return "application/octet-stream";
}

void reply_error(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_content(json{{"error", message}}.dump(), "application/json");
}

void serve_file(httplib::Response& res, const std::string& web_dir, const std::string& rel) {
  if (web_dir.empty())
    return reply_error(res, 404,
                       "the page's files are not installed: build the pare_web target (npm ci in server/web first) "
                       "or start the daemon with --web DIR");
  // note: the route's pattern already allows only [A-Za-z0-9_.-/]; ".." is all that could climb out.
  if (rel.find("..") != std::string::npos) return reply_error(res, 404, "no such file");
  Result<std::string> body = read_small_file(web_dir + "/" + rel, kMaxWebFile);
  if (!body) return reply_error(res, 404, "no such file: /web/" + rel);
  res.status = 200;
  res.set_content(body.value(), content_type(rel));
}

// The job's input as its record names it (the uploaded copy for an upload).
Result<std::string> job_input(const JobManager& jobs, const std::string& id) {
  Result<std::string> text = read_small_file(jobs.job_dir(id) + "/job.json", 1u << 20);
  if (!text) return text.status();
  try {
    return json::parse(text.value()).at("input").get<std::string>();
  } catch (const std::exception& e) {
    return Status(ErrorCode::IoError, "job " + id + ": unreadable job.json: " + e.what());
  }
}

struct DisplayMesh {
  Mesh mesh;
  std::uint64_t source_triangles = 0;
  bool decimated = false;
};

// The mesh at `path`, decimated by the job's own pipeline to kDisplayTriangles
// when it has more: a browser draws a few million triangles slowly or not at all.
Result<DisplayMesh> display_mesh(const std::string& path, const std::string& scratch_dir) {
  Result<Mesh> m = io::read_mesh(path);
  if (!m)
    return Status(m.status().code(), m.status().message() + " (a volume input has no mesh to show; its result does)");
  DisplayMesh d;
  d.source_triangles = m->triangle_count();
  if (d.source_triangles <= kDisplayTriangles) {
    d.mesh = std::move(m.value());
    return d;
  }
  m = Mesh{};
  pipeline::DecimateJob job;
  job.input = path;
  job.output = scratch_dir + "/.display-" + random_hex(8) + ".ply";
  job.spec.target_triangles = kDisplayTriangles;
  Result<pipeline::JobReport> r = pipeline::run_decimate(job);
  if (!r) return r.status();
  Result<Mesh> small = io::read_mesh(job.output);
  std::error_code ec;
  fs::remove(job.output, ec);
  if (!small) return small.status();
  d.mesh = std::move(small.value());
  d.decimated = true;
  return d;
}

struct View {
  std::string glb;
  json meta;
};

Result<View> build_view(const JobManager& jobs, const std::string& id, const std::string& what,
                        const std::string& result_path) {
  const std::string dir = jobs.job_dir(id);
  const bool from_input = what == "input";
  std::string source = result_path;
  if (from_input) {
    Result<std::string> input = job_input(jobs, id);
    if (!input) return input.status();
    source = input.value();
  }
  Result<DisplayMesh> shown = display_mesh(source, dir);
  if (!shown) return shown.status();
  json meta{{"what", what},
            {"triangles", shown->mesh.triangle_count()},
            {"source_triangles", shown->source_triangles},
            {"decimated_for_display", shown->decimated}};
  Mesh mesh = std::move(shown->mesh);
  if (what == "error") {
    Result<std::string> input = job_input(jobs, id);
    if (!input) return input.status();
    Result<Mesh> reference = io::read_mesh(input.value());
    if (!reference)
      return Status(reference.status().code(),
                    reference.status().message() + " (the error map needs the input as a mesh)");
    // note: a vertex of the display mesh is a vertex of the result (decimation only deletes), so its distance is the
    // result's.
    Result<metrics::ErrorMap> map = metrics::error_map(mesh, reference.value());
    if (!map) return map.status();
    meta["max_mm"] = map->max_mm;
    meta["mean_mm"] = map->mean_mm;
    meta["scale_mm"] = map->scale_mm;
    mesh = std::move(map->mesh);
  }
  Result<std::string> glb = io::encode_mesh(mesh, io::Format::Glb);
  if (!glb) return glb.status();
  return View{std::move(glb.value()), std::move(meta)};
}

class Views {
 public:
  explicit Views(JobManager& jobs) : jobs_(jobs) {}

  void get(const std::string& id, const std::string& what, httplib::Response& res) {
    const auto view = finished(id, res);
    if (!view) return;
    const std::string base = jobs_.job_dir(id) + "/view-" + what;
    // One view is made at a time: each may hold a large mesh, a BVH and a decimation.
    std::lock_guard<std::mutex> lock(mutex_);
    Result<std::string> glb = read_small_file(base + ".glb", std::size_t(1) << 32);
    Result<std::string> meta = read_small_file(base + ".json", 1u << 20);
    if (!glb || !meta) {
      const auto t0 = std::chrono::steady_clock::now();
      Result<View> v = build_view(jobs_, id, what, view->path);
      if (!v) return reply_error(res, 422, v.status().message());
      const std::string meta_text = v->meta.dump();
      if (Status s = io::write_file_atomically(base + ".glb", v->glb); !s) spdlog::warn("job {}: {}", id, s.message());
      if (Status s = io::write_file_atomically(base + ".json", meta_text); !s)
        spdlog::warn("job {}: {}", id, s.message());
      spdlog::info("job {}: {} view, {} bytes, {:.2f} s", id, what, v->glb.size(),
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      glb = std::move(v->glb);
      meta = meta_text;
    }
    res.status = 200;
    res.set_header("X-Pare-View", meta.value());
    res.set_content(glb.value(), "model/gltf-binary");
  }

  // The result in another format than the job wrote (that one is GET /jobs/ID/result, as written).
  void download(const std::string& id, const std::string& ext, httplib::Response& res) {
    const auto view = finished(id, res);
    if (!view) return;
    Result<Mesh> mesh = io::read_mesh(view->path);
    if (!mesh) return reply_error(res, 500, mesh.status().message());
    Result<std::string> bytes = io::encode_mesh(mesh.value(), io::format_from_path("result." + ext));
    if (!bytes) return reply_error(res, 422, bytes.status().message());
    res.status = 200;
    res.set_header("Content-Disposition", "attachment; filename=\"" + id + "." + ext + "\"");
    res.set_content(bytes.value(), "application/octet-stream");
  }

 private:
  // The job's result when it is done; else the reply says why not (404, 409).
  std::optional<ResultView> finished(const std::string& id, httplib::Response& res) const {
    const bool id_ok = id.size() == 16 && id.find_first_not_of("0123456789abcdef") == std::string::npos;
    auto view = id_ok ? jobs_.result(id) : std::nullopt;
    if (!view) {
      reply_error(res, 404, "no job '" + id + "'");
    } else if (view->state != JobState::Done) {
      reply_error(res, 409, "job " + id + " is " + state_name(view->state) + ": no result yet");
      view.reset();
    }
    return view;
  }

  JobManager& jobs_;
  std::mutex mutex_;
};

}  // namespace

std::string find_web_dir(const std::string& explicit_dir) {
  if (!explicit_dir.empty()) return has_index(explicit_dir) ? explicit_dir : "";
  if (const char* env = std::getenv("PARE_WEB_DIR"); env && *env) return has_index(env) ? env : "";
  std::error_code ec;
  const fs::path bin = fs::read_symlink("/proc/self/exe", ec).parent_path();
  if (ec) return "";
  for (const fs::path& dir : {bin / ".." / "share" / "pare" / "web", bin / ".." / "web"})
    if (has_index(dir)) return fs::weakly_canonical(dir, ec).string();
  return "";
}

void install_page_routes(httplib::Server& server, JobManager& jobs, const std::string& web_dir) {
  if (web_dir.empty())
    spdlog::warn("the page's files were not found (build the pare_web target, or --web DIR): only the API is served");
  else
    spdlog::info("page files: {}", web_dir);
  server.Get("/", [web_dir](const httplib::Request&, httplib::Response& res) {
    serve_file(res, web_dir, "index.html");
    res.set_header("Cache-Control", "no-store");
  });
  server.Get(R"(/web/([A-Za-z0-9_.\-/]+))", [web_dir](const httplib::Request& req, httplib::Response& res) {
    serve_file(res, web_dir, req.matches[1]);
  });
  auto views = std::make_shared<Views>(jobs);
  server.Get(R"(/jobs/([^/]+)/view/(result|input|error))",
             [views](const httplib::Request& req, httplib::Response& res) {
               views->get(req.matches[1], req.matches[2], res);
             });
  server.Get(R"(/jobs/([^/]+)/download/(ply|stl|obj|drc|pdrc|glb))",
             [views](const httplib::Request& req, httplib::Response& res) {
               views->download(req.matches[1], req.matches[2], res);
             });
}

}  // namespace pare::server::detail
