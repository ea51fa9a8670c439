#pragma once

#include <memory>

#include "dnaslam/kernels.h"

namespace slamperf::dnaslam {

std::unique_ptr<Kernels> makeCppKernels();

}  // namespace slamperf::dnaslam
