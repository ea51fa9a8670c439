// The DNA-SLAM kernels in CUDA: each __global__ finds its pixel and calls kernels/dnaslam/math.h's
// function for it, as the CPU loops do; nothing of the math is restated here. The two reductions
// (scale, normalEquations) come in the methods of DnaReduction (cuda/dnaslam.h says what each is).
// Included by dnaslam_kernels_exact.cu and dnaslam_kernels_fused.cu, which set
// SLAMPERF_CUDA_VARIANT (the namespace) and SLAMPERF_CUDA_VARIANT_NAME.
#include <cooperative_groups.h>
#include <cub/block/block_reduce.cuh>
#include <cub/device/device_reduce.cuh>
#include <cuda_runtime.h>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/iterator/discard_iterator.h>
#include <thrust/iterator/transform_iterator.h>
#include <thrust/reduce.h>
#include <thrust/system/cuda/execution_policy.h>
#include <thrust/system_error.h>
#include <thrust/transform_reduce.h>

#include <cstring>
#include <new>

#include "cuda/dnaslam_launch.h"
#include "cuda/launcher.cuh"
#include "cuda/reduce.cuh"
#include "dnaslam/math.h"

namespace slamperf::cuda::SLAMPERF_CUDA_VARIANT {
namespace {

using namespace slamperf::dnaslam;  // NOLINT: math.h's dna_ functions and structs

// Image kernels: one thread per pixel, warps along x so that rows are read and written coalesced.
const dim3 kImageBlock(32, 8);
constexpr int kReduceWarps = kDnaReduceThreads / 32;

// ---- per-pixel kernels ------------------------------------------------------------------------------

__global__ void preprocessKernel(ImageView<float> intensity, ImageView<float> depth, const uint8_t* rgb,
                                 const uint16_t* depthMm, float minDepth, float maxDepth) {
  unsigned x, y;
  if (!pixel(intensity.size, x, y)) return;
  const int i = int(x + intensity.size.x * y);
  intensity.data[i] = dna_intensity(rgb, i);
  depth.data[i] = dna_depthMetres(depthMm, i, minDepth, maxDepth);
}

__global__ void pyramidKernel(ImageView<float> intensityOut, ImageView<float> depthOut,
                              ImageView<const float> intensityIn, ImageView<const float> depthIn) {
  unsigned x, y;
  if (!pixel(intensityOut.size, x, y)) return;
  intensityOut(x, y) = dna_downsampleIntensity(intensityIn.data, int(intensityIn.size.x), int(x), int(y));
  depthOut(x, y) = dna_downsampleDepth(depthIn.data, int(depthIn.size.x), int(x), int(y));
}

// The gradient image is DNA_GRADIENT_PLANES planes of intensity's size (the intensity gradient, then
// the depth break): a warp writes each plane's row coalesced.
__global__ void gradientsKernel(ImageView<float> gradient, ImageView<const float> intensity,
                                ImageView<const float> depth) {
  unsigned x, y;
  if (!pixel(intensity.size, x, y)) return;
  const int w = int(intensity.size.x), h = int(intensity.size.y);
  dna_storeGradient(gradient.data, w * h, int(x) + w * int(y),
                    dna_gradientPixel(intensity.data, w, h, int(x), int(y)),
                    dna_depthBreakPixel(depth.data, w, h, int(x), int(y)));
}

// The Jacobian image is DNA_JACOBIAN_PLANES planes of the residual's size, written in place by
// dna_residualPixel (entry k of pixel i at k * pixels + i: coalesced across a warp).
__global__ void residualsKernel(ImageView<float4> residual, ImageView<float> jacobian, DnaLevelViews ref,
                                DnaLevelViews cur, DnaCamera k, DnaWarp T, DnaUncertainty u) {
  unsigned x, y;
  if (!pixel(residual.size, x, y)) return;
  const int w = int(residual.size.x), h = int(residual.size.y), i = int(x) + w * int(y);
  residual(x, y) = dna_residualPixel(ref.intensity.data, ref.depth.data, ref.gradient.data, cur.intensity.data,
                                     cur.depth.data, cur.gradient.data, w, h, int(x), int(y), k, T, u,
                                     jacobian.data + i, w * h);
}

__global__ void weightsKernel(ImageView<float> weight, ImageView<const float4> residual, DnaWhitening m) {
  unsigned x, y;
  if (pixel(weight.size, x, y)) weight(x, y) = dna_weightPixel(residual(x, y), m);
}

// ---- the reductions' terms ----------------------------------------------------------------------------
// A Terms type gives pixel i's N float terms (host and device: thrust's functors are both).

struct ScaleTerms {
  static constexpr int N = 4;
  const float4* residual;
  DnaWhitening m;
  __host__ __device__ __forceinline__ void operator()(unsigned i, float (&t)[N]) const {
    const float4 s = dna_scaleTerms(residual[i], m);
    t[0] = s.x, t[1] = s.y, t[2] = s.z, t[3] = s.w;
  }
};

struct NormalTerms {
  static constexpr int N = DNA_NORMAL_TERMS;
  const float4* residual;
  const float* jacobian;  // DNA_JACOBIAN_PLANES planes of `pixels`
  const float* weight;
  unsigned pixels;
  DnaWhitening m;
  __host__ __device__ __forceinline__ void operator()(unsigned i, float (&t)[N]) const {
    dna_normalTerms(residual[i], dna_loadJacobian(jacobian + i, int(pixels)), weight[i], m, t, 1);
  }
};

// This thread's grid stride of pixels, summed in double.
template <class Terms>
__device__ __forceinline__ void accumulate(const Terms& terms, unsigned pixels, double (&sums)[Terms::N]) {
#pragma unroll
  for (int k = 0; k < Terms::N; ++k) sums[k] = 0;
  accumulateGridStride(pixels, sums, [&](double (&s)[Terms::N], unsigned i) {
    float t[Terms::N];
    terms(i, t);
#pragma unroll
    for (int k = 0; k < Terms::N; ++k) s[k] += double(t[k]);
  });
}

// ---- atomic: every pixel adds each of its terms to the totals -----------------------------------------

template <class Terms>
__global__ void __launch_bounds__(kDnaReduceThreads) atomicKernel(Terms terms, unsigned pixels, double* totals) {
  const unsigned i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= pixels) return;
  float t[Terms::N];
  terms(i, t);
#pragma unroll
  for (int k = 0; k < Terms::N; ++k) atomicAdd(&totals[k], double(t[k]));
}

// ---- shuffle: a block's sums by warp shuffles (reduce.cuh), one atomic per block per value --------

template <class Terms>
__device__ __forceinline__ void shuffleReduce(const Terms& terms, unsigned pixels, double* totals) {
  double sums[Terms::N];
  accumulate(terms, pixels, sums);
  __shared__ double warpTotals[kReduceWarps][Terms::N];
  const double total = blockReduce(sums, warpTotals);
  if (threadIdx.x < Terms::N) atomicAdd(&totals[threadIdx.x], total);  // warp 0's lane k holds total k
}

template <class Terms>
__global__ void __launch_bounds__(kDnaReduceThreads) shuffleKernel(Terms terms, unsigned pixels, double* totals) {
  shuffleReduce(terms, pixels, totals);
}

// ---- grid: the same block sums, the partials added in block order by the last block -----------------

template <class Terms>
__device__ __forceinline__ void gridReduceTo(const Terms& terms, unsigned pixels, double* partials, unsigned* ticket,
                                             double* totals) {
  double sums[Terms::N];
  accumulate(terms, pixels, sums);
  __shared__ double result[Terms::N];
  if (gridReduce<kReduceWarps>(sums, partials, ticket, result) && threadIdx.x < Terms::N)
    totals[threadIdx.x] = result[threadIdx.x];
}

template <class Terms>
__global__ void __launch_bounds__(kDnaReduceThreads)
    gridKernel(Terms terms, unsigned pixels, double* partials, unsigned* ticket, double* totals) {
  gridReduceTo(terms, pixels, partials, ticket, totals);
}

// ---- the struct of values that thrust and cub reduce ------------------------------------------------

template <int N>
struct Sums {
  double v[N];
};
template <int N>
struct AddSums {
  __host__ __device__ __forceinline__ Sums<N> operator()(const Sums<N>& a, const Sums<N>& b) const {
    Sums<N> r;
#pragma unroll
    for (int k = 0; k < N; ++k) r.v[k] = a.v[k] + b.v[k];
    return r;
  }
};
template <int N>
Sums<N> zeroSums() {
  Sums<N> z;
  for (int k = 0; k < N; ++k) z.v[k] = 0;
  return z;
}

// ---- cub: cub::BlockReduce in the kernel, cub::DeviceReduce over the block partials -------------------

template <class Terms>
__global__ void __launch_bounds__(kDnaReduceThreads) cubBlockKernel(Terms terms, unsigned pixels,
                                                                     Sums<Terms::N>* partials) {
  using BlockReduce = cub::BlockReduce<Sums<Terms::N>, kDnaReduceThreads>;
  __shared__ typename BlockReduce::TempStorage storage;
  Sums<Terms::N> mine;
  accumulate(terms, pixels, mine.v);
  const Sums<Terms::N> total = BlockReduce(storage).Reduce(mine, AddSums<Terms::N>());
  if (threadIdx.x == 0) partials[blockIdx.x] = total;  // thread 0 holds the block's total
}

// ---- thrust_by_key: the (value x pixel) expansion -----------------------------------------------------

// expansion[k * pixels + i] = pixel i's term k: each value's terms contiguous, one key run per value.
template <class Terms>
__global__ void expandKernel(Terms terms, unsigned pixels, float* expansion) {
  const unsigned i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= pixels) return;
  float t[Terms::N];
  terms(i, t);
#pragma unroll
  for (int k = 0; k < Terms::N; ++k) expansion[size_t(k) * pixels + i] = t[k];
}

