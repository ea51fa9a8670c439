// The DNA-SLAM kernels without FMA contraction (cuda.cmake compiles this file with -fmad=false):
// every multiply and add rounds as written, as the CPU backends compute. The backend's default.
#define SLAMPERF_CUDA_VARIANT exact
#define SLAMPERF_CUDA_VARIANT_NAME "exact (-fmad=false)"
#include "cuda/dnaslam_kernels.cuh"

namespace slamperf::cuda {
const DnaKernelTable& exactDnaSlamKernels() { return exact::dnaslamTable(); }
}  // namespace slamperf::cuda
