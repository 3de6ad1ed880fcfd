#include "job_manager.h"

#include <unistd.h>

#include <spdlog/spdlog.h>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <span>
#include <thread>
#include <vector>

#include "pare/pipeline/job.h"
#include "pare/server/daemon.h"
#include "util.h"

namespace pare::server::detail {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

const char* state_name(JobState s) {
  switch (s) {
    case JobState::Queued: return "queued";
    case JobState::Running: return "running";
    case JobState::Done: return "done";
    case JobState::Failed: return "failed";
    case JobState::Cancelled: return "cancelled";
  }
  return "unknown";
}

namespace {

std::optional<JobState> state_from_name(std::string_view s) {
  for (JobState st : {JobState::Queued, JobState::Running, JobState::Done, JobState::Failed, JobState::Cancelled})
    if (s == state_name(st)) return st;
  return std::nullopt;
}

constexpr std::size_t kMaxJobFileBytes = 16u << 20;

// Overall percent from the pipeline's stages. The weights are rough shares of
// a 1M-triangle job's time; what matters is that the number only grows.
double overall_percent(std::string_view stage, double fraction, bool measure) {
  struct Span {
    std::string_view stage;
    double from, to;
  };
  static constexpr Span kPlain[] = {{"read", 0, 10}, {"decimate", 10, 90}, {"write", 90, 100}};
  static constexpr Span kMeasured[] = {{"read", 0, 5}, {"decimate", 5, 70}, {"write", 70, 75}, {"measure", 75, 100}};
  fraction = std::clamp(fraction, 0.0, 1.0);
  for (const Span& s : measure ? std::span<const Span>(kMeasured) : std::span<const Span>(kPlain))
    if (s.stage == stage) return s.from + (s.to - s.from) * fraction;
  return 0;
}

}  // namespace

struct Job {
  // Persisted.
  std::string id;
  std::uint64_t seq = 0;
  JobState state = JobState::Queued;
  std::string input;
  bool uploaded = false;
  std::string format;
  OptionList options;
  int attempts = 0;
  std::int64_t submitted_ms = 0, started_ms = 0, finished_ms = 0;
  std::string error;
  ordered_json report;  // null until done

  // In memory only.
  std::string stage;
  double progress = 0;  // percent
  bool measure = false;
  bool user_cancelled = false;
  bool checkpointed = false;  // cancelled by shutdown: goes back to queued
  CancelToken cancel;

  // Writes of job.json happen outside the manager's lock; these keep them in
  // order and stop a write into a job that has been deleted.
  std::mutex persist_mu;
  std::uint64_t version = 0, persisted_version = 0;
  bool deleted = false;
};

struct JobManager::Impl {
  ManagerOptions opt;
  mutable std::mutex mu;
  mutable std::condition_variable work_cv;     // workers: queue or stop changed
  mutable std::condition_variable changed_cv;  // anyone following a job
  mutable std::condition_variable janitor_cv;
  std::map<std::string, std::shared_ptr<Job>> jobs;
  std::deque<std::shared_ptr<Job>> queue;
  std::uint64_t next_seq = 1;
  bool stopping = false;
  int running = 0;
  std::vector<std::thread> workers;
  std::thread janitor;
  std::int64_t started_ms = 0;

  fs::path dir_of(const std::string& id) const { return fs::path(opt.spool) / "jobs" / id; }

  ordered_json record_json(const Job& j) const {
    ordered_json o;
    o["id"] = j.id;
    o["seq"] = j.seq;
    o["state"] = state_name(j.state);
    o["input"] = j.input;
    o["uploaded"] = j.uploaded;
    o["format"] = j.format;
    ordered_json opts = ordered_json::object();
    for (const auto& [k, v] : j.options) opts[k] = v;
    o["options"] = opts;
    o["attempts"] = j.attempts;
    o["submitted_ms"] = j.submitted_ms;
    o["started_ms"] = j.started_ms;
    o["finished_ms"] = j.finished_ms;
    o["error"] = j.error;
    o["report"] = j.report;
    return o;
  }

  // Call with `mu` held; returns what to write.
  std::pair<std::string, std::uint64_t> snapshot(Job& j) const { return {record_json(j).dump(1), ++j.version}; }

