// The OpenMP backend of the particle filter: the CPU loops of cpp/pfslam_host.h with their blocks
// of particles, and the map update's beams and rows, spread over threads.
#include "openmp/pfslam.h"

#include "cpp/pfslam_host.h"

namespace slamperf::pfslam {

std::unique_ptr<Kernels> makeOpenMPKernels(const OpenMPOptions& options) {
  const OpenMPLoop loop = makeOpenMPLoop(options);
  return std::make_unique<HostKernels<OpenMPLoop>>(std::make_unique<HostDevice>("openmp", describe(loop, options)),
                                                   loop);
}

}  // namespace slamperf::pfslam