// Element e of the expansion is a term of value e / pixels.
struct ValueOf {
  unsigned pixels;
  __host__ __device__ unsigned operator()(unsigned e) const { return e / pixels; }
};
struct ToDouble {
  __host__ __device__ double operator()(float v) const { return double(v); }
};

// Pixel i's terms as a Sums (thrust::transform_reduce's transform).
template <class Terms>
struct PixelSums {
  Terms terms;
  __host__ __device__ Sums<Terms::N> operator()(unsigned i) const {
    float t[Terms::N];
    terms(i, t);
    Sums<Terms::N> s;
#pragma unroll
    for (int k = 0; k < Terms::N; ++k) s.v[k] = double(t[k]);
    return s;
  }
};

// thrust's temporary storage from the arena allocated once (a bump allocator, one per call), so that
// thrust costs no cudaMalloc per call; a request the arena cannot hold gets its own.
class ArenaAllocator {
 public:
  using value_type = char;
  ArenaAllocator(void* arena, size_t bytes) : arena_(static_cast<char*>(arena)), bytes_(bytes) {}
  char* allocate(std::ptrdiff_t n) {
    const size_t start = (used_ + 255) & ~size_t(255);
    if (start + size_t(n) <= bytes_) {
      used_ = start + size_t(n);
      return arena_ + start;
    }
    void* own = nullptr;
    if (cudaMalloc(&own, size_t(n)) != cudaSuccess) throw std::bad_alloc();
    return static_cast<char*>(own);
  }
  void deallocate(char* p, size_t) {
    if (p < arena_ || p >= arena_ + bytes_) cudaFree(p);
  }