  // Call without `mu`.
  void write_snapshot(Job& j, const std::string& text, std::uint64_t version) const {
    std::lock_guard lock(j.persist_mu);
    if (j.deleted || version <= j.persisted_version) return;
    const std::string path = (dir_of(j.id) / "job.json").string();
    if (Status s = io::write_file_atomically(path, text + "\n"); !s) {
      spdlog::error("job {}: state not saved: {}", j.id, s.message());
      return;
    }
    j.persisted_version = version;
  }

  void persist(const std::shared_ptr<Job>& j) {
    std::pair<std::string, std::uint64_t> snap;
    {
      std::lock_guard lock(mu);
      snap = snapshot(*j);
    }
    write_snapshot(*j, snap.first, snap.second);
  }

  std::string result_path(const Job& j) const { return (dir_of(j.id) / ("result." + j.format)).string(); }

  ordered_json view_json(const Job& j, bool full) const {
    ordered_json o;
    o["id"] = j.id;
    o["state"] = state_name(j.state);
    o["stage"] = j.stage.empty() ? ordered_json(nullptr) : ordered_json(j.stage);
    o["progress"] = std::round(j.progress * 10) / 10;
    o["input"] = j.uploaded ? ordered_json("(uploaded)") : ordered_json(j.input);
    o["format"] = j.format;
    o["submitted"] = iso_utc(j.submitted_ms);
    o["started"] = j.started_ms ? ordered_json(iso_utc(j.started_ms)) : ordered_json(nullptr);
    o["finished"] = j.finished_ms ? ordered_json(iso_utc(j.finished_ms)) : ordered_json(nullptr);
    if (!full) {
      if (!j.error.empty()) o["error"] = j.error;
      return o;
    }
    ordered_json opts = ordered_json::object();
    for (const auto& [k, v] : j.options) opts[k] = v;
    o["options"] = opts;
    o["attempts"] = j.attempts;
    const std::int64_t now = now_ms();
    const std::int64_t start = j.started_ms ? j.started_ms : (is_finished(j.state) ? j.finished_ms : now);
    ordered_json t;
    t["queued_seconds"] = double(std::max<std::int64_t>(0, start - j.submitted_ms)) / 1000.0;
    if (j.started_ms)
      t["run_seconds"] =
          double(std::max<std::int64_t>(0, (j.finished_ms ? j.finished_ms : now) - j.started_ms)) / 1000.0;
    o["timings"] = t;
    o["error"] = j.error.empty() ? ordered_json(nullptr) : ordered_json(j.error);
    o["result"] = j.state == JobState::Done ? ordered_json("/jobs/" + j.id + "/result") : ordered_json(nullptr);
    o["report"] = j.report;
    return o;
  }

  // Removes a finished job's directory; call without `mu`, after taking it out of `jobs`.
  void erase_files(Job& j) const {
    std::lock_guard lock(j.persist_mu);
    j.deleted = true;
    std::error_code ec;
    fs::remove_all(dir_of(j.id), ec);
    if (ec) spdlog::warn("job {}: could not remove {}: {}", j.id, dir_of(j.id).string(), ec.message());
  }

  Status load();
  void worker_loop(int index);
  void run_one(const std::shared_ptr<Job>& j);
  void janitor_loop();
};

Status JobManager::Impl::load() {
  const fs::path root = fs::path(opt.spool) / "jobs";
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
      const nlohmann::json o = nlohmann::json::parse(text.value());
      j->id = o.at("id").get<std::string>();
      if (j->id != id) throw std::runtime_error("id does not match its directory");
      j->seq = o.at("seq").get<std::uint64_t>();
      const auto st = state_from_name(o.at("state").get<std::string>());
      if (!st) throw std::runtime_error("unknown state");
      j->state = *st;
      j->input = o.at("input").get<std::string>();
      j->uploaded = o.at("uploaded").get<bool>();
      j->format = o.at("format").get<std::string>();
      for (const auto& [k, v] : o.at("options").items()) j->options.emplace_back(k, v.get<std::string>());
      j->attempts = o.at("attempts").get<int>();
      j->submitted_ms = o.at("submitted_ms").get<std::int64_t>();
      j->started_ms = o.at("started_ms").get<std::int64_t>();
      j->finished_ms = o.at("finished_ms").get<std::int64_t>();
      j->error = o.at("error").get<std::string>();
      j->report = ordered_json(o.at("report"));
    } catch (const std::exception& ex) {
      // Kept on disk for a person to look at; never silently deleted.
      spdlog::error("job {}: unreadable job.json, skipped: {}", id, ex.what());
      continue;
    }
    loaded.push_back(std::move(j));
  }
  std::sort(loaded.begin(), loaded.end(), [](const auto& a, const auto& b) { return a->seq < b->seq; });
  int requeued = 0, failed = 0;
  for (const auto& j : loaded) {
    next_seq = std::max(next_seq, j->seq + 1);
    bool changed = false;
    if (j->state == JobState::Running) {
      changed = true;
      if (j->attempts >= kMaxAttempts) {
        j->state = JobState::Failed;
        j->finished_ms = now_ms();
        j->error = "interrupted " + std::to_string(j->attempts) + " times while running (the daemon died); not retried";
        ++failed;
      } else {
        j->state = JobState::Queued;
        ++requeued;
      }
    }
    if (j->state == JobState::Done) j->stage = "done", j->progress = 100;
    jobs[j->id] = j;
    if (j->state == JobState::Queued) queue.push_back(j);
    if (changed) {
      auto [text, version] = snapshot(*j);
      write_snapshot(*j, text, version);
    }
  }
  spdlog::info("spool {}: {} jobs, {} queued ({} interrupted and run again), {} failed after {} attempts", opt.spool,
               loaded.size(), queue.size(), requeued, failed, kMaxAttempts);
  return Status::ok();
}

