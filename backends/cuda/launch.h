// The boundary between the backend's C++ host code (g++) and its kernels (nvcc): one launch function
// per kernel, taking the stream (a cudaStream_t as rt::Stream), views, scalars and plain structs,
// and returning the launch's cudaError_t as an int. The kernels are compiled twice (kernels_exact.cu
// with -fmad=false, kernels_fused.cu with nvcc's default FMA contraction); each fills one KernelTable.
//
// The two sides see common/types.h differently: nvcc uses CUDA's vector types, g++ the header's
// own. Their sizes and layouts agree, but CUDA's float2/int2/uint2 are 8-byte and float4 16-byte
// aligned, the header's 4-byte. Everything that crosses here is laid out and passed alike either
// way (pointers, floats, float3, uint2 inside views); Mat4 (made of float4) does not cross:
// Matrix4, 16 plain floats, does.
#pragma once

#include <cstdint>
#include <cstring>

#include "common/image.h"
#include "common/types.h"
#include "cuda/runtime.h"
#include "kfusion/kernels.h"
#include "kfusion/math.h"

namespace slamperf::cuda {

struct Matrix4 {
  float m[16];  // row-major, as Mat4
};
static_assert(sizeof(Mat4) == sizeof(Matrix4), "Mat4 must be 16 floats");

#ifndef __CUDACC__
// Host code only: under nvcc, Mat4 is the 16-byte-aligned one (see the top of this file).
inline Matrix4 plainMatrix(const Mat4& a) {
  Matrix4 r;
  std::memcpy(&r, &a, sizeof r);
  return r;
}
#endif

// The bilateral filter's taps, as many as its largest radius takes (kfusion::Kernels checks it).
constexpr int kMaxBilateralTaps = 2 * kfusion::kMaxBilateralRadius + 1;
struct BilateralTaps {
  float tap[kMaxBilateralTaps];
};

// Scratch of the device reductions (reduce, the device ICP, integrate's deepest depth), allocated
// once per Kernels: one partial (up to 32 doubles) per block, a ticket counter (0 between launches)
// that finds the last block to finish, and the results.
constexpr int kReduceThreads = 256;
constexpr int kMaxReduceBlocks = 1024;
struct ReduceScratch {
  double* partials;  // kMaxReduceBlocks * kReductionSize
  unsigned* ticket;
  float* result;   // reduce's: kReductionSize
  float* deepest;  // integrate's: the deepest depth sample
};

// ---- the device ICP (see icp.h): state that lives on the device for a whole frame's tracking ----

constexpr int kMaxIcpLevels = 8;
// Plain types only (it is copied between host and device as bytes).
struct IcpDeviceState {
  double pose[16];             // camera -> world, row-major 4x4, in double as the pipeline keeps it
  float Ttrack[16];            // float(pose): what the next track reads
  float projectReference[16];  // world -> reference pixels (K * raycast pose^-1), for the whole frame
  float reduction[kfusion::kReductionSize];  // of the last iteration that ran
  float icpThreshold;                        // a level stops when |twist| is below this
  int iterations;                            // iterations run, over all levels
  int converged[kMaxIcpLevels];  // per level: set once |twist| < icpThreshold; later iterations do nothing
  int solvePath[2];              // iterations solved by Cholesky, by the pseudo-inverse (Jacobi)
};

struct IcpTrackArgs {
  ImageView<kfusion::TrackData> out;
  ImageView<const float3> inVertex, inNormal, refVertex, refNormal;
  float distThreshold, normalThreshold;
  int level;
};

// The persistent ICP (kernels.cuh, icpFrameKernel): a frame's whole ICP in one cooperative launch of
// `blocks` blocks of kIcpFrameThreads, with `partials` room for 2 * blocks * kReductionSize doubles.
// 384 threads: the kernel holds 32 double sums and the solve in some 156 registers, which 512
// threads a block would cap at 128 (ptxas then spills).
constexpr int kIcpFrameThreads = 384;
struct IcpFrameArgs {
  IcpTrackArgs level[kMaxIcpLevels];
  int iterations[kMaxIcpLevels];
  int levels;
  unsigned blocks;
  double* partials;
};

// cudaError_t, as an int (0: success); rt::checkLaunch turns it into an Error naming the kernel.
using LaunchResult = int;

struct KernelTable {
  const char* variant;  // "exact (-fmad=false)" or "fused (FMA contraction)"
  // cudaFuncGetAttributes of one kernel: fails when the build has no code this device can run.
  LaunchResult (*probe)();

