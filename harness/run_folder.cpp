#include "run_folder.h"

#include <fcntl.h>
#include <unistd.h>

#include <filesystem>

#include <fmt/format.h>

#include "common/error.h"
#include "files.h"

namespace slamperf {
namespace fs = std::filesystem;
namespace {

// What a run writes; any of them present means the folder holds a run.
constexpr const char* kRunFiles[] = {"summary.json", "frames.csv", "trajectory.txt", "groundtruth.txt", "renders"};

// Creating (and removing) a file is the only reliable test: permissions, read-only mounts, ACLs and
// a root user's privileges all decide it.
void checkWritable(const std::string& dir) {
  const std::string probe = (fs::path(dir) / fmt::format(".slamperf-write-test-{}", ::getpid())).string();
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(fmt::format("{}: cannot write in the run folder: {}", dir, systemReason()));
  ::close(fd);
  ::unlink(probe.c_str());
}

}  // namespace

RunFolder::RunFolder(std::string dir, bool replacePrevious) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the run folder: {}", dir_, ec.message()));
  if (!fs::is_directory(dir_, ec)) throw Error(fmt::format("{}: is not a folder; --out names the run folder", dir_));
  checkWritable(dir_);
  for (const char* name : kRunFiles)
    if (fs::exists(fs::symlink_status(path(name), ec))) holdsPreviousRun_ = true;
  if (holdsPreviousRun_ && !replacePrevious)
    throw Error(fmt::format("{} holds a previous run; use --force to replace it, or another --out", dir_));
}

std::string RunFolder::path(const std::string& name) const { return (fs::path(dir_) / name).string(); }

void RunFolder::removePreviousRun() {
  for (const char* name : kRunFiles) {
    std::error_code ec;
    fs::remove_all(path(name), ec);
    if (ec) throw Error(fmt::format("{}: cannot remove the previous run's file: {}", path(name), ec.message()));
  }
  holdsPreviousRun_ = false;
}

}  // namespace slamperf
