// The serial C++ backend and the sets it runs.
#include "cpp/dnaslam.h"
#include "cpp/kfusion.h"
#include "cpp/pfslam.h"
#include "registry.h"

namespace slamperf {

void registerCppBackend(BackendRegistry& registry) {
  registry.add(BackendEntry{"cpp", [] { return BackendStatus{"cpp", true, "serial C++"}; }, {}, {}});
  registry.add(KernelsEntry{"kfusion", "cpp", {}, [](const ParamSet&) { return kfusion::makeCppKernels(); }});
  registry.add(KernelsEntry{"dnaslam", "cpp", {}, [](const ParamSet&) { return dnaslam::makeCppKernels(); }});
  registry.add(KernelsEntry{"pfslam", "cpp", {}, [](const ParamSet&) { return pfslam::makeCppKernels(); }});
}

}  // namespace slamperf
