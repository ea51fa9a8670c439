// The OpenMP backend: the CPU loops of cpp/kfusion_host.h with their outer loop spread over threads.
#include "openmp/kfusion.h"

#include "cpp/kfusion_host.h"

namespace slamperf::kfusion {

std::unique_ptr<Kernels> makeOpenMPKernels(const OpenMPOptions& options) {
  const OpenMPLoop loop = makeOpenMPLoop(options);
  return std::make_unique<HostKernels<OpenMPLoop>>(std::make_unique<HostDevice>("openmp", describe(loop, options)),
                                                   loop);
}

}  // namespace slamperf::kfusion
