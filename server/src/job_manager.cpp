// The job manager: the bounded queue, the worker threads, cancellation and
// the expiry sweep, over the job records (job_record.h) in the spool (spool.h).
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

#include "job_record.h"
#include "pare/pipeline/job.h"
#include "pare/server/daemon.h"
#include "spool.h"
#include "util.h"

namespace pare::server::detail {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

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

  Spool spool;

  void persist(const std::shared_ptr<Job>& j) {
    std::pair<std::string, std::uint64_t> snap;
    {
      std::lock_guard lock(mu);
      snap = spool.snapshot(*j);
    }
    spool.write(*j, snap.first, snap.second);
  }

  Status load();
  void worker_loop(int index);
  void run_one(const std::shared_ptr<Job>& j);
  void janitor_loop();
};

Status JobManager::Impl::load() {
  PARE_ASSIGN_OR_RETURN(const std::vector<std::shared_ptr<Job>> loaded, spool.load());
  int requeued = 0, failed = 0;
  for (const auto& j : loaded) {
    next_seq = std::max(next_seq, j->seq + 1);
    bool changed = false;
    if (j->state == JobState::Running) {
      changed = true;
      if (j->attempts >= kMaxAttempts) {
        j->apply(JobEvent::GiveUp);
        j->finished_ms = now_ms();
        j->error = "interrupted " + std::to_string(j->attempts) + " times while running (the daemon died); not retried";
        ++failed;
      } else {
        j->apply(JobEvent::Interrupted);
        ++requeued;
      }
    }
    if (j->state == JobState::Done) j->stage = "done", j->progress = 100;
    jobs[j->id] = j;
    if (j->state == JobState::Queued) queue.push_back(j);
    if (changed) {
      auto [text, version] = spool.snapshot(*j);
      spool.write(*j, text, version);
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
      j->apply(JobEvent::Start);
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
      dj.output = spool.result_path(*j);
      const ProgressFn progress = [this, j](std::string_view stage, double fraction) {
        std::lock_guard lock(mu);
        const double pct = overall_percent(stage, fraction, j->measure);
        if (stage != j->stage) j->stage = std::string(stage);
        j->progress = std::max(j->progress, pct);
      };
      try {
        const ProgressCountsFn counts = [this, j](const ProgressCounts& c) {
          std::lock_guard lock(mu);
          j->counts = c;
        };
        Result<pipeline::JobReport> r = pipeline::run_decimate(dj, progress, &j->cancel, counts);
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
      j->apply(JobEvent::Finish);
      j->stage = "done";
      j->progress = 100;
      try {
        j->report = ordered_json::parse(pipeline::report_to_json(report));
      } catch (const std::exception&) {
        j->report = nullptr;
      }
    } else if (failure.code() == ErrorCode::Cancelled && j->checkpointed && !j->user_cancelled) {
      // Shutdown: back to the queue as if never started, for the next daemon.
      j->apply(JobEvent::Checkpoint);
      j->attempts -= 1;
      j->started_ms = j->finished_ms = 0;
      j->stage.clear();
      j->progress = 0;
    } else if (failure.code() == ErrorCode::Cancelled || j->user_cancelled) {
      j->apply(JobEvent::Cancel);
      j->error = "cancelled by request";
    } else {
      j->apply(JobEvent::Fail);
      j->error = failure.message();
    }
    snap = spool.snapshot(*j);
  }
  spool.write(*j, snap.first, snap.second);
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
        spool.erase(*j);
      }
      lock.lock();
    }
    janitor_cv.wait_for(lock, period, [&] { return stopping; });
  }
}

JobManager::JobManager(ManagerOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->opt = std::move(options);
  impl_->spool = Spool(impl_->opt.spool);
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

std::string JobManager::job_dir(const std::string& id) const { return impl_->spool.dir_of(id).string(); }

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
    snap = m.spool.snapshot(*j);
  }
  // The record is on disk before the job can run or be answered, so a
  // client that got an id will find the job after any crash.
  if (Status s = m.spool.create(*j, snap.first, snap.second); !s) {
    *message = s.message();
    return SubmitOutcome::IoFailed;
  }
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
  return view_json(*it->second, true).dump();
}

std::string JobManager::list_json() const {
  std::vector<std::shared_ptr<Job>> all;
  ordered_json list = ordered_json::array();
  std::lock_guard lock(impl_->mu);
  for (const auto& [id, j] : impl_->jobs) all.push_back(j);
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) { return a->seq < b->seq; });
  for (const auto& j : all) list.push_back(view_json(*j, false));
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
      j->apply(JobEvent::Cancel);
      j->error = "cancelled by request";
      j->finished_ms = now_ms();
      dequeued = j;
    }
  }
  if (gone) {
    spdlog::info("job {}: deleted with its result", id);
    m.spool.erase(*gone);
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
  return ResultView{j.state, impl_->spool.result_path(j), j.format, j.error};
}

void JobManager::wait_for_change(int ms) const {
  std::unique_lock lock(impl_->mu);
  impl_->changed_cv.wait_for(lock, std::chrono::milliseconds(ms));
}

}  // namespace pare::server::detail