  LaunchResult (*mm2meters)(rt::Stream, ImageView<float> out, ImageView<const uint16_t> in, int ratio);
  LaunchResult (*bilateralFilter)(rt::Stream, ImageView<float> out, ImageView<const float> in,
                                  const BilateralTaps& taps, float eDelta, int radius);
  LaunchResult (*halfSample)(rt::Stream, ImageView<float> out, ImageView<const float> in, float eDelta,
                             int radius);
  LaunchResult (*depth2vertex)(rt::Stream, ImageView<float3> vertex, ImageView<const float> depth,
                               const Matrix4& invK);
  LaunchResult (*vertex2normal)(rt::Stream, ImageView<float3> normal, ImageView<const float3> vertex);
  LaunchResult (*track)(rt::Stream, ImageView<kfusion::TrackData> out, ImageView<const float3> inVertex,
                        ImageView<const float3> inNormal, ImageView<const float3> refVertex,
                        ImageView<const float3> refNormal, const Matrix4& Ttrack, const Matrix4& view,
                        float distThreshold, float normalThreshold);
  // Sums the rows of `in` inside `size` into scratch.result (on the device).
  LaunchResult (*reduce)(rt::Stream, ImageView<const kfusion::TrackData> in, uint2 size,
                         const ReduceScratch& scratch);
  LaunchResult (*initVolume)(rt::Stream, kfusion::VolumeView volume);
  // everyVoxel: the full sweep (every voxel read, the math only where it can change one) instead
  // of each row's part in the frustum (IntegrateMode in cuda/kfusion.h); the same volume, bit for bit.
  LaunchResult (*integrate)(rt::Stream, kfusion::VolumeView volume, ImageView<const float> depth,
                            const Matrix4& invTrack, const Matrix4& K, float mu, float maxWeight,
                            const ReduceScratch& scratch, bool everyVoxel);
  LaunchResult (*raycast)(rt::Stream, ImageView<float3> vertex, ImageView<float3> normal,
                          kfusion::VolumeView volume, const Matrix4& view,
                          const kfusion::RaycastParams& params);
  LaunchResult (*renderDepth)(rt::Stream, ImageView<uchar4> out, ImageView<const float> depth,
                              float nearPlane, float farPlane);
  LaunchResult (*renderTrack)(rt::Stream, ImageView<uchar4> out, ImageView<const kfusion::TrackData> data);
  LaunchResult (*renderVolume)(rt::Stream, ImageView<uchar4> out, kfusion::VolumeView volume,
                               const Matrix4& view, const kfusion::RaycastParams& params, float3 light,
                               float3 ambient);

  // The device ICP. One iteration is either track + reduceSolve (the rows go through device
  // memory) or trackReduceSolve (one kernel: each thread tracks its pixel, stores the row for
  // renderTrack, and adds it to the sums). The solve runs in the last block to finish; every kernel
  // does nothing once its level has converged.
  LaunchResult (*icpTrack)(rt::Stream, const IcpTrackArgs& args, IcpDeviceState* state);
  LaunchResult (*icpReduceSolve)(rt::Stream, ImageView<const kfusion::TrackData> in, int level,
                                 IcpDeviceState* state, const ReduceScratch& scratch);
  LaunchResult (*icpTrackReduceSolve)(rt::Stream, const IcpTrackArgs& args, IcpDeviceState* state,
                                      const ReduceScratch& scratch);
  // The persistent ICP's grid on the current device for a finest level of that many pixels (at
  // most a block per SM: all must be resident at once); an error if the device cannot launch
  // cooperatively.
  LaunchResult (*icpFrameBlocks)(unsigned largestLevelPixels, unsigned& blocks);
  LaunchResult (*icpFrame)(rt::Stream, const IcpFrameArgs& args, IcpDeviceState* state);
  // One thread solving a given reduction as the ICP does (for tests): twist[6] and the pose update
  // of state->pose; returns through `state` like an ICP iteration.
  LaunchResult (*solveOnce)(rt::Stream, IcpDeviceState* state, int level);
};

const KernelTable& exactKernels();
const KernelTable& fusedKernels();

}  // namespace slamperf::cuda
