// Writing whole files with errors a user can act on: every failure is a slamperf::Error naming
// the file and the system's reason ("No space left on device"), taken from the call that failed.
// (Reading is input_file.h's.)
#pragma once

#include <string>

namespace slamperf {

// Writes text to `path` atomically: to `path.tmp`, then renamed over `path`, so a reader never sees
// half a file and a failed write leaves the previous file as it was. On failure the temporary file
// is removed.
void writeFileAtomic(const std::string& path, const std::string& text);

// The system's reason for the last failed call (strerror(errno)).
std::string systemReason();

}  // namespace slamperf
