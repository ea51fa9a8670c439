// The particle filter's kernel suite, for any backend: each kernel on fresh random inputs
// (testing/pfslam_inputs.h) into poisoned outputs, compared with a plain host loop over its
// function in kernels/pfslam/math.h (or map.h) bit for bit, the estimate's sums within
// kSumTolerance of a plain double sum (exactly cpp's bits on the CPU backends).
//
// The tests are defined once (test_pfslam_kernels.cpp); a backend's test file instantiates them:
//   INSTANTIATE_TEST_SUITE_P(OpenCL, PfSlamKernels, ::testing::Values("opencl"), pfslam::kernelSuiteName);
// A parameter is a backend's name, optionally with backend parameters after it:
// "openmp,openmp.threads=3,openmp.schedule=static". A backend that cannot run here is skipped,
// saying why.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "pfslam/kernels.h"
#include "testing/fixtures.h"

namespace slamperf::pfslam {

class PfSlamKernels : public testkit::Seeded<testkit::BackendTest> {
 protected:
  std::string kernelSet() const override { return "pfslam"; }
  // The backend's name: the parameter up to its first comma.
  std::string backend() const;
  void SetUp() override;

  // The estimate's sums on a device backend: within this fraction of the sum of the terms'
  // magnitudes of a plain double sum (its own exp and summation order).
  static constexpr double kSumTolerance = 1e-9;

  std::unique_ptr<Kernels> kernels_;
};

// The instance name of a parameter: its characters other than letters and digits as '_'.
std::string kernelSuiteName(const ::testing::TestParamInfo<std::string>& info);

}  // namespace slamperf::pfslam
