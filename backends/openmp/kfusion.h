#pragma once

#include <memory>

#include "kfusion/kernels.h"
#include "openmp/loop.h"

namespace slamperf::kfusion {

std::unique_ptr<Kernels> makeOpenMPKernels(const OpenMPOptions& options);

}  // namespace slamperf::kfusion