void JobManager::Impl::worker_loop(int index) {
  for (;;) {
    std::shared_ptr<Job> j;
    {
      std::unique_lock lock(mu);
      work_cv.wait(lock, [&] { return stopping || !queue.empty(); });
      if (stopping) return;
      j = queue.front();
      queue.pop_front();
      j->state = JobState::Running;
      j->attempts += 1;
      j->started_ms = now_ms();
      j->finished_ms = 0;
      j->error.clear();
      j->stage = "read";
      j->progress = 0;
      ++running;
    }
    spdlog::info("job {}: running (worker {}, attempt {})", j->id, index, j->attempts);
    persist(j);
    changed_cv.notify_all();
    run_one(j);
    {
      std::lock_guard lock(mu);
      --running;
    }
    changed_cv.notify_all();
    work_cv.notify_all();
  }
}

void JobManager::Impl::run_one(const std::shared_ptr<Job>& j) {
  Status failure;
  pipeline::JobReport report;
  bool ok = false;
  Result<pipeline::DecimateJob> built = job_from_options(j->options);
  if (!built) {
    failure = built.status();
  } else {
    pipeline::DecimateJob dj = std::move(built.value());
    {
      std::lock_guard lock(mu);
      j->measure = dj.measure;
    }
    // The file may have changed since it was submitted (or since a restart).
    Result<std::string> input = checked_input_path(j->input);
    if (!input) {
      failure = input.status();
    } else {
      dj.input = input.value();
      dj.output = result_path(*j);
      const ProgressFn progress = [this, j](std::string_view stage, double fraction) {
        std::lock_guard lock(mu);
        const double pct = overall_percent(stage, fraction, j->measure);
        if (stage != j->stage) j->stage = std::string(stage);
        j->progress = std::max(j->progress, pct);
      };
      try {
        Result<pipeline::JobReport> r = pipeline::run_decimate(dj, progress, &j->cancel);
        if (r) {
          report = std::move(r.value());
          ok = true;
        } else {
          failure = r.status();
        }
      } catch (const std::exception& ex) {
        failure = Status(ErrorCode::Internal, std::string("internal error: ") + ex.what());
      }
    }
  }

  std::pair<std::string, std::uint64_t> snap;
  {
    std::lock_guard lock(mu);
    j->finished_ms = now_ms();
    if (ok) {
      j->state = JobState::Done;
      j->stage = "done";
      j->progress = 100;
      try {
        j->report = ordered_json::parse(pipeline::report_to_json(report));
      } catch (const std::exception&) {
        j->report = nullptr;
      }
    } else if (failure.code() == ErrorCode::Cancelled && j->checkpointed && !j->user_cancelled) {
      // Shutdown: back to the queue as if never started, for the next daemon.
      j->state = JobState::Queued;
      j->attempts -= 1;
      j->started_ms = j->finished_ms = 0;
      j->stage.clear();
      j->progress = 0;
    } else if (failure.code() == ErrorCode::Cancelled || j->user_cancelled) {
      j->state = JobState::Cancelled;
      j->error = "cancelled by request";
    } else {
      j->state = JobState::Failed;
      j->error = failure.message();
    }
    snap = snapshot(*j);
  }
  write_snapshot(*j, snap.first, snap.second);
  if (ok)
    spdlog::info("job {}: done, {} -> {} triangles in {:.2f} s", j->id, report.input_triangles, report.output_triangles,
                 report.seconds);
  else
    spdlog::info("job {}: {}: {}", j->id, state_name(j->state), failure.message());
}

