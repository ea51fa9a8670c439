#pragma once

#include <memory>

#include "openmp/loop.h"
#include "pfslam/kernels.h"

namespace slamperf::pfslam {

std::unique_ptr<Kernels> makeOpenMPKernels(const OpenMPOptions& options);

}  // namespace slamperf::pfslam
