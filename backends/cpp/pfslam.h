#pragma once

#include <memory>

#include "pfslam/kernels.h"

namespace slamperf::pfslam {

std::unique_ptr<Kernels> makeCppKernels();

}  // namespace slamperf::pfslam