void JobManager::Impl::janitor_loop() {
  if (opt.keep_seconds <= 0) return;
  const auto period =
      std::chrono::milliseconds(std::int64_t(std::clamp(opt.keep_seconds * 1000.0 / 10.0, 200.0, 60'000.0)));
  std::unique_lock lock(mu);
  while (!stopping) {
    const std::int64_t cutoff = now_ms() - std::int64_t(opt.keep_seconds * 1000.0);
    std::vector<std::shared_ptr<Job>> expired;
    for (auto it = jobs.begin(); it != jobs.end();) {
      if (is_finished(it->second->state) && it->second->finished_ms && it->second->finished_ms < cutoff) {
        expired.push_back(it->second);
        it = jobs.erase(it);
      } else {
        ++it;
      }
    }
    if (!expired.empty()) {
      lock.unlock();
      for (const auto& j : expired) {
        spdlog::info("job {}: expired, removed", j->id);
        erase_files(*j);
      }
      lock.lock();
    }
    janitor_cv.wait_for(lock, period, [&] { return stopping; });
  }
}

JobManager::JobManager(ManagerOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->opt = std::move(options);
  impl_->opt.workers = std::max(1, impl_->opt.workers);
  impl_->opt.queue_limit = std::max(0, impl_->opt.queue_limit);
}

JobManager::~JobManager() { shutdown(); }

Status JobManager::start() {
  PARE_RETURN_IF_ERROR(impl_->load());
  impl_->started_ms = now_ms();
  for (int i = 0; i < impl_->opt.workers; ++i) impl_->workers.emplace_back([this, i] { impl_->worker_loop(i); });
  impl_->janitor = std::thread([this] { impl_->janitor_loop(); });
  return Status::ok();
}

void JobManager::shutdown() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mu);
    if (m.stopping && m.workers.empty()) return;
    m.stopping = true;
    for (auto& [id, j] : m.jobs)
      if (j->state == JobState::Running) {
        j->checkpointed = true;
        j->cancel.cancel();
      }
  }
  m.work_cv.notify_all();
  m.janitor_cv.notify_all();
  m.changed_cv.notify_all();
  for (std::thread& t : m.workers) t.join();
  m.workers.clear();
  if (m.janitor.joinable()) m.janitor.join();
}

std::string JobManager::new_id() const { return random_hex(8); }

std::string JobManager::job_dir(const std::string& id) const { return impl_->dir_of(id).string(); }

namespace {
std::string queue_full_message(std::size_t waiting, int limit) {
  return "queue full: " + std::to_string(waiting) + " jobs waiting (pare serve --queue " + std::to_string(limit) +
         "); retry later";
}
}  // namespace

bool JobManager::queue_has_room(std::string* why) const {
  std::lock_guard lock(impl_->mu);
  if (impl_->stopping) {
    *why = "the daemon is shutting down";
    return false;
  }
  if (int(impl_->queue.size()) >= impl_->opt.queue_limit) {
    *why = queue_full_message(impl_->queue.size(), impl_->opt.queue_limit);
    return false;
  }
  return true;
}

