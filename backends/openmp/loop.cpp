#include "openmp/loop.h"

#include <fmt/format.h>

#include "common/error.h"

namespace slamperf {
namespace {

omp_sched_t parseSchedule(const std::string& name) {
  if (name == "static") return omp_sched_static;
  if (name == "dynamic") return omp_sched_dynamic;
  if (name == "guided") return omp_sched_guided;
  throw Error(fmt::format("parameter 'openmp.schedule' = '{}': expected static, dynamic or guided", name));
}

}  // namespace

OpenMPLoop makeOpenMPLoop(const OpenMPOptions& options) {
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  return {parseSchedule(options.schedule), options.chunk, threads};
}

std::string describe(const OpenMPLoop& loop, const OpenMPOptions& options) {
  return fmt::format("OpenMP {} threads, schedule {}{}", loop.threads, options.schedule,
                     options.chunk > 0 ? fmt::format(",{}", options.chunk) : std::string());
}

}  // namespace slamperf
