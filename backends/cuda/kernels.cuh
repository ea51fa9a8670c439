// The KinectFusion kernels in CUDA: each __global__ computes its index and calls the per-element
// function of kernels/kfusion/math.h, as the CPU loops do; nothing of the math is restated here.
// Included by kernels_exact.cu and kernels_fused.cu, which set SLAMPERF_CUDA_VARIANT (the namespace)
// and SLAMPERF_CUDA_VARIANT_NAME, and are compiled with and without FMA contraction.
#include <cooperative_groups.h>
#include <cub/block/block_scan.cuh>
#include <cuda_pipeline.h>
#include <cuda_runtime.h>

#include <numeric>

#include "cuda/launch.h"
#include "cuda/launcher.cuh"
#include "cuda/reduce.cuh"
#include "kfusion/math.h"
#include "kfusion/solve.h"

namespace slamperf::cuda::SLAMPERF_CUDA_VARIANT {
namespace {

namespace cg = cooperative_groups;

using kfusion::kReductionSize;
using kfusion::TrackData;
using kfusion::VolumeView;

// ---- launch shapes --------------------------------------------------------------------------------
// Image kernels: one thread per pixel, warps along x so that rows are read and written coalesced.
const dim3 kImageBlock(32, 8);
// Ray kernels: a warp is a 16 x 2 tile, so its rays march through nearby voxels (cache reuse) and
// take similar numbers of steps (less divergence).
const dim3 kRayBlock(16, 8);
// integrate: a block takes kIntegrateRows voxel rows (y, z), a thread each sets them up (voxelRow,
// rowInFrustum: some 300 instructions), then all kIntegrateThreads share the rows' voxels,
// kIntegrateBatch at a time. Half as many rows as threads: at 256^3, 512 blocks, all resident on
// an H100 at once (64 registers: 4 blocks an SM), twice the threads of a row each for the updates.
constexpr int kIntegrateThreads = 256;
constexpr int kIntegrateRows = 128;
constexpr int kIntegrateBatch = 8;
// integrate, sweep (every voxel): a warp takes kSweepRows whole rows (one setup a row), streamed
// through shared memory in chunks of kSweepChunk voxels, kSweepStages chunks in flight a warp: 4 KB,
// 160 KB an SM at 5 blocks (48 registers, 32 KB of shared memory each), well above the H100's
// bandwidth times its DRAM latency (some 20 KB an SM under load). It reached 0.49 of the copy
// bandwidth (ncu, fr1_rpy at ratio 2), with registers instead (8 voxels a lane) 0.46. A grid of
// resident size whose warps strode over rows was no faster, and with the rows in golden order
// (balanced warps) 13% slower (docs/PERFORMANCE.md).
constexpr int kSweepWarps = 8;
constexpr int kSweepRows = 8;
constexpr int kSweepChunk = 256;
constexpr int kSweepStages = 4;

__device__ __forceinline__ Mat4 loadMat4(const float* m) {
  Mat4 r;
  for (int i = 0; i < 4; ++i) r.data[i] = make4(m[4 * i], m[4 * i + 1], m[4 * i + 2], m[4 * i + 3]);
  return r;
}

Mat4 toMat4(const Matrix4& m) {
  Mat4 r;
  std::memcpy(&r, &m, sizeof r);
  return r;
}

// A TrackData row is 32 bytes and images are 256-byte aligned (cudaMalloc), so every row is 32-byte
// aligned: move it as two 16-byte accesses instead of eight 4-byte ones.
__device__ __forceinline__ void storeRow(TrackData* dst, const TrackData& row) {
  float4 half[2];
  memcpy(half, &row, sizeof row);
  float4* d = reinterpret_cast<float4*>(dst);
  d[0] = half[0];
  d[1] = half[1];
}
__device__ __forceinline__ TrackData loadRow(const TrackData* src) {
  const float4* s = reinterpret_cast<const float4*>(src);
  float4 half[2] = {s[0], s[1]};
  TrackData row;
  memcpy(&row, half, sizeof row);
  return row;
}
static_assert(sizeof(TrackData) == 32, "TrackData is moved as two float4");

// ---- preprocessing -------------------------------------------------------------------------------

__global__ void mm2metersKernel(ImageView<float> out, ImageView<const uint16_t> in, int ratio) {
  unsigned x, y;
  if (pixel(out.size, x, y)) out(x, y) = kfusion::mm2metersPixel(in, x, y, ratio);
}

__global__ void bilateralFilterKernel(ImageView<float> out, ImageView<const float> in, BilateralTaps taps,
                                      float eDelta, int radius) {
  __shared__ float gaussian[kMaxBilateralTaps];
  const int t = int(threadIdx.x + blockDim.x * threadIdx.y);
  if (t < 2 * radius + 1) gaussian[t] = taps.tap[t];
  __syncthreads();
  unsigned x, y;
  if (pixel(out.size, x, y))
    out(x, y) = kfusion::bilateralPixel(in, int(x), int(y), gaussian, eDelta, radius);
}

__global__ void halfSampleKernel(ImageView<float> out, ImageView<const float> in, float eDelta, int radius) {
  unsigned x, y;
  if (pixel(out.size, x, y)) out(x, y) = kfusion::halfSamplePixel(in, int(x), int(y), eDelta, radius);
}

__global__ void depth2vertexKernel(ImageView<float3> vertex, ImageView<const float> depth, Mat4 invK) {
  unsigned x, y;
  if (pixel(vertex.size, x, y)) vertex(x, y) = kfusion::depth2vertexPixel(depth, x, y, invK);
}

__global__ void vertex2normalKernel(ImageView<float3> normal, ImageView<const float3> vertex) {
  unsigned x, y;
  if (pixel(normal.size, x, y)) normal(x, y) = kfusion::vertex2normalPixel(vertex, int(x), int(y));
}

// ---- tracking --------------------------------------------------------------------------------------

__global__ void trackKernel(ImageView<TrackData> out, ImageView<const float3> inVertex,
                            ImageView<const float3> inNormal, ImageView<const float3> refVertex,
                            ImageView<const float3> refNormal, Mat4 Ttrack, Mat4 view, float distThreshold,
                            float normalThreshold) {
  unsigned x, y;
  if (pixel(out.size, x, y))
    storeRow(&out(x, y), kfusion::trackPixel(inVertex, inNormal, refVertex, refNormal, x, y, Ttrack, view,
                                             distThreshold, normalThreshold));
}

// The reduction (cuda/reduce.cuh). Each thread sums its rows in double (accumulateTrack<double>),
// the block folds its 256 x 32 sums to 32, and the last block to finish (found with a ticket
// counter) adds the blocks' partial sums in block order. The order of every addition depends only
// on the image size, so the result is the same on every run; double sums make it as good as
// exact, and then close to the CPU's (float per row, double over rows) within the CPU's own rounding.

constexpr int kReduceWarps = kReduceThreads / 32;

// Adds row i of a TrackData image's rows (x, y) with x < size.x, y < size.y to the sums.
struct LoadedRows {
  ImageView<const TrackData> in;
  uint2 size;
  __device__ unsigned count() const { return size.x * size.y; }
  __device__ void operator()(double (&sums)[kReductionSize], unsigned i) const {
    kfusion::accumulateTrack(sums, loadRow(&in(i % size.x, i / size.x)));
  }
};

// Reduces each thread's sums over the grid into totals (shared); true in the last block.
__device__ bool gridSum(double (&sums)[kReductionSize], const ReduceScratch& scratch,
                        double (&totals)[kReductionSize]) {
  return gridReduce<kReduceWarps>(sums, scratch.partials, scratch.ticket, totals);
}

__global__ void __launch_bounds__(kReduceThreads) reduceKernel(LoadedRows rows, ReduceScratch scratch) {
  double sums[kReductionSize] = {};
  accumulateGridStride(rows.count(), sums, rows);
  __shared__ double totals[kReductionSize];
  if (gridSum(sums, scratch, totals) && threadIdx.x < kReductionSize)
    scratch.result[threadIdx.x] = float(totals[threadIdx.x]);
}

unsigned reduceBlocks(unsigned rows, unsigned rowsPerThread) {
  const unsigned perBlock = kReduceThreads * rowsPerThread;
  const unsigned blocks = (rows + perBlock - 1) / perBlock;
  return blocks < 1 ? 1 : (blocks > kMaxReduceBlocks ? kMaxReduceBlocks : blocks);
}

// ---- the device ICP ----------------------------------------------------------------------------------

__device__ __forceinline__ bool levelDone(const IcpDeviceState* state, int level) {
  return *static_cast<volatile const int*>(&state->converged[level]) != 0;
}

__global__ void icpTrackKernel(IcpTrackArgs a, const IcpDeviceState* state) {
  if (levelDone(state, a.level)) return;
  unsigned x, y;
  if (!pixel(a.out.size, x, y)) return;
  const Mat4 Ttrack = loadMat4(state->Ttrack), view = loadMat4(state->projectReference);
  storeRow(&a.out(x, y), kfusion::trackPixel(a.inVertex, a.inNormal, a.refVertex, a.refNormal, x, y, Ttrack,
                                             view, a.distThreshold, a.normalThreshold));
}

// One ICP iteration's solve from state.reduction: the pose update, the float pose for the next
// track, and the level's convergence test (|twist| < threshold, as the pipeline's break).
__device__ void icpSolveStep(IcpDeviceState& state, int level) {
  bool cholesky = false;
  const double norm = kfusion::icpUpdate(state.reduction, state.pose, cholesky);
  ++state.solvePath[cholesky ? 0 : 1];
  for (int i = 0; i < 16; ++i) state.Ttrack[i] = float(state.pose[i]);
  ++state.iterations;
  if (norm < double(state.icpThreshold)) state.converged[level] = 1;
}

__device__ void solveStep(const double* totals, IcpDeviceState* state, int level) {
  // The host solve reads the reduction as floats: round the same way first.
  for (int i = 0; i < kReductionSize; ++i) state->reduction[i] = float(totals[i]);
  icpSolveStep(*state, level);
}

__global__ void __launch_bounds__(kReduceThreads)
    icpReduceSolveKernel(LoadedRows rows, int level, IcpDeviceState* state, ReduceScratch scratch) {
  if (levelDone(state, level)) return;
  double sums[kReductionSize] = {};
  accumulateGridStride(rows.count(), sums, rows);
  __shared__ double totals[kReductionSize];
  if (gridSum(sums, scratch, totals) && threadIdx.x == 0) solveStep(totals, state, level);
}

// Tracks pixel i of a level's image: stores its row (for renderTrack) and adds it to the sums.
struct TrackedRows {
  const IcpTrackArgs& a;
  const Mat4& Ttrack;
  const Mat4& view;
  __device__ unsigned count() const { return a.out.size.x * a.out.size.y; }
  __device__ void operator()(double (&sums)[kReductionSize], unsigned i) const {
    const unsigned x = i % a.out.size.x, y = i / a.out.size.x;
    const TrackData row = kfusion::trackPixel(a.inVertex, a.inNormal, a.refVertex, a.refNormal, x, y, Ttrack,
                                              view, a.distThreshold, a.normalThreshold);
    storeRow(&a.out(x, y), row);
    kfusion::accumulateTrack(sums, row);
  }
};

__global__ void __launch_bounds__(kReduceThreads)
    icpTrackReduceSolveKernel(IcpTrackArgs a, IcpDeviceState* state, ReduceScratch scratch) {
  if (levelDone(state, a.level)) return;
  double sums[kReductionSize] = {};
  const Mat4 Ttrack = loadMat4(state->Ttrack), view = loadMat4(state->projectReference);
  const TrackedRows rows{a, Ttrack, view};
  accumulateGridStride(rows.count(), sums, rows);
  __shared__ double totals[kReductionSize];
  if (gridSum(sums, scratch, totals) && threadIdx.x == 0) solveStep(totals, state, a.level);
}

// The persistent ICP: a frame's every level and iteration in one cooperative launch, so no launch
// gap and no last-block wait between iterations; one grid barrier per iteration instead. Each block
// writes its partial sums, and after the barrier every block adds all partials in the same order
// and solves them itself (one thread; the same inputs and code give every block the same pose
// bit for bit, so all take the same path through the loop). The partials alternate between two
// halves of args.partials: a block writes iteration k + 1's only after the barrier of iteration k,
// and iteration k + 2's (the same half as k's) only after every block has passed iteration k + 1's,
// that is after every block has finished reading iteration k's.
__global__ void __launch_bounds__(kIcpFrameThreads) icpFrameKernel(IcpFrameArgs f, IcpDeviceState* state) {
  constexpr int kWarps = kIcpFrameThreads / 32;
  __shared__ double warpTotals[kWarps][kReductionSize];
  __shared__ double totals[kReductionSize];
  __shared__ IcpDeviceState s;  // this block's copy of the state
  const cg::grid_group grid = cg::this_grid();
  if (threadIdx.x == 0) s = *state;
  __syncthreads();
  const Mat4 view = loadMat4(s.projectReference);
  const unsigned warp = threadIdx.x / 32, lane = threadIdx.x % 32;
  unsigned half = 0;
  for (int l = f.levels - 1; l >= 0; --l)
    for (int i = 0; i < f.iterations[l] && !s.converged[l]; ++i) {
      double sums[kReductionSize] = {};
      const Mat4 Ttrack = loadMat4(s.Ttrack);
      const TrackedRows rows{f.level[l], Ttrack, view};
      accumulateGridStride(rows.count(), sums, rows);
      double* partials = f.partials + size_t(half) * gridDim.x * kReductionSize;
      const double blockTotal = blockReduce(sums, warpTotals);
      if (warp == 0 && lane < kReductionSize) partials[blockIdx.x * kReductionSize + lane] = blockTotal;
      grid.sync();  // also a block barrier: warp 0 has read warpTotals
      const double total = combinePartials(partials, gridDim.x, warpTotals);
      if (warp == 0 && lane < kReductionSize) totals[lane] = total;
      __syncthreads();
      if (threadIdx.x == 0) solveStep(totals, &s, l);
      __syncthreads();  // the pose and the level's convergence, for every thread
      half ^= 1;
    }
  if (blockIdx.x == 0 && threadIdx.x == 0) *state = s;
}

__global__ void solveOnceKernel(IcpDeviceState* state, int level) {
  if (threadIdx.x == 0 && blockIdx.x == 0) icpSolveStep(*state, level);
}

// ---- the TSDF volume -------------------------------------------------------------------------------

__global__ void initVolumeKernel(VolumeView v) {
  const size_t n = size_t(v.size.x) * v.size.y * v.size.z;
  for (size_t i = blockIdx.x * size_t(blockDim.x) + threadIdx.x; i < n; i += size_t(gridDim.x) * blockDim.x)
    v.data[i] = kfusion::emptyVoxel();
}

// Keeps the deepest of a depth image's samples. In double, as the reduction's partials are: the
// maximum of floats is one of them, so it converts back exactly.
struct DepthSamples {
  const float* depth;
  __device__ void operator()(double (&deepest)[1], unsigned i) const {
    deepest[0] = fmax(deepest[0], double(depth[i]));
  }
};

// The deepest depth sample, for integrate's far clip (as the CPU loop computes it): the grid's
// maximum by gridReduce. Depths are >= 0, so every thread starts from 0 (also the result for an
// image without readings); the maximum is the same whatever the order, NaN samples ignored.
__global__ void __launch_bounds__(kReduceThreads) deepestDepthKernel(ImageView<const float> depth,
                                                                     ReduceScratch scratch) {
  double deepest[1] = {0.0};
  accumulateGridStride(depth.size.x * depth.size.y, deepest, DepthSamples{depth.data});
  __shared__ double total[1];
  if (gridReduce<kReduceWarps>(deepest, scratch.partials, scratch.ticket, total, Max{}) && threadIdx.x == 0)
    *scratch.deepest = float(total[0]);
}

// As the CPU loop: a row's voxel positions are voxelRow(y, z).base + x * xStep, and only the part
// of the row that rowInFrustum admits (in the image, no deeper than the deepest sample + mu) is
// visited. Parts differ a lot (most rows have none, rows through the far middle of the frustum
// have hundreds), so the work is balanced over a block rather than a row or a warp: thread t <
// kIntegrateRows of block b sets up row (b * kIntegrateRows + t) * rowStride mod rows, a stride
// coprime with the row count near its golden section (every row once; each block's rows spread
// evenly over the volume, so blocks get about the same number of voxels), the parts are laid end
// to end by a block scan, and thread t takes voxels t, t + kIntegrateThreads, ...,
// kIntegrateBatch at a time, all loaded before the first is updated. A voxel tsdfUpdated leaves
// as it was is not written back.
__global__ void __launch_bounds__(kIntegrateThreads)
    integrateKernel(VolumeView v, ImageView<const float> depth, Mat4 invTrack, Mat4 K, float mu,
                    float maxWeight, const float* deepest, unsigned rowStride) {
  constexpr unsigned T = kIntegrateThreads, N = kIntegrateRows;
  static_assert(N <= T && (N & (N - 1)) == 0, "the part search halves N");
  using Scan = cub::BlockScan<unsigned, T>;
  __shared__ typename Scan::TempStorage scanStorage;
  __shared__ unsigned partStart[T];  // where row t's part starts among the block's voxels (t >= N: none)
  __shared__ unsigned rowStart[N];   // the index of row t's voxel x = 0
  __shared__ int partFirstX[N];      // the x of the part's first voxel
  __shared__ float3 rowBase[N], rowStep[N];
  const unsigned t = threadIdx.x, rows = v.size.y * v.size.z, i = blockIdx.x * N + t;
  unsigned length = 0;
  if (t < N) rowStart[t] = 0, partFirstX[t] = 0;  // rows past the last: an empty part
  if (t < N && i < rows) {
    const unsigned r = unsigned(uint64_t(i) * rowStride % rows), y = r % v.size.y, z = r / v.size.y;
    const kfusion::VoxelRow row = kfusion::voxelRow(v, invTrack, y, z);
    int first, last;
    kfusion::rowInFrustum(row, K, depth.size, int(v.size.x), first, last, __ldcg(deepest) + mu);
    length = first < last ? unsigned(last - first) : 0;
    rowStart[t] = r * v.size.x;  // CudaKFusionKernels::integrate: voxel indices fit 32 bits
    partFirstX[t] = first;
    rowBase[t] = row.base;
    rowStep[t] = row.xStep;
  }
  unsigned total;
  Scan(scanStorage).ExclusiveSum(length, partStart[t], total);
  __syncthreads();
  for (unsigned item0 = 0; item0 < total; item0 += T * kIntegrateBatch) {
    short2 old[kIntegrateBatch];
    unsigned part[kIntegrateBatch], x[kIntegrateBatch];
#pragma unroll
    for (int k = 0; k < kIntegrateBatch; ++k) {
      const unsigned item = item0 + t + T * k;
      // The last part starting at or before the item (empty parts share their start with the next
      // one; the last of equal starts is the non-empty one).
      unsigned lo = 0;
#pragma unroll
      for (unsigned step = N / 2; step > 0; step /= 2)
        if (partStart[lo + step] <= item) lo += step;
      part[k] = lo;
      x[k] = item - partStart[lo] + unsigned(partFirstX[lo]);  // the voxel's x
      old[k] = item < total ? v.data[rowStart[lo] + x[k]] : kfusion::emptyVoxel();
    }
#pragma unroll
    for (int k = 0; k < kIntegrateBatch; ++k) {
      if (item0 + t + T * k >= total) continue;
      const unsigned p = part[k];
      const float3 position = rowBase[p] + rowStep[p] * float(x[k]);
      const short2 updated = kfusion::tsdfUpdated(old[k], position, depth, K, mu, maxWeight);
      if (updated.x != old[k].x || updated.y != old[k].y) v.data[rowStart[p] + x[k]] = updated;
    }
  }
}

// The full sweep: every voxel of the volume read, so that the kernel is bound by the volume's
// bytes (read each voxel, write the changed ones) where the culled kernel is bound by latency; a
// reference for how near the volume's streaming comes to the copy bandwidth. (SLAMBench's loop
// visits every voxel too, but reads only those it updates.) A voxel outside its row's part
// (rowInFrustum: outside the image, or deeper than the deepest sample + mu) is one tsdfUpdated
// leaves as it was, so it skips the update's math and the volume is the same bit for bit.
// A warp takes kSweepRows rows, whole, as chunks of kSweepChunk voxels (a row's last one may be
// short). The chunks stream into shared memory by asynchronous copies, kSweepStages of them in
// flight a warp (registers would hold a quarter of that), the first ones issued before the rows
// are set up; each lane copies and then reads its own voxels of a chunk (lane + 32 k), so no lane
// waits for another. Lane l sets up row l % kSweepRows (every lane busy, the setup paid once a
// row) and the warp shares it by shuffle; positions are base + x * xStep as everywhere.
__global__ void __launch_bounds__(kSweepWarps * 32)
    integrateSweepKernel(VolumeView v, ImageView<const float> depth, Mat4 invTrack, Mat4 K, float mu,
                         float maxWeight, const float* deepest) {
  constexpr unsigned all = 0xffffffffu;
  constexpr int R = kSweepRows, D = kSweepStages, perLane = kSweepChunk / 32;
  __shared__ short2 staged[kSweepWarps][D][kSweepChunk];
  const unsigned lane = threadIdx.x % 32, warp = threadIdx.x / 32, rows = v.size.y * v.size.z;
  const unsigned firstRow = (blockIdx.x * kSweepWarps + warp) * R;
  if (firstRow >= rows) return;  // the whole warp
  const unsigned chunksPerRow = (v.size.x + kSweepChunk - 1) / kSweepChunk;
  const unsigned chunks = min(unsigned(R), rows - firstRow) * chunksPerRow;
  // Chunk c: row c / chunksPerRow of the group, from x0 = (c % chunksPerRow) * kSweepChunk. Every
  // lane commits one copy group per chunk, past the last too (empty), so that "all but the D - 1
  // newest groups done" always means chunk c is.
  auto fetch = [&](unsigned c) {
    if (c < chunks) {
      // CudaKFusionKernels::integrate: voxel indices fit 32 bits.
      const short2* row = v.data + (firstRow + c / chunksPerRow) * v.size.x;
      const unsigned x0 = c % chunksPerRow * kSweepChunk;
#pragma unroll
      for (int k = 0; k < perLane; ++k)
        if (x0 + lane + 32 * k < v.size.x)
          __pipeline_memcpy_async(&staged[warp][c % D][lane + 32 * k], row + x0 + lane + 32 * k, sizeof(short2));
    }
    __pipeline_commit();
  };
  for (unsigned c = 0; c < D; ++c) fetch(c);
  // The last group may be short: its lanes past the last row set up the last row, unused.
  const unsigned mine = min(firstRow + lane % R, rows - 1);
  const kfusion::VoxelRow row = kfusion::voxelRow(v, invTrack, mine % v.size.y, mine / v.size.y);
  int rowFirst, rowLast;
  kfusion::rowInFrustum(row, K, depth.size, int(v.size.x), rowFirst, rowLast, __ldcg(deepest) + mu);
  for (unsigned c = 0; c < chunks; ++c) {
    const int r = int(c / chunksPerRow);  // the same in every lane: the shuffles are uniform
    const unsigned x0 = c % chunksPerRow * kSweepChunk;
    const float3 base = make3(__shfl_sync(all, row.base.x, r), __shfl_sync(all, row.base.y, r),
                              __shfl_sync(all, row.base.z, r));
    const float3 xStep = make3(__shfl_sync(all, row.xStep.x, r), __shfl_sync(all, row.xStep.y, r),
                               __shfl_sync(all, row.xStep.z, r));
    const int first = __shfl_sync(all, rowFirst, r), last = __shfl_sync(all, rowLast, r);
    short2* voxels = v.data + (firstRow + unsigned(r)) * v.size.x;
    __pipeline_wait_prior(D - 1);  // this lane's copies of chunk c have landed
#pragma unroll
    for (int k = 0; k < perLane; ++k) {
      const int x = int(x0 + lane + 32 * k);
      if (x < first || x >= last) continue;  // also every x past the row's end (last <= size.x)
      const short2 old = staged[warp][c % D][lane + 32 * k];
      const short2 updated = kfusion::tsdfUpdated(old, base + xStep * float(x), depth, K, mu, maxWeight);
      if (updated.x != old.x || updated.y != old.y) voxels[x] = updated;
    }
    fetch(c + D);  // into the buffer just read (by this lane only)
  }
}

// ---- raycasting and rendering ----------------------------------------------------------------------

__global__ void raycastKernel(ImageView<float3> vertex, ImageView<float3> normal, VolumeView v, Mat4 view,
                              kfusion::RaycastParams p) {
  unsigned x, y;
  if (!pixel(vertex.size, x, y)) return;
  const float4 hit = kfusion::raycastPixel(v, x, y, view, p);
  if (hit.w > 0) {
    vertex(x, y) = xyz(hit);
    normal(x, y) = kfusion::surfaceNormal(v, xyz(hit));
  } else {
    vertex(x, y) = make3(0.0f);
    normal(x, y) = make3(kfusion::kInvalidNormal, 0, 0);
  }
}

__global__ void renderDepthKernel(ImageView<uchar4> out, ImageView<const float> depth, float nearPlane,
                                  float farPlane) {
  unsigned x, y;
  if (pixel(out.size, x, y)) out(x, y) = kfusion::renderDepthPixel(depth(x, y), nearPlane, farPlane);
}

__global__ void renderTrackKernel(ImageView<uchar4> out, ImageView<const TrackData> data) {
  unsigned x, y;
  if (pixel(out.size, x, y)) out(x, y) = kfusion::renderTrackPixel(data(x, y));
}

__global__ void renderVolumeKernel(ImageView<uchar4> out, VolumeView v, Mat4 view, kfusion::RaycastParams p,
                                   float3 light, float3 ambient) {
  unsigned x, y;
  if (pixel(out.size, x, y)) out(x, y) = kfusion::renderVolumePixel(v, x, y, view, p, light, ambient);
}

// ---- launchers -------------------------------------------------------------------------------------

LaunchResult probe() {
  cudaFuncAttributes attributes;
  return int(cudaFuncGetAttributes(&attributes, mm2metersKernel));
}

LaunchResult launchMm2meters(rt::Stream s, ImageView<float> out, ImageView<const uint16_t> in, int ratio) {
  return launchOverImage(s, out.size, kImageBlock, mm2metersKernel, out, in, ratio);
}

LaunchResult launchBilateralFilter(rt::Stream s, ImageView<float> out, ImageView<const float> in,
                                   const BilateralTaps& taps, float eDelta, int radius) {
  return launchOverImage(s, out.size, kImageBlock, bilateralFilterKernel, out, in, taps, eDelta, radius);
}

LaunchResult launchHalfSample(rt::Stream s, ImageView<float> out, ImageView<const float> in, float eDelta,
                              int radius) {
  return launchOverImage(s, out.size, kImageBlock, halfSampleKernel, out, in, eDelta, radius);
}

LaunchResult launchDepth2vertex(rt::Stream s, ImageView<float3> vertex, ImageView<const float> depth,
                                const Matrix4& invK) {
  return launchOverImage(s, vertex.size, kImageBlock, depth2vertexKernel, vertex, depth, toMat4(invK));
}

LaunchResult launchVertex2normal(rt::Stream s, ImageView<float3> normal, ImageView<const float3> vertex) {
  return launchOverImage(s, normal.size, kImageBlock, vertex2normalKernel, normal, vertex);
}

LaunchResult launchTrack(rt::Stream s, ImageView<TrackData> out, ImageView<const float3> inVertex,
                         ImageView<const float3> inNormal, ImageView<const float3> refVertex,
                         ImageView<const float3> refNormal, const Matrix4& Ttrack, const Matrix4& view,
                         float distThreshold, float normalThreshold) {
  return launchOverImage(s, out.size, kImageBlock, trackKernel, out, inVertex, inNormal, refVertex, refNormal,
                         toMat4(Ttrack), toMat4(view), distThreshold, normalThreshold);
}

LaunchResult launchReduce(rt::Stream s, ImageView<const TrackData> in, uint2 size,
                          const ReduceScratch& scratch) {
  const unsigned rows = size.x * size.y;
  reduceKernel<<<reduceBlocks(rows, 4), kReduceThreads, 0, stream(s)>>>(LoadedRows{in, size}, scratch);
  return launched();
}

LaunchResult launchIcpTrack(rt::Stream s, const IcpTrackArgs& a, IcpDeviceState* state) {
  return launchOverImage(s, a.out.size, kImageBlock, icpTrackKernel, a, state);
}

LaunchResult launchIcpReduceSolve(rt::Stream s, ImageView<const TrackData> in, int level,
                                  IcpDeviceState* state, const ReduceScratch& scratch) {
  const unsigned rows = in.size.x * in.size.y;
  icpReduceSolveKernel<<<reduceBlocks(rows, 4), kReduceThreads, 0, stream(s)>>>(LoadedRows{in, in.size},
                                                                                level, state, scratch);
  return launched();
}

LaunchResult launchIcpTrackReduceSolve(rt::Stream s, const IcpTrackArgs& a, IcpDeviceState* state,
                                       const ReduceScratch& scratch) {
  const unsigned rows = a.out.size.x * a.out.size.y;
  icpTrackReduceSolveKernel<<<reduceBlocks(rows, 1), kReduceThreads, 0, stream(s)>>>(a, state, scratch);
  return launched();
}

LaunchResult icpFrameBlocks(unsigned largestLevelPixels, unsigned& blocks) {
  return cooperativeBlocks(icpFrameKernel, kIcpFrameThreads, largestLevelPixels, blocks);
}

LaunchResult launchIcpFrame(rt::Stream s, const IcpFrameArgs& args, IcpDeviceState* state) {
  IcpFrameArgs a = args;
  void* parameters[] = {&a, &state};
  return int(cudaLaunchCooperativeKernel(reinterpret_cast<const void*>(icpFrameKernel), dim3(a.blocks),
                                         dim3(kIcpFrameThreads), parameters, 0, stream(s)));
}

LaunchResult launchSolveOnce(rt::Stream s, IcpDeviceState* state, int level) {
  solveOnceKernel<<<1, 32, 0, stream(s)>>>(state, level);
  return launched();
}

LaunchResult launchInitVolume(rt::Stream s, VolumeView v) {
  const size_t n = size_t(v.size.x) * v.size.y * v.size.z;
  if (n == 0) return 0;
  const size_t blocks = (n + 255) / 256;
  initVolumeKernel<<<unsigned(blocks < 65536 ? blocks : 65536), 256, 0, stream(s)>>>(v);
  return launched();
}

// A stride near the golden section of n and coprime with it: i -> i * stride mod n is a
// permutation of [0, n) under which any run of consecutive i spreads evenly over [0, n).
unsigned goldenStride(unsigned n) {
  unsigned stride = unsigned(double(n) * 0.6180339887498949);
  while (stride == 0 || std::gcd(stride, n) != 1) ++stride;  // ends by n - 1 (n = 1: 1)
  return stride;
}

// The deepest depth sample into scratch.deepest, then the culled kernel, or with everyVoxel the
// full sweep.
LaunchResult launchIntegrate(rt::Stream s, VolumeView v, ImageView<const float> depth,
                             const Matrix4& invTrack, const Matrix4& K, float mu, float maxWeight,
                             const ReduceScratch& scratch, bool everyVoxel) {
  const unsigned rows = v.size.y * v.size.z;
  // An empty image changes no voxel (and tsdfUpdated would read its one clamped sample, out of bounds).
  if (rows == 0 || v.size.x == 0 || isEmpty(depth.size)) return 0;
  deepestDepthKernel<<<reduceBlocks(depth.size.x * depth.size.y, 4), kReduceThreads, 0, stream(s)>>>(depth,
                                                                                                   scratch);
  if (const LaunchResult error = launched()) return error;
  if (everyVoxel) {
    const unsigned groups = (rows + kSweepRows - 1) / kSweepRows;
    integrateSweepKernel<<<(groups + kSweepWarps - 1) / kSweepWarps, kSweepWarps * 32, 0, stream(s)>>>(
        v, depth, toMat4(invTrack), toMat4(K), mu, maxWeight, scratch.deepest);
  } else {
    integrateKernel<<<(rows + kIntegrateRows - 1) / kIntegrateRows, kIntegrateThreads, 0, stream(s)>>>(
        v, depth, toMat4(invTrack), toMat4(K), mu, maxWeight, scratch.deepest, goldenStride(rows));
  }
  return launched();
}

LaunchResult launchRaycast(rt::Stream s, ImageView<float3> vertex, ImageView<float3> normal, VolumeView v,
                           const Matrix4& view, const kfusion::RaycastParams& p) {
  return launchOverImage(s, vertex.size, kRayBlock, raycastKernel, vertex, normal, v, toMat4(view), p);
}

LaunchResult launchRenderDepth(rt::Stream s, ImageView<uchar4> out, ImageView<const float> depth,
                               float nearPlane, float farPlane) {
  return launchOverImage(s, out.size, kImageBlock, renderDepthKernel, out, depth, nearPlane, farPlane);
}

LaunchResult launchRenderTrack(rt::Stream s, ImageView<uchar4> out, ImageView<const TrackData> data) {
  return launchOverImage(s, out.size, kImageBlock, renderTrackKernel, out, data);
}

LaunchResult launchRenderVolume(rt::Stream s, ImageView<uchar4> out, VolumeView v, const Matrix4& view,
                                const kfusion::RaycastParams& p, float3 light, float3 ambient) {
  return launchOverImage(s, out.size, kRayBlock, renderVolumeKernel, out, v, toMat4(view), p, light, ambient);
}

}  // namespace

const KernelTable& table() {
  static const KernelTable t = {
      SLAMPERF_CUDA_VARIANT_NAME,
      probe,
      launchMm2meters,
      launchBilateralFilter,
      launchHalfSample,
      launchDepth2vertex,
      launchVertex2normal,
      launchTrack,
      launchReduce,
      launchInitVolume,
      launchIntegrate,
      launchRaycast,
      launchRenderDepth,
      launchRenderTrack,
      launchRenderVolume,
      launchIcpTrack,
      launchIcpReduceSolve,
      launchIcpTrackReduceSolve,
      icpFrameBlocks,
      launchIcpFrame,
      launchSolveOnce,
  };
  return t;
}

}  // namespace slamperf::cuda::SLAMPERF_CUDA_VARIANT
