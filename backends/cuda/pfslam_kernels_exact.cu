// The particle filter's kernels without FMA contraction (cuda.cmake compiles this file with
// -fmad=false): every multiply and add rounds as written, as the CPU backends compute, so that
// motion and weight give cpp's bits. The only variant: a fused one would move particles by an ulp
// here and there, and a particle an ulp away scores another cell sooner or later (math.h).
#define SLAMPERF_CUDA_VARIANT exact
#define SLAMPERF_CUDA_VARIANT_NAME "exact (-fmad=false)"
#include "cuda/pfslam_kernels.cuh"

namespace slamperf::cuda {
const PfKernelTable& exactPfSlamKernels() { return exact::pfslamTable(); }
}  // namespace slamperf::cuda
