#include "registry.h"

#include <fmt/format.h>

#include "cpp/kfusion.h"
#ifdef SLAMPERF_HAVE_CUDA
#include "cuda/kfusion.h"
#endif
#ifdef SLAMPERF_HAVE_OPENCL
#include "opencl/kfusion.h"
#endif
#ifdef SLAMPERF_HAVE_OPENMP
#include <omp.h>

#include "openmp/kfusion.h"
#endif

namespace slamperf {

std::vector<BackendStatus> listBackends() {
  std::vector<BackendStatus> list;
#ifdef SLAMPERF_HAVE_CUDA
  list.push_back(cuda::status());
  list.back().gpu = list.back().available;
#else
  list.push_back({"cuda", false, "not compiled in: configure with nvcc on PATH (SLAMPERF_WITH_CUDA)"});
#endif
#ifdef SLAMPERF_HAVE_OPENCL
  list.push_back(opencl::status());
#else
  list.push_back({"opencl", false,
                  "not compiled in: configured without OpenCL (no headers/loader, or SLAMPERF_WITH_OPENCL=OFF)"});
#endif
#ifdef SLAMPERF_HAVE_OPENMP
  list.push_back({"openmp", true, fmt::format("{} threads", omp_get_max_threads())});
#else
  list.push_back({"openmp", false, "not compiled in: the compiler's OpenMP was not found at configure time"});
#endif
  list.push_back({"cpp", true, "serial C++"});
  return list;
}

std::string bestBackend() {
  const std::vector<BackendStatus> backends = listBackends();
  for (const auto& b : backends)
    if (b.available && b.gpu) return b.name;
  for (const char* cpu : {"openmp", "cpp"})
    for (const auto& b : backends)
      if (b.available && b.name == cpu) return b.name;
  return "cpp";
}

std::vector<std::string> deviceDescriptions() {
#ifdef SLAMPERF_HAVE_OPENCL
  return opencl::describeDevices();
#else
  return {};
#endif
}

std::vector<ParamSpec> backendParamSpecs() {
  return {
      {"device", ParamType::text, "", 0, 0,
       "GPU backends: the device, by index or a substring of its name (empty: the first GPU, else the first)"},
      {"cuda.fmad", ParamType::boolean, "false", 0, 0,
       "CUDA: let nvcc fuse multiply-adds (faster, no longer bit-identical to cpp)"},
      {"cuda.icp", ParamType::choice, "persistent", 0, 0,
       "CUDA: where the ICP runs: host (solve on the host each iteration), device (solve on the GPU), "
       "graph (device, replayed as a CUDA graph), fused, fused_graph (track+reduce+solve in one kernel), "
       "persistent (the frame's whole ICP in one kernel)",
       {"host", "device", "graph", "fused", "fused_graph", "persistent"}},
      {"cuda.integrate", ParamType::choice, "culled", 0, 0,
       "CUDA: which voxels integrate visits: culled (each voxel row's part inside the camera frustum, no "
       "deeper than the deepest depth sample + mu) or sweep (every voxel of the volume read, as SLAMBench "
       "visits every voxel; to compare with the copy bandwidth); the same volume either way",
       {"culled", "sweep"}},
      // Dynamic, 4 rows a chunk: the image's rows cost unevenly (more surface in one half), and on
      // a VM a thread can be slowed for a while; dynamic,4 beat static,4 in 5 of 5 back-to-back
      // pairs on fr1_rpy, as static,4 had beaten plain static (docs/PERFORMANCE.md).
      {"openmp.schedule", ParamType::choice, "dynamic", 0, 0, "OpenMP loop schedule", {"static", "dynamic", "guided"}},
      {"openmp.chunk", ParamType::integer, "4", 0, 1 << 20,
       "OpenMP schedule chunk size in rows (0: the schedule's default)"},
      {"openmp.threads", ParamType::integer, "0", 0, 4096, "OpenMP threads (0: OMP_NUM_THREADS or all cores)"},
  };
}

std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const std::string& backend, const ParamSet& params) {
  (void)params;  // unused when only the cpp backend is built
  std::vector<std::string> names;
  for (const auto& b : listBackends()) {
    names.push_back(b.name);
    if (b.name != backend) continue;
    if (!b.available) throw Error(fmt::format("backend '{}' is unavailable: {}", backend, b.detail));
    if (backend == "cpp") return kfusion::makeCppKernels();
#ifdef SLAMPERF_HAVE_CUDA
    if (backend == "cuda") return cuda::makeKFusionKernels(params);
#endif
#ifdef SLAMPERF_HAVE_OPENCL
    if (backend == "opencl") return opencl::makeKFusionKernels(params);
#endif
#ifdef SLAMPERF_HAVE_OPENMP
    if (backend == "openmp")
      return kfusion::makeOpenMPKernels(
          {params.choice("openmp.schedule"), params.integer("openmp.chunk"), params.integer("openmp.threads")});
#endif
  }
  throw Error(fmt::format("unknown backend '{}' (known: {})", backend, fmt::join(names, ", ")));
}

}  // namespace slamperf
