// The CUDA backend's DNA-SLAM kernels, as the registry sees them. No CUDA types here, so any C++
// file can include it.
#pragma once

#include <memory>
#include <string>

#include "common/params.h"
#include "dnaslam/kernels.h"

namespace slamperf::cuda {

// How scale() and normalEquations() sum their per-pixel terms (4 and DNA_NORMAL_TERMS values) over
// the image: the `cuda.reduction` parameter, the methods the DNA-SLAM acceleration paper's Table 1
// compares (plus grid). Every method adds the float terms in double; only where and in which order
// differs. The totals stay on the device until the one copy of them to the host that ends the call.
enum class DnaReduction {
  atomic,       // a thread per pixel, one atomicAdd per value into the totals: not deterministic
  shuffle,      // each thread sums a grid stride of pixels, the block folds them with warp shuffles
                // (cuda/reduce.cuh), then one atomicAdd per block per value: not deterministic
  grid,         // as shuffle, but the blocks' partials are combined in block order by the last block
                // to finish (reduce.cuh's ticket): deterministic
  thrust,       // thrust::transform_reduce over the pixels into a struct of the values: deterministic
                // on one device (CUB's tree); returns the totals to the host itself
  thrustByKey,  // the terms expanded to a (value x pixel) array, then thrust::reduce_by_key with the
                // value index as key: not deterministic (a decoupled look-back scan)
  cub,          // cub::BlockReduce of the struct of values in a kernel, then cub::DeviceReduce over the
                // blocks' partials: deterministic
};
inline constexpr const char* kDnaReductionNames[] = {"atomic", "shuffle", "grid", "thrust", "thrust_by_key", "cub"};

// Whether a method gives the same bits on every run (on one device, for one image size).
constexpr bool isDeterministic(DnaReduction r) {
  return r == DnaReduction::grid || r == DnaReduction::thrust || r == DnaReduction::cub;
}

// Where a frame's Gauss-Newton runs: the `cuda.tracking` parameter.
enum class DnaTracking {
  host,    // the pipeline's loop: each reduction's totals to the host, the scale estimate and solve there
  device,  // the device tracker (cuda/dnaslam_tracker.h): the whole loop queued, one round trip a frame
  persistent,  // the same loop in one cooperative launch a frame, grid barriers at the reductions
};
inline constexpr const char* kDnaTrackingNames[] = {"host", "device", "persistent"};

struct DnaSlamOptions {
  std::string device;             // as the `device` parameter: empty, an index, or part of a name
  bool fusedMultiplyAdd = false;  // the kernels built with nvcc's FMA contraction (else -fmad=false)
  // shuffle by default: one kernel and one pass over the pixels, the block's sums folded in registers
  // and a few hundred atomics at the end (30 values x one per block), where atomic contends for the
  // same 30 addresses with every pixel, grid ends in one block adding every partial, and thrust, cub
  // and thrust_by_key take a second launch (and thrust_by_key a pass over 30 floats a pixel).
  DnaReduction reduction = DnaReduction::shuffle;
  // persistent by default: 0.88 ms a frame against device's 1.86 and host's 2.85 on an H200
  // (docs/PERFORMANCE.md).
  DnaTracking tracking = DnaTracking::persistent;
};

// Throws slamperf::Error when there is no device or none matches `device` (listing the devices).
std::unique_ptr<dnaslam::Kernels> makeDnaSlamKernels(const DnaSlamOptions& options);
// From run parameters: `device`, and `cuda.fmad`, `cuda.reduction` and `cuda.tracking` when declared.
std::unique_ptr<dnaslam::Kernels> makeDnaSlamKernels(const ParamSet& params);

}  // namespace slamperf::cuda