 private:
  char* arena_;
  size_t bytes_;
  size_t used_ = 0;
};

// ---- one reduction, by method -----------------------------------------------------------------------

unsigned reduceBlocks(unsigned pixels) {
  const unsigned perBlock = kDnaReduceThreads * kDnaPixelsPerThread;
  const unsigned blocks = (pixels + perBlock - 1) / perBlock;
  return blocks < 1 ? 1 : (blocks > unsigned(kDnaMaxReduceBlocks) ? unsigned(kDnaMaxReduceBlocks) : blocks);
}

template <class Terms>
DnaLaunchResult reduceBy(rt::Stream s, DnaReduction method, const Terms& terms, unsigned pixels,
                         const DnaReduceScratch& scratch, double* hostTotals) {
  constexpr int N = Terms::N;
  const cudaStream_t st = stream(s);
  const size_t totalBytes = sizeof(double) * N;
  try {
    switch (method) {
      case DnaReduction::atomic:
        if (const cudaError_t e = cudaMemsetAsync(scratch.totals, 0, totalBytes, st)) return int(e);
        atomicKernel<<<(pixels + kDnaReduceThreads - 1) / kDnaReduceThreads, kDnaReduceThreads, 0, st>>>(
            terms, pixels, scratch.totals);
        break;
      case DnaReduction::shuffle:
        if (const cudaError_t e = cudaMemsetAsync(scratch.totals, 0, totalBytes, st)) return int(e);
        shuffleKernel<<<reduceBlocks(pixels), kDnaReduceThreads, 0, st>>>(terms, pixels, scratch.totals);
        break;
      case DnaReduction::grid:
        gridKernel<<<reduceBlocks(pixels), kDnaReduceThreads, 0, st>>>(terms, pixels, scratch.partials,
                                                                       scratch.ticket, scratch.totals);
        break;
      case DnaReduction::cub: {
        const unsigned blocks = reduceBlocks(pixels);
        auto* partials = reinterpret_cast<Sums<N>*>(scratch.partials);
        cubBlockKernel<<<blocks, kDnaReduceThreads, 0, st>>>(terms, pixels, partials);
        if (const int e = launched()) return e;
        size_t bytes = scratch.cubTempBytes;
        if (const cudaError_t e =
                cub::DeviceReduce::Reduce(scratch.cubTemp, bytes, partials, reinterpret_cast<Sums<N>*>(scratch.totals),
                                          int(blocks), AddSums<N>(), zeroSums<N>(), st))
          return int(e);
        break;
      }
      case DnaReduction::thrust: {
        ArenaAllocator arena(scratch.thrustArena, kDnaThrustArenaBytes);
        const Sums<N> total =
            thrust::transform_reduce(thrust::cuda::par(arena).on(st), thrust::counting_iterator<unsigned>(0),
                                     thrust::counting_iterator<unsigned>(pixels), PixelSums<Terms>{terms},
                                     zeroSums<N>(), AddSums<N>());
        std::memcpy(hostTotals, total.v, totalBytes);  // transform_reduce returned it to the host
        return launched();
      }
      case DnaReduction::thrustByKey: {
        expandKernel<<<(pixels + kDnaReduceThreads - 1) / kDnaReduceThreads, kDnaReduceThreads, 0, st>>>(
            terms, pixels, scratch.expansion);
        if (const int e = launched()) return e;
        ArenaAllocator arena(scratch.thrustArena, kDnaThrustArenaBytes);
        const auto keys = thrust::make_transform_iterator(thrust::counting_iterator<unsigned>(0), ValueOf{pixels});
        const auto values = thrust::make_transform_iterator(scratch.expansion, ToDouble{});
        thrust::reduce_by_key(thrust::cuda::par(arena).on(st), keys, keys + size_t(N) * pixels, values,
                              thrust::make_discard_iterator(), scratch.totals);
        break;
      }
    }
  } catch (const thrust::system_error& e) {
    return e.code().value() ? e.code().value() : int(cudaErrorUnknown);
  } catch (const std::bad_alloc&) {
    return int(cudaErrorMemoryAllocation);
  }
  if (const int e = launched()) return e;
  return int(cudaMemcpyAsync(hostTotals, scratch.totals, totalBytes, cudaMemcpyDeviceToHost, st));
}