SubmitOutcome JobManager::submit(NewJob nj, std::string* message) {
  Impl& m = *impl_;
  auto j = std::make_shared<Job>();
  j->id = std::move(nj.id);
  j->input = std::move(nj.input);
  j->uploaded = nj.uploaded;
  j->format = std::move(nj.format);
  j->options = std::move(nj.options);
  j->submitted_ms = now_ms();
  std::pair<std::string, std::uint64_t> snap;
  {
    std::lock_guard lock(m.mu);
    if (m.stopping) {
      *message = "the daemon is shutting down";
      return SubmitOutcome::ShuttingDown;
    }
    if (int(m.queue.size()) >= m.opt.queue_limit) {
      *message = queue_full_message(m.queue.size(), m.opt.queue_limit);
      return SubmitOutcome::QueueFull;
    }
    j->seq = m.next_seq++;
    snap = m.snapshot(*j);
  }
  std::error_code ec;
  fs::create_directories(m.dir_of(j->id), ec);
  // The record is on disk before the job can run or be answered, so a
  // client that got an id will find the job after any crash.
  const std::string path = (m.dir_of(j->id) / "job.json").string();
  if (Status s = io::write_file_atomically(path, snap.first + "\n"); !s) {
    *message = s.message();
    return SubmitOutcome::IoFailed;
  }
  j->persisted_version = snap.second;
  {
    std::lock_guard lock(m.mu);
    m.jobs[j->id] = j;
    m.queue.push_back(j);
  }
  spdlog::info("job {}: queued ({}, format {})", j->id, j->uploaded ? "uploaded input" : j->input, j->format);
  m.work_cv.notify_one();
  m.changed_cv.notify_all();
  return SubmitOutcome::Accepted;
}

std::optional<std::string> JobManager::status_json(const std::string& id) const {
  std::lock_guard lock(impl_->mu);
  const auto it = impl_->jobs.find(id);
  if (it == impl_->jobs.end()) return std::nullopt;
  return impl_->view_json(*it->second, true).dump();
}

std::string JobManager::list_json() const {
  std::vector<std::shared_ptr<Job>> all;
  ordered_json list = ordered_json::array();
  std::lock_guard lock(impl_->mu);
  for (const auto& [id, j] : impl_->jobs) all.push_back(j);
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) { return a->seq < b->seq; });
  for (const auto& j : all) list.push_back(impl_->view_json(*j, false));
  return ordered_json{{"jobs", list}}.dump();
}

std::string JobManager::health_json() const {
  std::lock_guard lock(impl_->mu);
  std::map<std::string, int> counts;
  for (JobState s : {JobState::Queued, JobState::Running, JobState::Done, JobState::Failed, JobState::Cancelled})
    counts[state_name(s)] = 0;
  for (const auto& [id, j] : impl_->jobs) counts[state_name(j->state)] += 1;
  ordered_json o;
  o["status"] = impl_->stopping ? "stopping" : "ok";
  o["version"] = "0.1.0";
  o["pid"] = long(::getpid());
  o["uptime_seconds"] = double(now_ms() - impl_->started_ms) / 1000.0;
  o["workers"] = impl_->opt.workers;
  o["queue_limit"] = impl_->opt.queue_limit;
  o["jobs"] = counts;
  return o.dump();
}

DeleteOutcome JobManager::remove(const std::string& id) {
  Impl& m = *impl_;
  std::shared_ptr<Job> gone, dequeued;
  {
    std::lock_guard lock(m.mu);
    const auto it = m.jobs.find(id);
    if (it == m.jobs.end()) return DeleteOutcome::NotFound;
    const std::shared_ptr<Job> j = it->second;
    if (j->state == JobState::Running) {
      j->user_cancelled = true;
      j->cancel.cancel();
      spdlog::info("job {}: cancel requested while running", id);
      return DeleteOutcome::CancelRequested;
    }
    if (j->state != JobState::Queued) {
      gone = j;
      m.jobs.erase(it);
    } else {
      m.queue.erase(std::remove(m.queue.begin(), m.queue.end(), j), m.queue.end());
      j->user_cancelled = true;
      j->state = JobState::Cancelled;
      j->error = "cancelled by request";
      j->finished_ms = now_ms();
      dequeued = j;
    }
  }
  if (gone) {
    spdlog::info("job {}: deleted with its result", id);
    m.erase_files(*gone);
    m.changed_cv.notify_all();
    return DeleteOutcome::Removed;
  }
  spdlog::info("job {}: cancelled before it ran", id);
  m.persist(dequeued);
  m.changed_cv.notify_all();
  return DeleteOutcome::CancelRequested;
}

std::optional<ResultView> JobManager::result(const std::string& id) const {
  std::lock_guard lock(impl_->mu);
  const auto it = impl_->jobs.find(id);
  if (it == impl_->jobs.end()) return std::nullopt;
  const Job& j = *it->second;
  return ResultView{j.state, impl_->result_path(j), j.format, j.error};
}

void JobManager::wait_for_change(int ms) const {
  std::unique_lock lock(impl_->mu);
  impl_->changed_cv.wait_for(lock, std::chrono::milliseconds(ms));
}

}  // namespace pare::server::detail
