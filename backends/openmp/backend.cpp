// The OpenMP backend and the sets it runs. Its parameters are registered in every build, so that
// a config naming them parses where OpenMP is missing; the factories exist where it is compiled in.
#include "registry.h"

#ifdef SLAMPERF_HAVE_OPENMP
#include <omp.h>

#include <fmt/format.h>

#include "openmp/dnaslam.h"
#include "openmp/kfusion.h"
#include "openmp/pfslam.h"
#endif

namespace slamperf {

namespace {

[[maybe_unused]] OpenMPOptions openmpOptions(const ParamSet& params) {
  return {params.choice("openmp.schedule"), params.integer("openmp.chunk"), params.integer("openmp.threads")};
}

BackendStatus openmpStatus() {
#ifdef SLAMPERF_HAVE_OPENMP
  return {"openmp", true, fmt::format("{} threads", omp_get_max_threads())};
#else
  return {"openmp", false, "not compiled in: the compiler's OpenMP was not found at configure time"};
#endif
}

}  // namespace

void registerOpenmpBackend(BackendRegistry& registry) {
  // Dynamic, 4 rows a chunk: the image's rows cost unevenly (more surface in one half), and on
  // a VM a thread can be slowed for a while; dynamic,4 beat static,4 in 5 of 5 back-to-back
  // pairs on fr1_rpy, as static,4 had beaten plain static (docs/PERFORMANCE.md).
  registry.add(BackendEntry{
      "openmp",
      openmpStatus,
      {
          {"openmp.schedule", ParamType::choice, "dynamic", 0, 0, "OpenMP loop schedule",
           {"static", "dynamic", "guided"}},
          {"openmp.chunk", ParamType::integer, "4", 0, 1 << 20,
           "OpenMP schedule chunk size in rows (0: the schedule's default)"},
          {"openmp.threads", ParamType::integer, "0", 0, 4096, "OpenMP threads (0: OMP_NUM_THREADS or all cores)"},
      },
      {}});

  KernelsEntry kfusion{"kfusion", "openmp", {}, {}};
#ifdef SLAMPERF_HAVE_OPENMP
  kfusion.make = [](const ParamSet& params) { return kfusion::makeOpenMPKernels(openmpOptions(params)); };
#endif
  registry.add(std::move(kfusion));

  KernelsEntry dnaslam{"dnaslam", "openmp", {}, {}};
#ifdef SLAMPERF_HAVE_OPENMP
  dnaslam.make = [](const ParamSet& params) { return dnaslam::makeOpenMPKernels(openmpOptions(params)); };
#endif
  registry.add(std::move(dnaslam));

  KernelsEntry pfslam{"pfslam", "openmp", {}, {}};
#ifdef SLAMPERF_HAVE_OPENMP
  pfslam.make = [](const ParamSet& params) { return pfslam::makeOpenMPKernels(openmpOptions(params)); };
#endif
  registry.add(std::move(pfslam));
}

}  // namespace slamperf