// ---- the device tracker: the same kernels, their arguments read from the state -------------------------
// Every thread of every block reads the flags first and the whole grid returns alike (no kernel
// writes them but trackUpdateKernel, which runs alone between launches), so a skipped reduction
// leaves the totals as they were (0) and never takes grid's ticket.

__device__ __forceinline__ bool trackSkips(const DnaTrackState* state, int reweightStep) {
  return state->levelDone || (reweightStep && state->scale.done);
}

__global__ void trackResidualsKernel(ImageView<float4> residual, ImageView<float> jacobian, DnaLevelViews ref,
                                     DnaLevelViews cur, DnaCamera k, DnaUncertainty u, const DnaTrackState* state) {
  if (trackSkips(state, 0)) return;
  unsigned x, y;
  if (!pixel(residual.size, x, y)) return;
  const int w = int(residual.size.x), h = int(residual.size.y), i = int(x) + w * int(y);
  residual(x, y) = dna_residualPixel(ref.intensity.data, ref.depth.data, ref.gradient.data, cur.intensity.data,
                                     cur.depth.data, cur.gradient.data, w, h, int(x), int(y), k, state->warp, u,
                                     jacobian.data + i, w * h);
}

__global__ void trackWeightsKernel(ImageView<float> weight, ImageView<const float4> residual,
                                   const DnaTrackState* state) {
  if (trackSkips(state, 0)) return;
  unsigned x, y;
  if (pixel(weight.size, x, y)) weight(x, y) = dna_weightPixel(residual(x, y), state->scale.result);
}

template <class Terms>
__global__ void __launch_bounds__(kDnaReduceThreads)
    trackShuffleKernel(Terms terms, const DnaWhitening* m, const DnaTrackState* state, int reweightStep,
                       unsigned pixels, double* totals) {
  if (trackSkips(state, reweightStep)) return;
  terms.m = *m;
  shuffleReduce(terms, pixels, totals);
}

