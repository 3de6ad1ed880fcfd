#include "client_commands.h"

#include <spawn.h>
#include <sys/wait.h>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "command_impl.h"
#include "option_checks.h"
#include "pare/pipeline/options.h"
#include "pare/server/client.h"
#include "pare/server/daemon.h"
#include "pare/server/job_options.h"

extern char** environ;

namespace pare::cli {
namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

using nlohmann::json;

std::string error_of(const server::HttpReply& r) {
  try {
    return json::parse(r.body).at("error").get<std::string>();
  } catch (const std::exception&) {
    return r.body;
  }
}

// The format `submit -o OUT` asks the daemon for: OUT's extension, which
// must agree with --format when both are given. "" and a message otherwise.
std::string result_format(const std::string& output, const std::string& format, std::string& error) {
  if (output.empty()) return format;
  if (output == "-") {
    error = "submit: -o takes a file name (the result is fetched into it)";
    return "";
  }
  if (Status s = pipeline::check_output_path(output); !s) {
    error = "submit: " + s.message();
    return "";
  }
  std::string ext = std::filesystem::path(output).extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (!server::is_output_format(ext)) {
    error = "submit: " + output + ": the daemon writes " + server::output_formats_text() + ", not ." + ext;
    return "";
  }
  if (!format.empty() && format != ext) {
    error = "submit: --format " + format + " does not match -o " + output + " (." + ext +
            "); give one of them, or make them agree";
    return "";
  }
  return ext;
}

// Prints the URL, then hands it to xdg-open when a desktop session is there
// (DISPLAY or WAYLAND_DISPLAY); on a server the printed URL is the answer.
int open_page(const std::string& url) {
  std::printf("%s\n", url.c_str());
  std::fflush(stdout);
  const char* x = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  if (!(x && *x) && !(w && *w)) return 0;
  pid_t pid = -1;
  const char* argv[] = {"xdg-open", url.c_str(), nullptr};
  if (::posix_spawnp(&pid, "xdg-open", nullptr, nullptr, const_cast<char* const*>(argv), environ) != 0) {
    spdlog::warn("xdg-open not found: open the URL above in a browser");
    return 0;
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) spdlog::warn("xdg-open failed: open the URL above in a browser");
  return 0;
}

bool finished(const std::string& state) { return state == "done" || state == "failed" || state == "cancelled"; }

}  // namespace

struct ClientArgs {
  explicit ClientArgs(CLI::App& app);
  bool parsed() const;
  int run();

  CLI::App *submit = nullptr, *status = nullptr, *jobs = nullptr, *wait = nullptr, *cancel = nullptr, *fetch = nullptr;
  CLI::App* open = nullptr;
  std::string spool;
  std::string id, input, output, format;
  bool wait_flag = false, json_flag = false;
  std::string submit_format;  // what the result is asked for in: -o's extension or --format
  double timeout = 0;
  // Decimate options as typed; the daemon validates them (one validator for every client).
  std::map<std::string, std::string> values;
  std::map<std::string, bool> flags;

  Result<server::DaemonAddress> daemon() const { return server::find_daemon(server::resolve_spool_dir(spool)); }

  void add_spool(CLI::App* s) {
    s->add_option("--spool", spool, "Spool directory of the daemon (default: $PARE_SPOOL, else the per-user one)");
  }

  int check_submit();
  int run_submit(server::Client& c) const;
  int run_wait(server::Client& c, const std::string& id, bool print_json) const;
  int run_fetch(server::Client& c, const std::string& id, const std::string& out) const;
};

