#include "input_file.h"

#include <fmt/format.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include "common/error.h"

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
// named before opening (FIFOs and devices only where `regularOnly`). A failing stat is left to
// the open, which reports its reason.
void checkKind(const std::string& path, bool regularOnly) {
  struct stat status {};
  if (::stat(path.c_str(), &status) != 0 || S_ISREG(status.st_mode)) return;
  if (S_ISDIR(status.st_mode)) throw Error(fmt::format("{}: is a directory", path));
  if (regularOnly) throw Error(fmt::format("{}: is not a regular file", path));
}

FilePtr openFile(const std::string& path, bool regularOnly) {
  checkKind(path, regularOnly);
  errno = 0;
  FilePtr file(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!file) throwCannotOpen(path, errno);
  return file;
}

}  // namespace

std::ifstream openInputStream(const std::string& path, std::ios::openmode mode) {
  checkKind(path, true);
  errno = 0;
  std::ifstream in(path, mode | std::ios::in);  // libstdc++ opens with fopen, which sets errno
  if (!in) throwCannotOpen(path, errno);
  return in;
}

FilePtr openInputFile(const std::string& path) { return openFile(path, true); }

std::string readInputFile(const std::string& path) {
  FilePtr file = openFile(path, false);
  std::string text;
  char chunk[1 << 16];
  size_t n;
  while ((n = std::fread(chunk, 1, sizeof chunk, file.get())) > 0) text.append(chunk, n);
  if (std::ferror(file.get())) throw Error(fmt::format("{}: cannot read: {}", path, std::strerror(errno)));
  return text;
}

bool inputExists(const std::string& path) {
  struct stat status {};
  if (::stat(path.c_str(), &status) == 0) return true;
  if (errno == ENOENT) return false;
  throw Error(fmt::format("{}: cannot look for it: {}", path, std::strerror(errno)));
}

}  // namespace slamperf