template <class Terms>
__global__ void __launch_bounds__(kDnaReduceThreads)
    trackGridKernel(Terms terms, const DnaWhitening* m, const DnaTrackState* state, int reweightStep,
                    unsigned pixels, double* partials, unsigned* ticket, double* totals) {
  if (trackSkips(state, reweightStep)) return;
  terms.m = *m;
  gridReduceTo(terms, pixels, partials, ticket, totals);
}

// Shuffle adds into the totals: they are 0 here (the state starts so, trackUpdateKernel zeroes
// what it consumes); grid overwrites them.
template <class Terms>
DnaLaunchResult reduceTracked(rt::Stream s, DnaReduction method, const Terms& terms, const DnaWhitening* m,
                              const DnaTrackState* state, int reweightStep, unsigned pixels,
                              const DnaReduceScratch& scratch, double* totals) {
  const cudaStream_t st = stream(s);
  const unsigned blocks = reduceBlocks(pixels);
  if (method == DnaReduction::shuffle)
    trackShuffleKernel<<<blocks, kDnaReduceThreads, 0, st>>>(terms, m, state, reweightStep, pixels, totals);
  else if (method == DnaReduction::grid)
    trackGridKernel<<<blocks, kDnaReduceThreads, 0, st>>>(terms, m, state, reweightStep, pixels, scratch.partials,
                                                          scratch.ticket, totals);
  else
    return int(cudaErrorInvalidValue);
  return launched();
}

template <int N>
__device__ __forceinline__ void zero(double (&v)[N]) {
  for (int k = 0; k < N; ++k) v[k] = 0;
}

// The host loop's steps between kernels (dnaslam/solve.h, the same code), on the state.
__global__ void trackUpdateKernel(DnaTrackState* state, DnaTrackStep step, int level, int endsLevel) {
  if (threadIdx.x != 0 || blockIdx.x != 0) return;
  DnaTrackState& t = *state;
  switch (step) {
    case kTrackSampleScale:
      if (t.levelDone) return;
      startScale(t.scale, t.scaleTotals, t.nu);
      zero(t.scaleTotals);
      return;
    case kTrackScaleStep:
      if (t.levelDone || t.scale.done) return;
      scaleStep(t.scale, t.scaleTotals, t.nu, t.scaleTolerance);
      zero(t.scaleTotals);
      return;
    case kTrackSolve:
      if (!t.levelDone) {
        for (int k = 0; k < DNA_NORMAL_TERMS; ++k) t.last[k] = t.normalTotals[k];
        zero(t.normalTotals);
        bool cholesky = false;
        const double norm = solveAndUpdate(t.last, t.pose, cholesky);
        ++t.solvePath[cholesky ? 0 : 1];
        t.warp = warpOf(t.pose);
        ++t.iterations;
        t.lastLevel = level;
        if (norm < t.convergence) t.levelDone = 1;  // as the host loop's break
        t.scale.done = 0;                           // the next iteration's scale estimate
      }
      if (endsLevel) t.levelDone = t.scale.done = 0;
      return;
  }
}

// ---- the persistent tracker: a frame's whole loop in one cooperative launch ---------------------------
// The loop of TrackRules, as the update kernel runs it, with grid barriers where the launches of the
// device tracker end: one after each reduction's block sums. Every block then adds all the partials
// in the same order and runs the step after the reduction (startScale, scaleStep, solveAndUpdate)
// on its own copy of the state, so every block holds the same bits and takes the same path through
// the loop, as the persistent KinectFusion ICP does (kernels.cuh). The per-pixel loops (residuals,
// weights, the reductions' terms) give each thread the same grid-stride pixels, so a thread reads
// only the residuals and weights it wrote itself and they need no barrier. The partials alternate
// between two halves: a block writes a reduction's only after the previous one's barrier, by which
// every block has finished reading the reduction's before that (the same half).
//
// Timing: block 0's thread 0 reads the global timer at the end of each phase (after the barrier,
// where the phase has one) and adds the time since the previous mark to the phase's kernel, so
// the phases' times add up to the launch's, less its start.

namespace cg = cooperative_groups;

__device__ __forceinline__ unsigned long long globalTimerNs() {
  unsigned long long t;
  asm volatile("mov.u64 %0, %%globaltimer;" : "=l"(t));
  return t;
}