ClientArgs::ClientArgs(CLI::App& app) {
  ClientArgs& a = *this;
  a.submit = app.add_subcommand("submit", "Queue a decimation job on the daemon: pare submit IN --ratio 8.5 [--wait]");
  a.submit
      ->add_option("input", a.input,
                   "Input mesh (.ply, .stl, .obj, .drc, .pdrc, .glb) or volume (with --iso), read by the daemon")
      ->required();
  for (const pipeline::OptionInfo& o : pipeline::job_options()) {
    if (!o.daemon) continue;
    const std::string name = "--" + std::string(o.name);
    if (o.type == pipeline::OptionType::Flag)
      a.submit->add_flag(name, a.flags[std::string(o.name)], std::string(o.help));
    else
      a.submit->add_option(name, a.values[std::string(o.name)], std::string(o.help));
  }
  a.submit->add_option(
      "--format", a.format,
      "Result format: " + server::output_formats_text() + " (default: the extension of -o, else the input's)");
  a.submit->add_flag("--wait", a.wait_flag, "Wait until the job ends; exit 0 only if it is done");
  a.submit->add_option("-o,--output", a.output,
                       "With --wait: fetch the result to this file; its extension sets the format");
  a.add_spool(a.submit);

  a.status = app.add_subcommand("status", "A job's state, progress, timings and report (JSON)");
  a.status->add_option("id", a.id, "Job id")->required();
  a.add_spool(a.status);

  a.jobs = app.add_subcommand("jobs", "List the daemon's jobs");
  a.jobs->add_flag("--json", a.json_flag, "Print the JSON list");
  a.add_spool(a.jobs);

  a.wait = app.add_subcommand("wait", "Wait until a job ends; exit 0 if it is done, 1 if it failed or was cancelled");
  a.wait->add_option("id", a.id, "Job id")->required();
  a.wait->add_option("--timeout", a.timeout, "Give up after this many seconds (0 = never)")
      ->check(number_check(0, std::numeric_limits<double>::infinity(), false));
  a.add_spool(a.wait);

  a.cancel = app.add_subcommand("cancel", "Cancel a queued or running job (a finished one is deleted with its result)");
  a.cancel->add_option("id", a.id, "Job id")->required();
  a.add_spool(a.cancel);

  a.fetch = app.add_subcommand("fetch", "Download a job's result (waits while it runs); written atomically");
  a.fetch->add_option("id", a.id, "Job id")->required();
  a.fetch->add_option("-o,--output", a.output, "Output file")->required();
  a.add_spool(a.fetch);

  a.open = app.add_subcommand("open", "Print the daemon's page URL (token included) and open it in a desktop browser");
  a.add_spool(a.open);
}

bool ClientArgs::parsed() const {
  const ClientArgs& a = *this;
  return a.submit->parsed() || a.status->parsed() || a.jobs->parsed() || a.wait->parsed() || a.cancel->parsed() ||
         a.fetch->parsed() || a.open->parsed();
}

int ClientArgs::run_submit(server::Client& c) const {
  std::error_code ec;
  const std::string path = std::filesystem::absolute(input, ec).string();
  json body{{"input", path}};
  if (!submit_format.empty()) body["format"] = submit_format;
  json options = json::object();
  for (const auto& [name, set] : flags)
    if (set) options[name] = true;
  for (const auto& [name, value] : values) {
    if (value.empty()) continue;
    // Numbers go as JSON numbers when they read as such; anything else as
    // text, for the daemon to accept (sizes like 1G) or refuse with a reason.
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (end == value.c_str() + value.size() && value.find_first_of("xXnN") == std::string::npos)
      options[name] = value.find_first_of(".eE") == std::string::npos ? json(std::stoll(value)) : json(v);
    else
      options[name] = value;
  }
  body["options"] = options;
  Result<server::HttpReply> r = c.post_json("/jobs", body.dump());
  if (!r) {
    spdlog::error("{}", r.status().message());
    return kExitFailure;
  }
  if (r->status != 202) {
    spdlog::error("submit: HTTP {}: {}", r->status, error_of(r.value()));
    return kExitFailure;
  }
  const std::string id = json::parse(r->body).at("id").get<std::string>();
  std::printf("%s\n", id.c_str());
  std::fflush(stdout);
  if (!wait_flag) return 0;
  const int code = run_wait(c, id, false);
  if (code != 0 || output.empty()) return code;
  return run_fetch(c, id, output);
}

