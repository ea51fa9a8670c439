#pragma once

#include <memory>

#include "dnaslam/kernels.h"
#include "openmp/loop.h"

namespace slamperf::dnaslam {

std::unique_ptr<Kernels> makeOpenMPKernels(const OpenMPOptions& options);

}  // namespace slamperf::dnaslam
