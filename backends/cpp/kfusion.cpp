// The serial C++ backend: the reference every other backend is tested against.
#include "cpp/kfusion.h"

#include "cpp/kfusion_host.h"
#include "cpp/serial_loop.h"

namespace slamperf::kfusion {

std::unique_ptr<Kernels> makeCppKernels() {
  return std::make_unique<HostKernels<SerialLoop>>(
      std::make_unique<HostDevice>("cpp", "serial C++, one thread"), SerialLoop{});
}

}  // namespace slamperf::kfusion
