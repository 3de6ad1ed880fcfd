// What a job may read, checked when it is submitted rather than when a
// worker first opens it: a regular file (or a DICOM folder) on a real file
// system, under a directory jobs may read, whose first bytes are a format
// pare reads and agree with its extension. Each refusal carries the HTTP
// status it is answered with and a message naming the path.
#pragma once

#include <string>
#include <vector>

#include "pare/core/status.h"

namespace pare::server::detail {

struct InputRefusal {
  int http_status = 400;  // 400 not a file pare may open, 403 outside --allow, 415 not a format pare reads
  std::string message;
};

// The --allow directories as their realpaths; an error names one that is not a directory.
Result<std::vector<std::string>> resolve_allowed_dirs(const std::vector<std::string>& dirs);

// For the start line: "/a, /b" or that any directory the user can read is allowed.
std::string describe_allowed_dirs(const std::vector<std::string>& allowed);

// The input's realpath when a job may read it; `allowed` empty = any directory.
bool check_job_input(const std::string& path, const std::vector<std::string>& allowed, std::string* resolved,
                     InputRefusal* refusal);

// An uploaded file's content, by the same format rule; `extension` is the
// name it was stored under ("" = none, the readers then sniff).
bool check_uploaded_input(const std::string& path, const std::string& extension, InputRefusal* refusal);

}  // namespace pare::server::detail