// The partials of `blocks` blocks (N values each, block b's value v at partials[b * N + v]) added
// in an order that depends only on `blocks`: thread g * N + v (g < G) adds value v of blocks g,
// g + G, ..., then threads v < N add the G sums in g order. Every thread of the block must call it;
// the result is in `totals` for every thread after it returns.
template <int N>
__device__ __forceinline__ void combineTrackPartials(const double* partials, unsigned blocks,
                                                     double (&groups)[kDnaReduceThreads], double (&totals)[N]) {
  constexpr int G = kDnaReduceThreads / N < 32 ? kDnaReduceThreads / N : 32;
  const unsigned t = threadIdx.x;
  if (t < unsigned(G * N)) {
    const unsigned v = t % N, g = t / N;
    double sum = 0;
    for (unsigned b = g; b < blocks; b += G) sum += __ldcg(&partials[b * N + v]);
    groups[t] = sum;
  }
  __syncthreads();
  if (t < unsigned(N)) {
    double total = 0;
    for (int g = 0; g < G; ++g) total += groups[g * N + t];
    totals[t] = total;
  }
  __syncthreads();
}

// The grid's sums of terms over `pixels`, into `totals` (shared, for every thread of every block).
template <class Terms>
__device__ __forceinline__ void trackFrameSum(const cg::grid_group& grid, const Terms& terms, unsigned pixels,
                                              double* partials, double (&warpTotals)[kReduceWarps][Terms::N],
                                              double (&groups)[kDnaReduceThreads], double (&totals)[Terms::N]) {
  constexpr int N = Terms::N;
  double sums[N];
  accumulate(terms, pixels, sums);
  const double blockTotal = blockReduce(sums, warpTotals);
  if (threadIdx.x < unsigned(N)) partials[blockIdx.x * N + threadIdx.x] = blockTotal;  // warp 0's lanes
  grid.sync();
  combineTrackPartials(partials, gridDim.x, groups, totals);
}

__global__ void __launch_bounds__(kDnaReduceThreads) trackFrameKernel(DnaTrackFrameArgs a, DnaTrackState* state) {
  // This block's copy, as raw storage: DnaTrackState's members have default initialisers, which
  // shared memory does not run (the copy from the state below sets every byte).
  __shared__ alignas(DnaTrackState) unsigned char stateBytes[sizeof(DnaTrackState)];
  DnaTrackState& s = *reinterpret_cast<DnaTrackState*>(stateBytes);
  __shared__ double scaleWarps[kReduceWarps][4], normalWarps[kReduceWarps][DNA_NORMAL_TERMS];
  __shared__ double groups[kDnaReduceThreads];
  __shared__ double scaleTotals[4], normalTotals[DNA_NORMAL_TERMS];
  const cg::grid_group grid = cg::this_grid();
  const bool lead = threadIdx.x == 0, clock = lead && blockIdx.x == 0;
  if (lead) s = *state;
  __syncthreads();
  unsigned long long last = clock ? globalTimerNs() : 0;
  auto mark = [&](int kernel) {
    if (!clock) return;
    const unsigned long long now = globalTimerNs();
    s.phaseNs[kernel] += now - last;
    ++s.phaseCalls[kernel];
    last = now;
  };
  unsigned half = 0;
  auto nextPartials = [&] {
    double* p = a.partials + size_t(half) * a.blocks * DNA_NORMAL_TERMS;
    half ^= 1;
    return p;
  };
  const unsigned first = blockIdx.x * blockDim.x + threadIdx.x, stride = gridDim.x * blockDim.x;
  for (int l = a.levels - 1; l >= 0; --l) {
    const DnaTrackFrameLevel& level = a.level[l];
    const int w = int(level.residual.size.x), h = int(level.residual.size.y);
    const unsigned pixels = unsigned(w) * unsigned(h);
    const float4* residual = level.residual.data;
    for (int i = 0; i < level.iterations; ++i) {
      for (unsigned p = first; p < pixels; p += stride)
        level.residual.data[p] = dna_residualPixel(
            level.reference.intensity.data, level.reference.depth.data, level.reference.gradient.data,
            level.current.intensity.data, level.current.depth.data, level.current.gradient.data, w, h,
            int(p % unsigned(w)), int(p / unsigned(w)), level.camera, s.warp, a.uncertainty,
            level.jacobian.data + p, int(pixels));
      mark(kResiduals);
      if (i == 0 || !a.reweighted) {
        trackFrameSum(grid, ScaleTerms{residual, s.sample}, pixels, nextPartials(), scaleWarps, groups, scaleTotals);
        if (lead) startScale(s.scale, scaleTotals, s.nu);
        __syncthreads();
        mark(kScale);
      }
      if (a.reweighted)
        for (int k = 0; k < a.scaleIterations && !s.scale.done; ++k) {
          trackFrameSum(grid, ScaleTerms{residual, s.scale.next}, pixels, nextPartials(), scaleWarps, groups,
                        scaleTotals);
          if (lead) scaleStep(s.scale, scaleTotals, s.nu, s.scaleTolerance);
          __syncthreads();
          mark(kScale);
        }
      for (unsigned p = first; p < pixels; p += stride)
        level.weight.data[p] = dna_weightPixel(residual[p], s.scale.result);
      mark(kWeights);
      trackFrameSum(grid, NormalTerms{residual, level.jacobian.data, level.weight.data, pixels, s.scale.result},
                    pixels, nextPartials(), normalWarps, groups, normalTotals);
      mark(kNormalEquations);
      if (lead) {
        for (int k = 0; k < DNA_NORMAL_TERMS; ++k) s.last[k] = normalTotals[k];
        bool cholesky = false;
        const double norm = solveAndUpdate(s.last, s.pose, cholesky);
        ++s.solvePath[cholesky ? 0 : 1];
        s.warp = warpOf(s.pose);
        ++s.iterations;
        s.lastLevel = l;
        s.levelDone = norm < s.convergence ? 1 : 0;
        s.scale.done = 0;
      }
      __syncthreads();
      mark(kSolve);
      if (s.levelDone) break;
    }
    __syncthreads();  // every thread has read levelDone
    if (lead) s.levelDone = s.scale.done = 0;
    __syncthreads();
  }
  if (clock) *state = s;
}

