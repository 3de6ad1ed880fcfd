// The job options' one table (pare/pipeline/options.h) against everything
// that lists or checks options: `pare decimate --help`, the daemon's
// validator, `pare submit`, GET /options and docs/api.md. Any of them drifting
// from the table fails here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "pare/pipeline/options.h"
#include "pare/server/job_options.h"

using namespace pare;

namespace {

std::string command_output(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  ::pclose(p);
  return out;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

bool name_char(char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-'; }

// Every "--long-option" a help text names (after a start of line, a space or
// a comma, as CLI11 lists them).
// note: scanned by hand; GCC 12's <regex> warns (maybe-uninitialized) under
// the sanitizer build, which PARE_STRICT turns into an error.
std::set<std::string> long_options(const std::string& help) {
  std::set<std::string> names;
  for (std::size_t at = help.find("--"); at != std::string::npos; at = help.find("--", at + 2)) {
    if (at > 0 && help[at - 1] != ' ' && help[at - 1] != ',' && help[at - 1] != '\n') continue;
    std::size_t end = at + 2;
    while (end < help.size() && name_char(help[end])) ++end;
    if (end > at + 2 && help[at + 2] >= 'a' && help[at + 2] <= 'z') names.insert(help.substr(at + 2, end - at - 2));
  }
  return names;
}

// The `backquoted` names in `text`.
std::set<std::string> quoted_names(const std::string& text) {
  std::set<std::string> names;
  for (std::size_t at = text.find('`'); at != std::string::npos;) {
    const std::size_t end = text.find('`', at + 1);
    if (end == std::string::npos) break;
    const std::string n = text.substr(at + 1, end - at - 1);
    if (!n.empty() && n[0] >= 'a' && n[0] <= 'z' && std::all_of(n.begin(), n.end(), name_char)) names.insert(n);
    at = text.find('`', end + 1);
  }
  return names;
}

// A value just outside the option's range, or "" when none is.
std::string out_of_range(const pipeline::OptionInfo& o) {
  if (o.type != pipeline::OptionType::Number && o.type != pipeline::OptionType::Integer) return "";
  if (std::isinf(o.min)) return "";
  const double below = o.above_min ? o.min : o.min - 1;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", below);
  return buf;
}

// A value inside the option's range.
std::string in_range(const pipeline::OptionInfo& o) {
  switch (o.type) {
    case pipeline::OptionType::Flag: return "true";
    case pipeline::OptionType::Size: return "1G";
    case pipeline::OptionType::Text: return "/tmp";
    case pipeline::OptionType::Isovalue: return "25";
    case pipeline::OptionType::Number:
    case pipeline::OptionType::Integer: break;
  }
  if (std::isinf(o.min)) return "1";
  return std::to_string(std::llround(o.above_min ? o.min + 1 : o.min));
}

}  // namespace

TEST(OptionTable, CliDaemonAndDocsFollowTheTable) {
  const std::set<std::string> own = {"help", "output", "mpi", "report", "quiet"};
  std::set<std::string> table, daemon;
  for (const pipeline::OptionInfo& o : pipeline::job_options()) {
    EXPECT_TRUE(table.insert(std::string(o.name)).second) << o.name << " is in the table twice";
    if (o.daemon) daemon.insert(std::string(o.name));
    EXPECT_FALSE(o.help.empty()) << o.name;
    EXPECT_FALSE(o.default_text.empty()) << o.name;
    EXPECT_EQ(pipeline::find_option(o.name), &o);
  }

  // The CLI: `pare decimate --help` lists every option of the table with the
  // table's help, and no option the table does not have but its own.
  const std::string help = command_output(std::string(PARE_BINARY) + " decimate --help 2>&1");
  ASSERT_NE(help.find("Usage"), std::string::npos) << help;
  for (const pipeline::OptionInfo& o : pipeline::job_options()) {
    EXPECT_NE(help.find("--" + std::string(o.name)), std::string::npos) << o.name << " is not in --help";
    EXPECT_NE(help.find(std::string(o.help)), std::string::npos) << o.name << "'s help is not the table's";
  }
  for (const std::string& n : long_options(help.substr(0, help.find("Quality levels"))))
    EXPECT_TRUE(table.count(n) || own.count(n)) << "--" << n << " is an option of pare decimate but not in the table";

  // The daemon: exactly the table's daemon options are accepted, each checked
  // against the table's range; the others are refused by name.
  for (const pipeline::OptionInfo& o : pipeline::job_options()) {
    const std::string name(o.name);
    server::OptionList ok = {{name, in_range(o)}};
    Result<pipeline::DecimateJob> r = server::job_from_options(ok);
    EXPECT_EQ(bool(r), o.daemon) << name << ": " << (r ? "accepted" : r.status().message());
    if (!r && o.daemon) continue;
    if (const std::string bad = out_of_range(o); o.daemon && !bad.empty()) {
      Result<pipeline::DecimateJob> refused = server::job_from_options({{name, bad}});
      EXPECT_FALSE(refused) << name << " = " << bad << " is outside the table's range";
      if (!refused) {
        EXPECT_NE(refused.status().message().find(name), std::string::npos);
      }
      EXPECT_NE(pipeline::check_option(o, bad), "") << name;
    }
  }

  // `pare submit` offers exactly the daemon's options.
  const std::string submit = command_output(std::string(PARE_BINARY) + " submit --help 2>&1");
  for (const std::string& n : table)
    EXPECT_EQ(submit.find("--" + n + " ") != std::string::npos || submit.find("--" + n + "\n") != std::string::npos,
              daemon.count(n) == 1)
        << "--" << n << " in pare submit";

  // GET /options serves the table.
  const std::string json = pipeline::options_to_json();
  for (const std::string& n : table) EXPECT_NE(json.find("\"name\": \"" + n + "\""), std::string::npos) << n;

  // docs/api.md lists the daemon's options, and only those.
  const std::string api = slurp(std::string(PARE_TEST_DATA_DIR) + "/../../docs/api.md");
  const std::size_t begin = api.find("- `options`:"), end = api.find("Units, ranges and meanings", begin);
  ASSERT_NE(begin, std::string::npos) << "docs/api.md: the options list moved";
  ASSERT_NE(end, std::string::npos);
  const std::string list = api.substr(begin, end - begin);
  std::set<std::string> documented = quoted_names(list);
  documented.erase("options");
  EXPECT_EQ(documented, daemon) << "docs/api.md's list of job options is not the table's daemon options";
}
