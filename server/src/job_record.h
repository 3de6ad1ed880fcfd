// A daemon job's record: what is persisted in SPOOL/jobs/ID/job.json and
// what is kept in memory beside it, the job's states and the one table of
// the transitions between them, and the JSON views the API serves.
#pragma once

#include <cstdint>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "job_manager.h"
#include "pare/core/progress.h"

namespace pare::server::detail {

// What happens to a job; the table in job_record.cpp says which state each
// event leads to from which state.
enum class JobEvent {
  Start,        // a worker takes it from the queue
  Finish,       // the pipeline returned a report
  Fail,         // the pipeline (or its options, or its input) failed
  Cancel,       // DELETE /jobs/ID, or the pipeline stopped at a cancel
  Checkpoint,   // the daemon is shutting down: back to the queue, the attempt not counted
  Interrupted,  // found running in the spool at start: the daemon died under it
  GiveUp,       // found running after kMaxAttempts interrupted attempts
};

// The state `event` takes a job in state `from` to; nullopt when the table
// has no such transition (a bug: the caller leaves the state as it is).
std::optional<JobState> next_state(JobState from, JobEvent event);
std::optional<JobState> state_from_name(std::string_view s);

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
  nlohmann::ordered_json report;  // null until done

  // In memory only.
  std::string stage;
  double progress = 0;  // percent
  ProgressCounts counts;  // a chunked decimation's pass and chunks done
  bool measure = false;
  bool user_cancelled = false;
  bool checkpointed = false;  // cancelled by shutdown: goes back to queued
  CancelToken cancel;

  // Writes of job.json happen outside the manager's lock; these keep them in
  // order and stop a write into a job that has been deleted.
  std::mutex persist_mu;
  std::uint64_t version = 0, persisted_version = 0;
  bool deleted = false;

  // Moves the job along the transition table; false (state unchanged) when
  // the table has no such move.
  bool apply(JobEvent event);
};

// job.json's content.
nlohmann::ordered_json record_json(const Job& j);
// Fills `j` from job.json's content; throws (nlohmann or std::runtime_error)
// on a record it cannot use. `id` is the record's directory name.
void record_from_json(const nlohmann::json& o, const std::string& id, Job& j);
// GET /jobs/ID (full) and one entry of GET /jobs (not full).
nlohmann::ordered_json view_json(const Job& j, bool full);

// Overall percent from the pipeline's stages, only ever growing.
double overall_percent(std::string_view stage, double fraction, bool measure);

}  // namespace pare::server::detail
