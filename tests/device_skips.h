// What the GPU backends' tests share: skipping, with the backend's own reason, where no device is
// present, and setting an environment variable the backends read for the life of a scope.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "cuda/kfusion.h"    // cuda::status
#include "opencl/runtime.h"  // opencl::enumerate

namespace slamperf::testkit {

inline bool haveOpenclDevice() { return !opencl::enumerate().devices.empty(); }

// Sets an environment variable for the life of the object, then restores it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) previous_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (previous_.empty()) {
      unsetenv(name_);
    } else {
      setenv(name_, previous_.c_str(), 1);
    }
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::string previous_;
};

}  // namespace slamperf::testkit

#define SKIP_WITHOUT_CUDA_DEVICE()                                                \
  do {                                                                               \
    const ::slamperf::BackendStatus cudaStatus_ = ::slamperf::cuda::status();        \
    if (!cudaStatus_.available) GTEST_SKIP() << cudaStatus_.detail;                  \
  } while (0)

#define SKIP_WITHOUT_OPENCL_DEVICE()                                                                       \
  do {                                                                                                     \
    if (!::slamperf::testkit::haveOpenclDevice())                                                          \
      GTEST_SKIP() << "no OpenCL device: " << ::slamperf::opencl::enumerate().problem;                     \
  } while (0)