// ---- launch functions ---------------------------------------------------------------------------------

DnaLaunchResult probe() {
  cudaFuncAttributes attributes;
  return int(cudaFuncGetAttributes(&attributes, residualsKernel));
}

DnaLaunchResult cubTempBytes(size_t& bytes) {
  size_t normal = 0, scale = 0;
  auto* none30 = static_cast<Sums<DNA_NORMAL_TERMS>*>(nullptr);
  auto* none4 = static_cast<Sums<4>*>(nullptr);
  if (const cudaError_t e = cub::DeviceReduce::Reduce(nullptr, normal, none30, none30, kDnaMaxReduceBlocks,
                                                      AddSums<DNA_NORMAL_TERMS>(), zeroSums<DNA_NORMAL_TERMS>()))
    return int(e);
  if (const cudaError_t e =
          cub::DeviceReduce::Reduce(nullptr, scale, none4, none4, kDnaMaxReduceBlocks, AddSums<4>(), zeroSums<4>()))
    return int(e);
  bytes = normal > scale ? normal : scale;
  return 0;
}

DnaLaunchResult launchPreprocess(rt::Stream s, ImageView<float> intensity, ImageView<float> depth, const uint8_t* rgb,
                                 const uint16_t* depthMm, float minDepth, float maxDepth) {
  return launchOverImage(s, intensity.size, kImageBlock, preprocessKernel, intensity, depth, rgb, depthMm, minDepth,
                         maxDepth);
}

DnaLaunchResult launchPyramid(rt::Stream s, ImageView<float> intensityOut, ImageView<float> depthOut,
                              ImageView<const float> intensityIn, ImageView<const float> depthIn) {
  return launchOverImage(s, intensityOut.size, kImageBlock, pyramidKernel, intensityOut, depthOut, intensityIn,
                         depthIn);
}

DnaLaunchResult launchGradients(rt::Stream s, ImageView<float> gradient, ImageView<const float> intensity,
                                ImageView<const float> depth) {
  return launchOverImage(s, intensity.size, kImageBlock, gradientsKernel, gradient, intensity, depth);
}

DnaLaunchResult launchResiduals(rt::Stream s, ImageView<float4> residual, ImageView<float> jacobian,
                                const DnaLevelViews& reference, const DnaLevelViews& current, const DnaCamera& camera,
                                const DnaWarp& warp, const DnaUncertainty& uncertainty) {
  return launchOverImage(s, residual.size, kImageBlock, residualsKernel, residual, jacobian, reference, current,
                         camera, warp, uncertainty);
}

