// The CUDA backend's particle-filter kernels (pfslam), as the registry sees them. No CUDA types
// here, so any C++ file can include it.
#pragma once

#include <memory>
#include <string>

#include "common/params.h"
#include "pfslam/kernels.h"

namespace slamperf::cuda {

// How the weight kernel reads the backend's copy of the score map: the `cuda.map_read` parameter
// (the CUDA particle-filter paper reads it through a texture). Either gives the same scores, bit
// for bit: the texture samples a cell's value exactly (point filtering at the cell's centre).
enum class PfMapRead {
  texture,  // a texture object over a cudaArray copy (tex2D at the cell's centre; the texture cache)
  global,   // plain loads from a linear copy (W x H floats, row-major; L1 and L2)
};
inline constexpr const char* kPfMapReadNames[] = {"texture", "global"};

struct PfSlamOptions {
  std::string device;  // as the `device` parameter: empty, an index, or part of a name
  PfMapRead mapRead = PfMapRead::texture;
  // regionUpload copies from the host map page-locked (cudaHostRegister, once) or, false, from
  // pageable memory, through the driver's staging (the benchmarks compare the two).
  bool pinHostMap = true;
};

// Throws slamperf::Error when there is no device or none matches `device` (listing the devices).
std::unique_ptr<pfslam::Kernels> makePfSlamKernels(const PfSlamOptions& options);
// From run parameters: `device`, and `cuda.map_read` when declared. The kernels are built exact
// only (motion and weight must give cpp's bits), so `cuda.fmad` = true is an Error here.
std::unique_ptr<pfslam::Kernels> makePfSlamKernels(const ParamSet& params);

}  // namespace slamperf::cuda
