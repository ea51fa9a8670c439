// Where the real sequences for tests and benchmarks are: $SLAMPERF_DATA, else the shared data
// folder beside the source tree (../shared/data, see its README.md). They live outside the
// repository, so whoever reads them skips, saying so, when they are absent.
#pragma once

#include <cstdlib>
#include <string>

namespace slamperf::testkit {

inline std::string dataFolder() {
  if (const char* env = std::getenv("SLAMPERF_DATA"); env && *env) return env;
  return std::string(SLAMPERF_SOURCE_DIR) + "/../shared/data";
}

}  // namespace slamperf::testkit
