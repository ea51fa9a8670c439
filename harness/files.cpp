#include "files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "common/error.h"

namespace slamperf {

std::string systemReason() { return std::strerror(errno); }

namespace {

// Closes on scope exit; close() is called explicitly where its error matters (after writing).
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  int get() const { return fd_; }
  bool close() {
    const int fd = fd_;
    fd_ = -1;
    return ::close(fd) == 0;
  }

 private:
  int fd_;
};

bool writeAll(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += size_t(n);
  }
  return true;
}

}  // namespace

void writeFileAtomic(const std::string& path, const std::string& text) {
  const std::string temporary = path + ".tmp";
  FileDescriptor fd(::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
  if (fd.get() < 0) throw Error(fmt::format("{}: cannot create {}: {}", path, temporary, systemReason()));
  // The reason is taken before unlink() can change errno.
  auto fail = [&](const char* doing) {
    const std::string reason = systemReason();
    ::unlink(temporary.c_str());
    return Error(fmt::format("{}: {}: {}", path, doing, reason));
  };
  if (!writeAll(fd.get(), text)) throw fail("cannot write");
  if (!fd.close()) throw fail("cannot write");  // NFS and full disks may report only here
  if (::rename(temporary.c_str(), path.c_str()) != 0) throw fail("cannot replace");
}

}  // namespace slamperf
