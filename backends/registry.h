// The backends known to this build, chosen by name at run time. Asking for one that is not
// compiled in, or has no device, is an error that says why and how to get it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "backend_status.h"
#include "common/params.h"
#include "kfusion/kernels.h"

namespace slamperf {

// Every backend slamperf knows, best first, with its status in this build on this machine.
std::vector<BackendStatus> listBackends();
// The default backend: the first available GPU backend of listBackends(), else the best CPU one
// (openmp, then cpp; OpenCL on a CPU device such as PoCL comes after them).
std::string bestBackend();
// Every device the backends can see (OpenCL platforms and devices with their compute units and
// memory), one line each, for `slamperf list`.
std::vector<std::string> deviceDescriptions();
// Parameters of the backends themselves (e.g. openmp.schedule).
std::vector<ParamSpec> backendParamSpecs();

std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const std::string& backend, const ParamSet& params);

}  // namespace slamperf
