// How the OpenMP backend runs a loop's outer iterations: spread over threads with the run's
// schedule. Every set's CPU kernels take a Loop (SerialLoop for cpp), so cpp and openmp share code.
#pragma once

#include <omp.h>

#include <string>

namespace slamperf {

// The openmp.* backend parameters.
struct OpenMPOptions {
  std::string schedule = "static";  // static | dynamic | guided
  int chunk = 0;                    // 0: the schedule's default
  int threads = 0;                  // 0: all (OMP_NUM_THREADS or the cores)
};

struct OpenMPLoop {
  omp_sched_t schedule;
  int chunk;
  int threads;
  template <class F>
  void forEach(int n, F&& f) const {
    // schedule(runtime) takes the schedule set below, so it is a run-time parameter.
    omp_set_schedule(schedule, chunk);
#pragma omp parallel for schedule(runtime) num_threads(threads)
    for (int i = 0; i < n; ++i) f(i);
  }
};

// The loop for `options`; throws Error for an unknown schedule.
OpenMPLoop makeOpenMPLoop(const OpenMPOptions& options);
// "OpenMP 2 threads, schedule dynamic,4": the device description of a loop.
std::string describe(const OpenMPLoop& loop, const OpenMPOptions& options);

}  // namespace slamperf
