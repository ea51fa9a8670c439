// The OpenMP backend of DNA-SLAM: the CPU loops of cpp/dnaslam_host.h with their rows spread over
// threads.
#include "openmp/dnaslam.h"

#include "cpp/dnaslam_host.h"

namespace slamperf::dnaslam {

std::unique_ptr<Kernels> makeOpenMPKernels(const OpenMPOptions& options) {
  const OpenMPLoop loop = makeOpenMPLoop(options);
  return std::make_unique<HostKernels<OpenMPLoop>>(std::make_unique<HostDevice>("openmp", describe(loop, options)),
                                                   loop);
}

}  // namespace slamperf::dnaslam