int ClientArgs::run_wait(server::Client& c, const std::string& job, bool print_json) const {
  const auto start = std::chrono::steady_clock::now();
  auto pause = std::chrono::milliseconds(50);
  for (;;) {
    Result<server::HttpReply> r = c.get("/jobs/" + job);
    if (!r) {
      spdlog::error("{}", r.status().message());
      return kExitFailure;
    }
    if (r->status != 200) {
      spdlog::error("{}: HTTP {}: {}", job, r->status, error_of(r.value()));
      return kExitFailure;
    }
    const json j = json::parse(r->body);
    const std::string state = j.at("state").get<std::string>();
    if (finished(state)) {
      if (print_json) std::printf("%s\n", j.dump(2).c_str());
      if (state == "done") return 0;
      spdlog::error("job {} {}: {}", job, state,
                    j.value("error", json("")).is_string() ? j["error"].get<std::string>() : "");
      return kExitFailure;
    }
    if (timeout > 0 && std::chrono::steady_clock::now() - start > std::chrono::duration<double>(timeout)) {
      spdlog::error("job {} still {} after {} s", job, state, timeout);
      return kExitFailure;
    }
    // Polling backs off to half a second: quick for small jobs, quiet for long ones.
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::milliseconds(500));
  }
}

int ClientArgs::run_fetch(server::Client& c, const std::string& job, const std::string& out) const {
  if (Status s = c.download("/jobs/" + job + "/result", out); !s) {
    spdlog::error("fetch {}: {}", job, s.message());
    return kExitFailure;
  }
  return 0;
}

// Bad usage of `submit`, told before the daemon is even looked for; 0 when fine.
int ClientArgs::check_submit() {
  if (!output.empty() && !wait_flag) {
    spdlog::error("submit: -o needs --wait (or fetch the result later with `pare fetch ID -o OUT`)");
    return kExitUsage;
  }
  std::string error;
  submit_format = result_format(output, format, error);
  if (!error.empty()) {
    spdlog::error("{}", error);
    return kExitUsage;
  }
  return 0;
}

int ClientArgs::run() {
  ClientArgs& a = *this;
  if (a.submit->parsed())
    if (const int code = a.check_submit(); code != 0) return code;
  Result<server::DaemonAddress> address = a.daemon();
  if (!address) {
    spdlog::error("{}", address.status().message());
    return kExitFailure;
  }
  if (a.open->parsed()) return open_page(address->page_url);
  server::Client c(address.value());
  try {
    if (a.submit->parsed()) return a.run_submit(c);
    if (a.wait->parsed()) return a.run_wait(c, a.id, true);
    if (a.fetch->parsed()) return a.run_fetch(c, a.id, a.output);
    Result<server::HttpReply> r = a.status->parsed()   ? c.get("/jobs/" + a.id)
                                  : a.cancel->parsed() ? c.del("/jobs/" + a.id)
                                                       : c.get("/jobs");
    if (!r) {
      spdlog::error("{}", r.status().message());
      return kExitFailure;
    }
    if (r->status >= 300) {
      spdlog::error("HTTP {}: {}", r->status, error_of(r.value()));
      return kExitFailure;
    }
    const json j = json::parse(r->body);
    if (!a.jobs->parsed() || a.json_flag) {
      std::printf("%s\n", j.dump(2).c_str());
      return 0;
    }
    std::printf("%-16s  %-9s  %-8s  %6s  %-24s  %s\n", "ID", "STATE", "STAGE", "PCT", "SUBMITTED", "INPUT");
    for (const json& job : j.at("jobs"))
      std::printf("%-16s  %-9s  %-8s  %5.1f%%  %-24s  %s\n", job.at("id").get<std::string>().c_str(),
                  job.at("state").get<std::string>().c_str(),
                  job.at("stage").is_string() ? job.at("stage").get<std::string>().c_str() : "-",
                  job.at("progress").get<double>(), job.at("submitted").get<std::string>().c_str(),
                  job.at("input").get<std::string>().c_str());
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("unexpected reply from the daemon: {}", e.what());
    return kExitFailure;
  }
}

template class Command<ClientArgs>;

}  // namespace pare::cli
