// The serial C++ backend of DNA-SLAM: the reference every other backend is tested against.
#include "cpp/dnaslam.h"

#include "cpp/dnaslam_host.h"
#include "cpp/serial_loop.h"

namespace slamperf::dnaslam {

std::unique_ptr<Kernels> makeCppKernels() {
  return std::make_unique<HostKernels<SerialLoop>>(
      std::make_unique<HostDevice>("cpp", "serial C++, one thread"), SerialLoop{});
}

}  // namespace slamperf::dnaslam
