#include "input_file.h"

#include <fmt/format.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include "common/device.h"

namespace slamperf {
namespace {

// `error` is errno as the failed open or stat left it.
[[noreturn]] void throwCannotOpen(const std::string& path, int error) {
  // A missing file is the most common mistake; say it plainly.
  if (error == ENOENT) throw Error(fmt::format("{}: does not exist", path));
  throw Error(
      fmt::format("{}: cannot open for reading: {}", path, error ? std::strerror(error) : "unknown reason"));
}

// A directory opens but cannot be read, and opening a FIFO would wait for a writer: both are
// named before opening. (A failing stat is left to the open, which reports its reason.)
void requireRegularFile(const std::string& path) {
  struct stat status {};
  if (::stat(path.c_str(), &status) != 0 || S_ISREG(status.st_mode)) return;
  throw Error(
      fmt::format("{}: {}", path, S_ISDIR(status.st_mode) ? "is a directory" : "is not a regular file"));
}

}  // namespace

std::ifstream openInputStream(const std::string& path, std::ios::openmode mode) {
  requireRegularFile(path);
  errno = 0;
  std::ifstream in(path, mode | std::ios::in);  // libstdc++ opens with fopen, which sets errno
  if (!in) throwCannotOpen(path, errno);
  return in;
}

FilePtr openInputFile(const std::string& path) {
  requireRegularFile(path);
  errno = 0;
  FilePtr file(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!file) throwCannotOpen(path, errno);
  return file;
}

bool inputExists(const std::string& path) {
  struct stat status {};
  if (::stat(path.c_str(), &status) == 0) return true;
  if (errno == ENOENT) return false;
  throw Error(fmt::format("{}: cannot look for it: {}", path, std::strerror(errno)));
}

}  // namespace slamperf
