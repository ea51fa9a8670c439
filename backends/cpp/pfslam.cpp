// The serial C++ backend of the particle filter: the reference every other backend is tested against.
#include "cpp/pfslam.h"

#include "cpp/pfslam_host.h"
#include "cpp/serial_loop.h"

namespace slamperf::pfslam {

std::unique_ptr<Kernels> makeCppKernels() {
  return std::make_unique<HostKernels<SerialLoop>>(
      std::make_unique<HostDevice>("cpp", "serial C++, one thread"), SerialLoop{});
}

}  // namespace slamperf::pfslam
