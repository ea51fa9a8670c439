// How the serial backend runs a loop's outer iterations: one after another. Every set's CPU
// kernels take a Loop (see OpenMPLoop for the parallel one), so cpp and openmp share their code.
#pragma once

namespace slamperf {

struct SerialLoop {
  template <class F>
  void forEach(int n, F&& f) const {
    for (int i = 0; i < n; ++i) f(i);
  }
};

}  // namespace slamperf
