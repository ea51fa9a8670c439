// What the launch functions of a kernel set's table (cuda/launch.h for KinectFusion) share: the
// stream as CUDA's type, the launch's error as the int the table returns, and the launch of a
// kernel with a thread per pixel of an image or per element of a count.
#pragma once

#include <cuda_runtime.h>

#include <utility>

#include "cuda/runtime.h"

namespace slamperf::cuda {

inline cudaStream_t stream(rt::Stream s) { return static_cast<cudaStream_t>(s); }

// The last launch's cudaError_t, as a launch function returns it (0: success).
inline int launched() { return int(cudaGetLastError()); }

inline bool isEmpty(uint2 size) { return size.x == 0 || size.y == 0; }

// Enough blocks of `block` threads to cover an image of `size`, a thread per pixel.
inline dim3 gridFor(uint2 size, dim3 block) {
  return dim3((size.x + block.x - 1) / block.x, (size.y + block.y - 1) / block.y);
}

// This thread's pixel of a gridFor(size, ...) launch; false for threads past the image's edge.
__device__ __forceinline__ bool pixel(uint2 size, unsigned& x, unsigned& y) {
  x = blockIdx.x * blockDim.x + threadIdx.x;
  y = blockIdx.y * blockDim.y + threadIdx.y;
  return x < size.x && y < size.y;
}

// Launches kernel(args...) on `s` with a thread per pixel of an image of `size`, in blocks of
// `block`; nothing for an empty image (a grid of no blocks is a launch error). Returns launched().
template <class... Params, class... Args>
int launchOverImage(rt::Stream s, uint2 size, dim3 block, void (*kernel)(Params...), Args&&... args) {
  if (isEmpty(size)) return 0;
  kernel<<<gridFor(size, block), block, 0, stream(s)>>>(std::forward<Args>(args)...);
  return launched();
}

// Launches kernel(args...) on `s` with a thread per element of `count`, in blocks of `threads`;
// nothing for none. Returns launched().
template <class... Params, class... Args>
int launchOverCount(rt::Stream s, unsigned count, unsigned threads, void (*kernel)(Params...), Args&&... args) {
  if (count == 0) return 0;
  kernel<<<(count + threads - 1) / threads, threads, 0, stream(s)>>>(std::forward<Args>(args)...);
  return launched();
}

// The grid of a cooperative launch of `kernel` in blocks of `threads`, over `items` elements a
// thread each: a block per multiprocessor, or fewer when the items fill fewer (every block adds
// every block's partial sums, so fewer, larger blocks keep that short). 0, or the cudaError_t:
// cudaErrorCooperativeLaunchTooLarge when the device cannot launch it cooperatively.
template <class Kernel>
int cooperativeBlocks(Kernel kernel, int threads, unsigned items, unsigned& blocks) {
  int device = 0, multiprocessors = 0, cooperative = 0, perMultiprocessor = 0;
  if (const cudaError_t e = cudaGetDevice(&device)) return int(e);
  if (const cudaError_t e = cudaDeviceGetAttribute(&multiprocessors, cudaDevAttrMultiProcessorCount, device))
    return int(e);
  if (const cudaError_t e = cudaDeviceGetAttribute(&cooperative, cudaDevAttrCooperativeLaunch, device))
    return int(e);
  if (const cudaError_t e = cudaOccupancyMaxActiveBlocksPerMultiprocessor(&perMultiprocessor, kernel, threads, 0))
    return int(e);
  if (!cooperative || perMultiprocessor < 1) return int(cudaErrorCooperativeLaunchTooLarge);
  const unsigned needed = (items + unsigned(threads) - 1) / unsigned(threads);
  blocks = needed < unsigned(multiprocessors) ? (needed < 1 ? 1 : needed) : unsigned(multiprocessors);
  return 0;
}

}  // namespace slamperf::cuda
