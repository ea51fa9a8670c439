// The folder a run writes (frames.csv, trajectory.txt, groundtruth.txt, summary.json, renders/).
// It is claimed before anything is computed, so that an unwritable --out fails at once, and a
// previous run in it is never lost by accident: re-using a folder needs --force, and even then the
// old files go only once the new run has results to write.
#pragma once

#include <string>

namespace slamperf {

class RunFolder {
 public:
  // Creates `dir` if needed and checks that files can be created in it. A folder holding a previous
  // run is an Error unless `replacePrevious` (--force). Throws Error with the system's reason.
  RunFolder(std::string dir, bool replacePrevious);

  const std::string& dir() const { return dir_; }
  std::string path(const std::string& name) const;
  // True until removePreviousRun(): writing now would mix two runs or destroy the old one.
  bool holdsPreviousRun() const { return holdsPreviousRun_; }
  // Removes the previous run's files, once the new run is set up and has results to write.
  void removePreviousRun();

 private:
  std::string dir_;
  bool holdsPreviousRun_ = false;
};

}  // namespace slamperf
