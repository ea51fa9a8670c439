// Opening and reading the files a run reads (datasets, configs, summaries, trajectories). A failure
// is an Error naming the file and the system's reason ("Permission denied", "Input/output error"),
// never a guess: a file we may not read must not be reported as missing.
#pragma once

#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

namespace slamperf {

using FilePtr = std::unique_ptr<FILE, int (*)(FILE*)>;

// Messages: "<path>: does not exist", "<path>: is a directory", "<path>: is not a regular file"
// (a FIFO, a device), "<path>: cannot open for reading: <strerror>".
std::ifstream openInputStream(const std::string& path, std::ios::openmode mode = std::ios::in);
FilePtr openInputFile(const std::string& path);  // binary, for C libraries (libpng)
// The whole file, bytes as they are; a FIFO or device is read to its end too (/dev/null, a
// shell's <(...)). A failed read is "<path>: cannot read: <strerror>".
std::string readInputFile(const std::string& path);

// Whether `path` exists. Absence is false; any other failure to look (a folder we may not search)
// is an Error with the system's reason, so that it is not mistaken for absence.
bool inputExists(const std::string& path);

}  // namespace slamperf
