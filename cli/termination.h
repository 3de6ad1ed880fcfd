// What a terminating signal does to a pare process: SIGTERM, SIGINT and
// SIGHUP remove the job's registered temporaries (pare/core/temp_files.h),
// say so on stderr, and re-raise the signal with its default action, so the
// exit status still tells the parent what happened.
#pragma once

namespace pare::cli {

// Call once, early in main; not in processes that take these signals
// themselves (the daemon re-queues its running jobs on SIGTERM).
void remove_temporaries_on_termination();

}  // namespace pare::cli
