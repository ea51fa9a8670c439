// The CUDA backend, as the registry sees it: its status on this machine and its KinectFusion
// kernels. No CUDA types here, so any C++ file can include it.
#pragma once

#include <memory>
#include <string>

#include "common/params.h"
#include "kfusion/kernels.h"
#include "backend_status.h"

namespace slamperf::cuda {

// {"cuda", available, detail}: detail names the device(s) (name, SMs, memory, compute capability),
// or says "no CUDA device: <why>" (the cudaGetDeviceCount error, or none found), or that the
// devices are older than the architectures this build compiled for.
BackendStatus status();

// Where a frame's ICP runs: the `cuda.icp` parameter (icp.h).
enum class IcpMode {
  host,        // the pipeline's loop: per iteration the reduction comes to the host, solved there
  device,      // track; reduce + solve on the device: the pose crosses once a frame
  graph,       // as device, captured once as a CUDA graph and replayed every frame
  fused,       // one kernel per iteration (track, reduce and solve)
  fusedGraph,  // as fused, as a graph
  persistent,  // one cooperative kernel for the frame's whole ICP, a grid barrier per iteration
};
inline constexpr const char* kIcpModeNames[] = {"host", "device", "graph", "fused", "fused_graph", "persistent"};

// Which voxels integrate visits: the `cuda.integrate` parameter. Both give the same volume.
enum class IntegrateMode {
  culled,  // each row's part inside the frustum, no deeper than the deepest depth sample + mu
  sweep,   // every voxel read (SLAMBench visits every voxel): bound by the bytes, to compare with the
           // copy bandwidth
};
inline constexpr const char* kIntegrateModeNames[] = {"culled", "sweep"};

struct Options {
  std::string device;             // as the `device` parameter: empty, an index, or part of a name
  bool fusedMultiplyAdd = false;  // the kernels built with nvcc's FMA contraction (else -fmad=false)
  IcpMode icp = IcpMode::persistent;  // the fastest on an H100 at both ratios (docs/PERFORMANCE.md)
  IntegrateMode integrate = IntegrateMode::culled;
  // acquire's host copy into pinned memory and its DMA, in this many pieces, each piece's DMA
  // overlapping the next one's copy (bench_cuda's cuda/acquire/<data>/chunks<n> compares counts).
  int uploadChunks = 4;
};

// Throws slamperf::Error when there is no device or none matches `device` (listing the devices).
std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const Options& options);
// From run parameters: `device`, and `cuda.fmad`, `cuda.icp` and `cuda.integrate` when the set
// declares them.
std::unique_ptr<kfusion::Kernels> makeKFusionKernels(const ParamSet& params);

// The CUDA architectures the kernels were compiled for, as CMake was given them ("90").
const char* compiledArchitectures();

}  // namespace slamperf::cuda