DnaLaunchResult launchWeights(rt::Stream s, ImageView<float> weight, ImageView<const float4> residual,
                              const DnaWhitening& whitening) {
  return launchOverImage(s, weight.size, kImageBlock, weightsKernel, weight, residual, whitening);
}

DnaLaunchResult launchScale(rt::Stream s, DnaReduction method, ImageView<const float4> residual,
                            const DnaWhitening& whitening, const DnaReduceScratch& scratch, double* hostTotals) {
  return reduceBy(s, method, ScaleTerms{residual.data, whitening}, residual.size.x * residual.size.y, scratch,
                  hostTotals);
}

DnaLaunchResult launchNormalEquations(rt::Stream s, DnaReduction method, ImageView<const float4> residual,
                                      ImageView<const float> jacobian, ImageView<const float> weight,
                                      const DnaWhitening& whitening, const DnaReduceScratch& scratch,
                                      double* hostTotals) {
  const unsigned pixels = residual.size.x * residual.size.y;
  return reduceBy(s, method, NormalTerms{residual.data, jacobian.data, weight.data, pixels, whitening}, pixels,
                  scratch, hostTotals);
}

DnaLaunchResult launchTrackResiduals(rt::Stream s, ImageView<float4> residual, ImageView<float> jacobian,
                                     const DnaLevelViews& reference, const DnaLevelViews& current,
                                     const DnaCamera& camera, const DnaUncertainty& uncertainty,
                                     const DnaTrackState* state) {
  return launchOverImage(s, residual.size, kImageBlock, trackResidualsKernel, residual, jacobian, reference, current,
                         camera, uncertainty, state);
}

DnaLaunchResult launchTrackWeights(rt::Stream s, ImageView<float> weight, ImageView<const float4> residual,
                                   const DnaTrackState* state) {
  return launchOverImage(s, weight.size, kImageBlock, trackWeightsKernel, weight, residual, state);
}

DnaLaunchResult launchTrackScale(rt::Stream s, DnaReduction method, ImageView<const float4> residual,
                                 const DnaWhitening* whitening, int reweightStep, DnaTrackState* state,
                                 const DnaReduceScratch& scratch) {
  // The whitening is read on the device (terms.m is replaced there).
  return reduceTracked(s, method, ScaleTerms{residual.data, DnaWhitening{}}, whitening, state, reweightStep,
                       residual.size.x * residual.size.y, scratch, state->scaleTotals);
}

DnaLaunchResult launchTrackNormalEquations(rt::Stream s, DnaReduction method, ImageView<const float4> residual,
                                           ImageView<const float> jacobian, ImageView<const float> weight,
                                           DnaTrackState* state, const DnaReduceScratch& scratch) {
  const unsigned pixels = residual.size.x * residual.size.y;
  return reduceTracked(s, method, NormalTerms{residual.data, jacobian.data, weight.data, pixels, DnaWhitening{}},
                       &state->scale.result, state, 0, pixels, scratch, state->normalTotals);
}

DnaLaunchResult launchTrackUpdate(rt::Stream s, DnaTrackState* state, DnaTrackStep step, int level, int endsLevel) {
  trackUpdateKernel<<<1, 32, 0, stream(s)>>>(state, step, level, endsLevel);
  return launched();
}

DnaLaunchResult trackFrameBlocks(unsigned largestPixels, unsigned& blocks) {
  return cooperativeBlocks(trackFrameKernel, kDnaReduceThreads, largestPixels, blocks);
}

DnaLaunchResult launchTrackFrame(rt::Stream s, const DnaTrackFrameArgs& args, DnaTrackState* state) {
  DnaTrackFrameArgs a = args;
  void* parameters[] = {&a, &state};
  return int(cudaLaunchCooperativeKernel(reinterpret_cast<const void*>(trackFrameKernel), dim3(a.blocks),
                                         dim3(kDnaReduceThreads), parameters, 0, stream(s)));
}

}  // namespace

const DnaKernelTable& dnaslamTable() {
  static const DnaKernelTable t = {
      SLAMPERF_CUDA_VARIANT_NAME, probe,          cubTempBytes, launchPreprocess, launchPyramid, launchGradients,
      launchResiduals,            launchWeights, launchScale,  launchNormalEquations,
      launchTrackResiduals,       launchTrackWeights, launchTrackScale, launchTrackNormalEquations,
      launchTrackUpdate,          trackFrameBlocks,   launchTrackFrame,
  };
  return t;
}

}  // namespace slamperf::cuda::SLAMPERF_CUDA_VARIANT
