#include "job_record.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <stdexcept>

#include "util.h"

namespace pare::server::detail {
namespace {

using nlohmann::ordered_json;

struct Transition {
  JobState from;
  JobEvent event;
  JobState to;
};

// Every move a job can make; anything else is a bug. Done, Failed and
// Cancelled are final: a finished job is only ever deleted.
constexpr std::array kTransitions = {
    Transition{JobState::Queued, JobEvent::Start, JobState::Running},
    Transition{JobState::Queued, JobEvent::Cancel, JobState::Cancelled},
    Transition{JobState::Running, JobEvent::Finish, JobState::Done},
    Transition{JobState::Running, JobEvent::Fail, JobState::Failed},
    Transition{JobState::Running, JobEvent::Cancel, JobState::Cancelled},
    Transition{JobState::Running, JobEvent::Checkpoint, JobState::Queued},
    Transition{JobState::Running, JobEvent::Interrupted, JobState::Queued},
    Transition{JobState::Running, JobEvent::GiveUp, JobState::Failed},
};

constexpr std::array kStates = {JobState::Queued, JobState::Running, JobState::Done, JobState::Failed,
                                JobState::Cancelled};

}  // namespace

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

std::optional<JobState> state_from_name(std::string_view s) {
  for (JobState st : kStates)
    if (s == state_name(st)) return st;
  return std::nullopt;
}

std::optional<JobState> next_state(JobState from, JobEvent event) {
  for (const Transition& t : kTransitions)
    if (t.from == from && t.event == event) return t.to;
  return std::nullopt;
}

bool Job::apply(JobEvent event) {
  const std::optional<JobState> to = next_state(state, event);
  if (!to) return false;
  state = *to;
  return true;
}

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

ordered_json record_json(const Job& j) {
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

void record_from_json(const nlohmann::json& o, const std::string& id, Job& j) {
  j.id = o.at("id").get<std::string>();
  if (j.id != id) throw std::runtime_error("id does not match its directory");
  j.seq = o.at("seq").get<std::uint64_t>();
  const auto st = state_from_name(o.at("state").get<std::string>());
  if (!st) throw std::runtime_error("unknown state");
  j.state = *st;
  j.input = o.at("input").get<std::string>();
  j.uploaded = o.at("uploaded").get<bool>();
  j.format = o.at("format").get<std::string>();
  for (const auto& [k, v] : o.at("options").items()) j.options.emplace_back(k, v.get<std::string>());
  j.attempts = o.at("attempts").get<int>();
  j.submitted_ms = o.at("submitted_ms").get<std::int64_t>();
  j.started_ms = o.at("started_ms").get<std::int64_t>();
  j.finished_ms = o.at("finished_ms").get<std::int64_t>();
  j.error = o.at("error").get<std::string>();
  j.report = ordered_json(o.at("report"));
}

ordered_json view_json(const Job& j, bool full) {
  ordered_json o;
  o["id"] = j.id;
  o["state"] = state_name(j.state);
  o["stage"] = j.stage.empty() ? ordered_json(nullptr) : ordered_json(j.stage);
  o["progress"] = std::round(j.progress * 10) / 10;
  if (j.state == JobState::Running && j.counts.chunks > 0)
    o["chunks"] = {{"pass", j.counts.pass}, {"done", j.counts.chunks_done}, {"of", j.counts.chunks}};
  // The seconds left: the time so far scaled by the percent still to go.
  const double elapsed = j.started_ms ? double(now_ms() - j.started_ms) / 1000.0 : 0.0;
  o["eta_seconds"] = j.state == JobState::Running && j.progress >= 2 && elapsed >= 1
                         ? ordered_json(std::round(elapsed * (100.0 - j.progress) / j.progress))
                         : ordered_json(nullptr);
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
    t["run_seconds"] = double(std::max<std::int64_t>(0, (j.finished_ms ? j.finished_ms : now) - j.started_ms)) / 1000.0;
  o["timings"] = t;
  o["error"] = j.error.empty() ? ordered_json(nullptr) : ordered_json(j.error);
  o["result"] = j.state == JobState::Done ? ordered_json("/jobs/" + j.id + "/result") : ordered_json(nullptr);
  o["report"] = j.report;
  return o;
}

}  // namespace pare::server::detail
