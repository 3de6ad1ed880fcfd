// The daemon's jobs: the durable spool, the bounded queue, the worker threads
// that run pipeline::run_decimate, and the JSON views the API serves.
//
// A submission's record is in SPOOL/jobs/ID/job.json before its id is
// answered; every later state change is written there (atomically) as it
// happens, so a SIGKILL loses at most the change in flight and the job looks
// one step earlier (a running job that just finished is run again). Progress
// is kept in memory only.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "pare/core/status.h"
#include "pare/server/job_options.h"

namespace pare::server::detail {

enum class JobState { Queued, Running, Done, Failed, Cancelled };
const char* state_name(JobState s);
inline bool is_finished(JobState s) { return s == JobState::Done || s == JobState::Failed || s == JobState::Cancelled; }

struct ManagerOptions {
  std::string spool;
  int workers = 1;
  int queue_limit = 64;
  double keep_seconds = 0;  // 0 = forever
};

struct NewJob {
  std::string id;     // from JobManager::new_id()
  std::string input;  // checked absolute path
  bool uploaded = false;
  std::string format;  // output format / result extension
  OptionList options;  // validated by job_from_options
};

enum class SubmitOutcome { Accepted, QueueFull, ShuttingDown, IoFailed };
enum class DeleteOutcome { NotFound, CancelRequested, Removed };

struct ResultView {
  JobState state = JobState::Queued;
  std::string path;  // SPOOL/jobs/ID/result.EXT
  std::string format;
  std::string error;
};

class JobManager {
 public:
  explicit JobManager(ManagerOptions options);
  ~JobManager();
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  // Reads every job in the spool (see daemon.h for what happens to each) and
  // starts the workers and the expiry sweep.
  Status start();
  // Cancels the running jobs as a checkpoint (they go back to queued, the
  // attempt not counted), waits for the workers and persists every state.
  void shutdown();

  std::string new_id() const;
  std::string job_dir(const std::string& id) const;
  // False with the reason when a submission now would be refused (queue full, shutting down).
  bool queue_has_room(std::string* why) const;
  SubmitOutcome submit(NewJob job, std::string* message);

  std::optional<std::string> status_json(const std::string& id) const;
  std::string list_json() const;
  std::string health_json() const;
  // Queued or running: cancel (a running job stops at its next chunk). Finished: delete job and result.
  DeleteOutcome remove(const std::string& id);
  std::optional<ResultView> result(const std::string& id) const;
  // Blocks until some job changes state or `ms` pass; for streams following a job.
  void wait_for_change(int ms) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace pare::server::detail
