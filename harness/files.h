// Reading and writing whole files with errors a user can act on: every failure is a
// slamperf::Error naming the file and the system's reason ("Permission denied", "No space left on
// device"), taken from the call that failed.
#pragma once

#include <string>

namespace slamperf {

// The file's contents. `what` names it in errors ("config file" -> "a.yaml: is a directory, not a
// config file"; "a.yaml: cannot open the config file: No such file or directory").
std::string readFile(const std::string& path, const std::string& what);

// Writes text to `path` atomically: to `path.tmp`, then renamed over `path`, so a reader never sees
// half a file and a failed write leaves the previous file as it was. On failure the temporary file
// is removed.
void writeFileAtomic(const std::string& path, const std::string& text);

// The system's reason for the last failed call (strerror(errno)).
std::string systemReason();

}  // namespace slamperf
