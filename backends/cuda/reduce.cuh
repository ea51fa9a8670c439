// Reductions inside CUDA kernels, for any kernel set: each thread holds N values of type T, and they
// are combined by Op (Sum or Max) over a warp (shuffles), a block (shared memory) and the grid
// (the last block to finish, found with a ticket counter; or, in a cooperative kernel, every block
// after a grid barrier). The order of every combination depends only on the launch shape and the
// number of elements, so a reduction gives the same bits on every run.
//
// Blocks are one-dimensional, of Warps * 32 threads; N is at most 32 (a value per lane).
#pragma once

#include <cuda_runtime.h>
#include <math_constants.h>

namespace slamperf::cuda {

struct Sum {
  template <class T>
  static __device__ __forceinline__ T identity() {
    return T(0);
  }
  template <class T>
  __device__ __forceinline__ T operator()(T a, T b) const {
    return a + b;
  }
};

struct Max {
  template <class T>
  static __device__ __forceinline__ T identity() {
    return -T(CUDART_INF);
  }
  template <class T>
  __device__ __forceinline__ T operator()(T a, T b) const {
    return fmax(a, b);  // NaN is ignored: fmax returns the other operand
  }
};

namespace reduce_detail {

__host__ __device__ constexpr int powerOfTwoAtLeast(int n) { return n <= 1 ? 1 : 2 * powerOfTwoAtLeast((n + 1) / 2); }

// One transposing step over `2 Half` values: a lane with bit Half set keeps values [Half, 2 Half),
// the others keep [0, Half), and each adds its partner's (lane ^ Half) copy of what it keeps; the
// kept values end in s[0, Half). Half shuffles instead of 2 Half.
template <int Half, class T, class Op>
__device__ __forceinline__ void foldHalf(T* s, unsigned lane, Op op) {
  const bool upper = (lane & Half) != 0;
#pragma unroll
  for (int j = 0; j < Half; ++j) {
    const T send = upper ? s[j] : s[j + Half];
    const T keep = upper ? s[j + Half] : s[j];
    s[j] = op(keep, __shfl_xor_sync(0xffffffffu, send, Half));
  }
}

// Steps Half = P / 2, P / 4, ..., 1 over P values (a power of two): lane i ends with value i % P's
// total over the P lanes that share its other bits, in s[0].
template <int P, class T, class Op>
__device__ __forceinline__ void foldValues(T* s, unsigned lane, Op op) {
  if constexpr (P > 1) {
    foldHalf<P / 2>(s, lane, op);
    foldValues<P / 2>(s, lane, op);
  }
}

// Lane i's total of value i % P over the whole warp: the values folded (P - 1 shuffles), then one
// shuffle for each lane bit from log2(P) up (none for P = 32).
template <int P, class T, class Op>
__device__ __forceinline__ T warpTotal(T* s, unsigned lane, Op op) {
  foldValues<P>(s, lane, op);
  T total = s[0];
#pragma unroll
  for (int offset = P; offset < 32; offset *= 2) total = op(total, __shfl_xor_sync(0xffffffffu, total, offset));
  return total;
}

}  // namespace reduce_detail

// The warp's totals: lane i < N returns the total of value i over the warp's lanes (lanes >= N
// return no total). Every lane must call it; `values` is overwritten.
template <int N, class T, class Op = Sum>
__device__ __forceinline__ T warpReduce(T (&values)[N], Op op = {}) {
  static_assert(N >= 1 && N <= 32, "a value per lane");
  constexpr int P = reduce_detail::powerOfTwoAtLeast(N);
  const unsigned lane = threadIdx.x % 32;
  if constexpr (P == N) {
    return reduce_detail::warpTotal<P>(values, lane, op);
  } else {
    T padded[P];
#pragma unroll
    for (int j = 0; j < P; ++j) padded[j] = j < N ? values[j] : Op::template identity<T>();
    return reduce_detail::warpTotal<P>(padded, lane, op);
  }
}

// The block's totals: lane i < N of warp 0 returns the total of value i over the block's threads
// (the warps' totals in warp order); other threads return no total. Every thread of the block must
// call it; `values` is overwritten, `warpTotals` is shared memory.
template <int Warps, int N, class T, class Op = Sum>
__device__ T blockReduce(T (&values)[N], T (&warpTotals)[Warps][N], Op op = {}) {
  const unsigned lane = threadIdx.x % 32, warp = threadIdx.x / 32;
  const T mine = warpReduce(values, op);
  if (lane < N) warpTotals[warp][lane] = mine;
  __syncthreads();
  T total = Op::template identity<T>();
  if (warp == 0 && lane < N)
    for (int w = 0; w < Warps; ++w) total = op(total, warpTotals[w][lane]);
  return total;
}

// The blocks' totals (`blocks` of them, N values each: block b's value i at partials[b * N + i])
// combined in an order that depends only on `blocks`: warp w combines blocks w, w + Warps, ...,
// warp 0 then the warps' results. Lane i < N of warp 0 returns total i. Every thread of the block
// must call it, after a barrier that follows the last use of warpTotals; __ldcg reads the partials
// from L2, never from a stale L1 line.
template <int Warps, int N, class T, class Op = Sum>
__device__ T combinePartials(const T* partials, unsigned blocks, T (&warpTotals)[Warps][N], Op op = {}) {
  const unsigned lane = threadIdx.x % 32, warp = threadIdx.x / 32;
  if (lane < N) {
    T combined = Op::template identity<T>();
    for (unsigned b = warp; b < blocks; b += Warps) combined = op(combined, __ldcg(&partials[b * N + lane]));
    warpTotals[warp][lane] = combined;
  }
  __syncthreads();
  T total = Op::template identity<T>();
  if (warp == 0 && lane < N)
    for (int w = 0; w < Warps; ++w) total = op(total, warpTotals[w][lane]);
  return total;
}

// Adds this thread's elements to `values`: add(values, i) for i = its index in the grid, then on by
// the grid's thread count, while i < count.
template <int N, class T, class Add>
__device__ __forceinline__ void accumulateGridStride(unsigned count, T (&values)[N], const Add& add) {
  for (unsigned i = blockIdx.x * blockDim.x + threadIdx.x; i < count; i += gridDim.x * blockDim.x) add(values, i);
}

// Reduces every thread's `values` over the grid. Each block's totals go to partials[block * N ...];
// the last block to take a ticket combines them (combinePartials' order) into `totals` (shared
// memory) and returns true, the others return false. A grid of one block puts its totals there
// directly. Every thread of every block must call it; `values` is overwritten. *ticket must be 0
// at the launch; the last block sets it to 0 again for the next one.
template <int Warps, int N, class T, class Op = Sum>
__device__ bool gridReduce(T (&values)[N], T* partials, unsigned* ticket, T (&totals)[N], Op op = {}) {
  __shared__ T warpTotals[Warps][N];
  __shared__ bool isLast;
  const unsigned lane = threadIdx.x % 32, warp = threadIdx.x / 32;
  const T blockTotal = blockReduce(values, warpTotals, op);
  if (warp == 0) {
    if (gridDim.x == 1) {
      if (lane < N) totals[lane] = blockTotal;
    } else {
      if (lane < N) partials[blockIdx.x * N + lane] = blockTotal;
      __syncwarp();
      if (lane == 0) {
        __threadfence();  // release: the warp's partials before the ticket
        const unsigned taken = atomicAdd(ticket, 1u);
        __threadfence();  // acquire: the other blocks' partials after their tickets
        isLast = taken == gridDim.x - 1;
      }
    }
  }
  __syncthreads();
  if (gridDim.x == 1) return true;
  if (!isLast) return false;
  const T total = combinePartials(partials, gridDim.x, warpTotals, op);
  if (warp == 0) {
    if (lane < N) totals[lane] = total;
    if (lane == 0) *ticket = 0;  // every other block has taken its ticket: ready for the next launch
  }
  __syncthreads();
  return true;
}

}  // namespace slamperf::cuda
