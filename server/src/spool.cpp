#include "spool.h"

#include <spdlog/spdlog.h>
#include <algorithm>
#include <stdexcept>

#include "pare/io/mesh_io.h"
#include "util.h"

namespace pare::server::detail {
namespace fs = std::filesystem;

namespace {
constexpr std::size_t kMaxJobFileBytes = 16u << 20;
}  // namespace

fs::path Spool::dir_of(const std::string& id) const { return fs::path(root_) / "jobs" / id; }

std::string Spool::result_path(const Job& j) const { return (dir_of(j.id) / ("result." + j.format)).string(); }

std::pair<std::string, std::uint64_t> Spool::snapshot(Job& j) const { return {record_json(j).dump(1), ++j.version}; }

void Spool::write(Job& j, const std::string& text, std::uint64_t version) const {
  std::lock_guard lock(j.persist_mu);
  if (j.deleted || version <= j.persisted_version) return;
  const std::string path = (dir_of(j.id) / "job.json").string();
  if (Status s = io::write_file_atomically(path, text + "\n"); !s) {
    spdlog::error("job {}: state not saved: {}", j.id, s.message());
    return;
  }
  j.persisted_version = version;
}

Status Spool::create(Job& j, const std::string& text, std::uint64_t version) const {
  std::error_code ec;
  fs::create_directories(dir_of(j.id), ec);
  PARE_RETURN_IF_ERROR(io::write_file_atomically((dir_of(j.id) / "job.json").string(), text + "\n"));
  j.persisted_version = version;
  return Status::ok();
}

Result<std::vector<std::shared_ptr<Job>>> Spool::load() const {
  const fs::path root = fs::path(root_) / "jobs";
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec) return Status(ErrorCode::IoError, root.string() + ": " + ec.message());
  std::vector<std::shared_ptr<Job>> loaded;
  for (const fs::directory_entry& e : fs::directory_iterator(root, ec)) {
    const std::string id = e.path().filename().string();
    if (!e.is_directory() || id.size() != 16 || id.find_first_not_of("0123456789abcdef") != std::string::npos) continue;
    // Leftover temporaries of writes a killed daemon never finished.
    for (const fs::directory_entry& f : fs::directory_iterator(e.path(), ec))
      if (f.path().filename().string().find(".tmp-") != std::string::npos) fs::remove(f.path(), ec);
    const fs::path record = e.path() / "job.json";
    if (!fs::exists(record)) {
      // note: job.json is written before a submission is answered, so a
      // directory without one is an upload that was never accepted.
      spdlog::info("removing {}: a submission that was never accepted", e.path().string());
      fs::remove_all(e.path(), ec);
      continue;
    }
    Result<std::string> text = read_small_file(record.string(), kMaxJobFileBytes);
    auto j = std::make_shared<Job>();
    try {
      if (!text) throw std::runtime_error(text.status().message());
      record_from_json(nlohmann::json::parse(text.value()), id, *j);
    } catch (const std::exception& ex) {
      // Kept on disk for a person to look at; never silently deleted.
      spdlog::error("job {}: unreadable job.json, skipped: {}", id, ex.what());
      continue;
    }
    loaded.push_back(std::move(j));
  }
  std::sort(loaded.begin(), loaded.end(), [](const auto& a, const auto& b) { return a->seq < b->seq; });
  return loaded;
}

void Spool::erase(Job& j) const {
  std::lock_guard lock(j.persist_mu);
  j.deleted = true;
  std::error_code ec;
  fs::remove_all(dir_of(j.id), ec);
  if (ec) spdlog::warn("job {}: could not remove {}: {}", j.id, dir_of(j.id).string(), ec.message());
}

}  // namespace pare::server::detail
