// The DNA-SLAM kernels with nvcc's default FMA contraction: faster, but no longer bit-identical to
// the CPU backends wherever the compilers fuse differently.
#define SLAMPERF_CUDA_VARIANT fused
#define SLAMPERF_CUDA_VARIANT_NAME "fused (FMA contraction)"
#include "cuda/dnaslam_kernels.cuh"

namespace slamperf::cuda {
const DnaKernelTable& fusedDnaSlamKernels() { return fused::dnaslamTable(); }
}  // namespace slamperf::cuda
