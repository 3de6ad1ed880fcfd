// The daemon's durable spool: one directory a job, SPOOL/jobs/ID/, holding
// job.json (its record, rewritten atomically on every state change) and
// result.FORMAT. A record is on disk before the job's id is answered.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "job_record.h"
#include "pare/core/status.h"

namespace pare::server::detail {

class Spool {
 public:
  explicit Spool(std::string root = {}) : root_(std::move(root)) {}
  const std::string& root() const { return root_; }

  std::filesystem::path dir_of(const std::string& id) const;
  std::string result_path(const Job& j) const;  // SPOOL/jobs/ID/result.EXT

  // Call with the manager's lock held: the record's text and its version.
  std::pair<std::string, std::uint64_t> snapshot(Job& j) const;
  // Call without the lock: writes a snapshot unless a newer one was written
  // or the job was deleted meanwhile. A failure is logged; the job goes on.
  void write(Job& j, const std::string& text, std::uint64_t version) const;
  // A new job's directory and first record; its failure refuses the submission.
  Status create(Job& j, const std::string& text, std::uint64_t version) const;
  // Every readable record, in submission order. Leftover temporaries and the
  // directories of submissions never accepted are removed; an unreadable
  // record is logged and left for a person to look at.
  Result<std::vector<std::shared_ptr<Job>>> load() const;
  // Removes a job's directory; no later write goes into it.
  void erase(Job& j) const;

 private:
  std::string root_;
};

}  // namespace pare::server::detail
