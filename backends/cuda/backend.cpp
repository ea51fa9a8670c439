// The CUDA backend and the sets it runs. Its parameters are registered in every build (a config
// for a GPU machine parses anywhere); the factories and the device exist where nvcc built it.
#include "registry.h"

#ifdef SLAMPERF_HAVE_CUDA
#include "cuda/dnaslam.h"
#include "cuda/kfusion.h"
#include "cuda/pfslam.h"
#endif

namespace slamperf {

void registerCudaBackend(BackendRegistry& registry) {
  BackendEntry backend{"cuda",
                       {},
                       {gpuDeviceParam(),
                        {"cuda.fmad", ParamType::boolean, "false", 0, 0,
                         "CUDA: let nvcc fuse multiply-adds (faster, no longer bit-identical to cpp)"}},
                       {}};
  KernelsEntry kfusion{
      "kfusion",
      "cuda",
      {{"cuda.icp", ParamType::choice, "persistent", 0, 0,
        "CUDA: where the ICP runs: host (solve on the host each iteration), device (solve on the GPU), "
        "graph (device, replayed as a CUDA graph), fused, fused_graph (track+reduce+solve in one kernel), "
        "persistent (the frame's whole ICP in one kernel)",
        {"host", "device", "graph", "fused", "fused_graph", "persistent"}},
       {"cuda.integrate", ParamType::choice, "culled", 0, 0,
        "CUDA: which voxels integrate visits: culled (each voxel row's part inside the camera frustum, no "
        "deeper than the deepest depth sample + mu) or sweep (every voxel of the volume read, as SLAMBench "
        "visits every voxel; to compare with the copy bandwidth); the same volume either way",
        {"culled", "sweep"}}},
      {}};
  KernelsEntry dnaslam{
      "dnaslam",
      "cuda",
      {{"cuda.reduction", ParamType::choice, "shuffle", 0, 0,
        "CUDA: how scale and normalEquations sum over the image (in double): atomic (an atomicAdd per pixel and "
        "value), shuffle (warp shuffles, an atomicAdd per block and value), grid (shuffles, the blocks' sums added "
        "in order by the last block: deterministic), thrust (transform_reduce), thrust_by_key (reduce_by_key over "
        "a pixel x value expansion), cub (BlockReduce, then DeviceReduce)",
        {"atomic", "shuffle", "grid", "thrust", "thrust_by_key", "cub"}},
       {"cuda.tracking", ParamType::choice, "persistent", 0, 0,
        "CUDA: where Gauss-Newton runs: persistent (the frame's whole loop in one cooperative launch, a grid barrier "
        "a reduction, its own deterministic sums whatever cuda.reduction says), device (the whole loop queued on the "
        "GPU as a graph, one round trip a frame; takes cuda.reduction shuffle or grid) or host (every reduction's "
        "sums to the host, scale and solve there)",
        {"host", "device", "persistent"}}},
      {}};
  KernelsEntry pfslam{
      "pfslam",
      "cuda",
      {{"cuda.map_read", ParamType::choice, "texture", 0, 0,
        "CUDA: how weight reads the score map: texture (a texture object over a cudaArray, tex2D at the cell's "
        "centre, as the CUDA particle-filter paper) or global (plain loads from a linear copy); the same scores",
        {"texture", "global"}}},
      {}};
#ifdef SLAMPERF_HAVE_CUDA
  backend.status = [] {
    BackendStatus status = cuda::status();
    status.gpu = status.available;
    return status;
  };
  kfusion.make = [](const ParamSet& params) { return cuda::makeKFusionKernels(params); };
  dnaslam.make = [](const ParamSet& params) { return cuda::makeDnaSlamKernels(params); };
  pfslam.make = [](const ParamSet& params) { return cuda::makePfSlamKernels(params); };
#else
  backend.status = [] {
    return BackendStatus{"cuda", false, "not compiled in: configure with nvcc on PATH (SLAMPERF_WITH_CUDA)"};
  };
#endif
  registry.add(std::move(backend));
  registry.add(std::move(kfusion));
  registry.add(std::move(dnaslam));
  registry.add(std::move(pfslam));
}

}  // namespace slamperf
