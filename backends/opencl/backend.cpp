// The OpenCL backend and the sets it runs. Its parameters are registered in every build; the
// factories and devices exist where OpenCL is compiled in.
#include "registry.h"

#ifdef SLAMPERF_HAVE_OPENCL
#include "opencl/dnaslam.h"
#include "opencl/kfusion.h"
#include "opencl/pfslam.h"
#endif

namespace slamperf {

void registerOpenclBackend(BackendRegistry& registry) {
  BackendEntry backend{"opencl", {}, {gpuDeviceParam()}, {}};
  KernelsEntry kfusion{"kfusion", "opencl", {}, {}};
  KernelsEntry dnaslam{"dnaslam", "opencl", {}, {}};
  KernelsEntry pfslam{"pfslam", "opencl", {}, {}};
#ifdef SLAMPERF_HAVE_OPENCL
  backend.status = opencl::status;
  backend.devices = opencl::describeDevices;
  kfusion.make = [](const ParamSet& params) { return opencl::makeKFusionKernels(params); };
  dnaslam.make = [](const ParamSet& params) { return opencl::makeDnaSlamKernels(params); };
  pfslam.make = [](const ParamSet& params) { return opencl::makePfSlamKernels(params); };
#else
  backend.status = [] {
    return BackendStatus{"opencl", false,
                         "not compiled in: configured without OpenCL (no headers/loader, or SLAMPERF_WITH_OPENCL=OFF)"};
  };
#endif
  registry.add(std::move(backend));
  registry.add(std::move(kfusion));
  registry.add(std::move(dnaslam));
  registry.add(std::move(pfslam));
}

}  // namespace slamperf
