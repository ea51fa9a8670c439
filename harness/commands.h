// `slamperf list` and `slamperf eval`. (`run` is in run.h, `report` in report.h.)
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace slamperf {

// Kernel sets and their kernels, backends and why one is unavailable, datasets (built-in scenes,
// schemes, sequences found under the data folder) and every parameter with default, type and range.
void listEverything(std::ostream& out);

// The folder `list` searches for sequences: $SLAMPERF_DATA, else ../shared/data when it exists.
std::string dataFolder();
// Specs of the sequences found under `folder`: tum:<dir> for each folder holding depth.txt or
// associations.txt, raw:<file> for each .raw file (searched three levels deep).
std::vector<std::string> findSequences(const std::string& folder);

// ATE and RPE of an estimated TUM trajectory against ground truth, as TUM's tools print them; RPE
// is reported unavailable (with the reason) when no pose pair is `delta` apart. Throws Error for a
// bad option value, an unreadable file or one without poses, or too few matching poses for ATE.
void evaluateTrajectories(std::ostream& out, const std::string& groundTruth, const std::string& estimate,
                          double maxTimeDiff, double delta);

}  // namespace slamperf
