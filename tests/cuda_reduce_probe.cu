// The kernels behind cuda_reduce_probe.h: a grid-stride sum of N values per element, and a maximum.
#include <cuda_runtime.h>

#include <cstring>
#include <string>

#include "common/error.h"
#include "cuda/reduce.cuh"
#include "cuda_reduce_probe.h"

namespace slamperf::cuda::reduceprobe {
namespace {

constexpr int kWarps = 8;
constexpr unsigned kGuardWords = 64;  // after the partials: must stay as written

void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) throw Error(std::string("reduce probe: ") + what + ": " + cudaGetErrorString(e));
}

template <int N>
struct Elements {
  const double* values;
  __device__ void operator()(double (&sums)[N], unsigned e) const {
    for (int i = 0; i < N; ++i) sums[i] += values[size_t(e) * N + i];
  }
};

template <int N>
__global__ void __launch_bounds__(kWarps * 32)
    sumKernel(const double* values, unsigned count, double* partials, unsigned* ticket, double* result) {
  double sums[N];
  for (int i = 0; i < N; ++i) sums[i] = 0;
  accumulateGridStride(count, sums, Elements<N>{values});
  __shared__ double totals[N];
  if (gridReduce<kWarps>(sums, partials, ticket, totals) && threadIdx.x < N)
    result[threadIdx.x] = totals[threadIdx.x];
}

struct Samples {
  const float* values;
  __device__ void operator()(double (&deepest)[1], unsigned i) const {
    deepest[0] = fmax(deepest[0], double(values[i]));
  }
};

__global__ void __launch_bounds__(kWarps * 32)
    maxKernel(const float* values, unsigned count, double* partials, unsigned* ticket, double* result) {
  double deepest[1] = {Max::identity<double>()};
  accumulateGridStride(count, deepest, Samples{values});
  __shared__ double total[1];
  if (gridReduce<kWarps>(deepest, partials, ticket, total, Max{}) && threadIdx.x == 0) *result = total[0];
}

// Device memory for one launch, freed when it goes.
struct DeviceBytes {
  void* p = nullptr;
  explicit DeviceBytes(size_t bytes) { check(cudaMalloc(&p, bytes < 1 ? 1 : bytes), "cudaMalloc"); }
  ~DeviceBytes() { cudaFree(p); }
  template <class T>
  T* as() const {
    return static_cast<T*>(p);
  }
};

template <int N>
GridSum sumOf(const std::vector<double>& values, unsigned blocks) {
  const unsigned count = unsigned(values.size() / N);
  const size_t partialWords = size_t(blocks) * N + kGuardWords;
  DeviceBytes in(sizeof(double) * values.size()), partials(sizeof(double) * partialWords), ticket(sizeof(unsigned)),
      result(sizeof(double) * N);
  check(cudaMemcpy(in.p, values.data(), sizeof(double) * values.size(), cudaMemcpyHostToDevice), "copy in");
  check(cudaMemset(partials.p, 0xA5, sizeof(double) * partialWords), "cudaMemset");
  check(cudaMemset(ticket.p, 0, sizeof(unsigned)), "cudaMemset");
  sumKernel<N><<<blocks, kWarps * 32>>>(in.as<double>(), count, partials.as<double>(), ticket.as<unsigned>(),
                                        result.as<double>());
  check(cudaGetLastError(), "launch");
  check(cudaDeviceSynchronize(), "sumKernel");
  GridSum out;
  out.totals.resize(N);
  check(cudaMemcpy(out.totals.data(), result.p, sizeof(double) * N, cudaMemcpyDeviceToHost), "copy out");
  check(cudaMemcpy(&out.ticketAfter, ticket.p, sizeof(unsigned), cudaMemcpyDeviceToHost), "copy out");
  std::vector<unsigned char> guard(sizeof(double) * kGuardWords);
  check(cudaMemcpy(guard.data(), partials.as<double>() + size_t(blocks) * N, guard.size(), cudaMemcpyDeviceToHost),
        "copy out");
  out.partialsInside = true;
  for (unsigned char b : guard) out.partialsInside = out.partialsInside && b == 0xA5;
  return out;
}

}  // namespace

GridSum gridSum(int n, const std::vector<double>& values, unsigned blocks) {
  switch (n) {
    case 1: return sumOf<1>(values, blocks);
    case 2: return sumOf<2>(values, blocks);
    case 27: return sumOf<27>(values, blocks);
    case 32: return sumOf<32>(values, blocks);
  }
  throw Error("reduce probe: " + std::to_string(n) + " values (1, 2, 27 or 32)");
}

double gridMax(const std::vector<float>& values, unsigned blocks) {
  DeviceBytes in(sizeof(float) * values.size()), partials(sizeof(double) * blocks), ticket(sizeof(unsigned)),
      result(sizeof(double));
  check(cudaMemcpy(in.p, values.data(), sizeof(float) * values.size(), cudaMemcpyHostToDevice), "copy in");
  check(cudaMemset(ticket.p, 0, sizeof(unsigned)), "cudaMemset");
  maxKernel<<<blocks, kWarps * 32>>>(in.as<float>(), unsigned(values.size()), partials.as<double>(),
                                     ticket.as<unsigned>(), result.as<double>());
  check(cudaGetLastError(), "launch");
  check(cudaDeviceSynchronize(), "maxKernel");
  double deepest = 0;
  check(cudaMemcpy(&deepest, result.p, sizeof deepest, cudaMemcpyDeviceToHost), "copy out");
  return deepest;
}

}  // namespace slamperf::cuda::reduceprobe
