// cuda/reduce.cuh run on given values, for the tests of the shared reduction at value counts other
// than KinectFusion's 32 (test_cuda_reduce.cpp). No CUDA types: test files are C++.
#pragma once

#include <vector>

namespace slamperf::cuda::reduceprobe {

struct GridSum {
  std::vector<double> totals;
  unsigned ticketAfter = 0;     // the ticket counter after the launch: the last block resets it to 0
  bool partialsInside = false;  // no block wrote past its N partials
};

// gridReduce<8>'s totals of `values` (element e's value i at e * n + i), n values per thread (n is
// 1, 2, 27 or 32), over `blocks` blocks of 256 threads. A CUDA error throws slamperf::Error.
GridSum gridSum(int n, const std::vector<double>& values, unsigned blocks);

// gridReduce<8>'s Max of `values` over `blocks` blocks, every thread starting from -infinity.
double gridMax(const std::vector<float>& values, unsigned blocks);

}  // namespace slamperf::cuda::reduceprobe
