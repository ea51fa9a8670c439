// The fixture of the kernel sets' argument-check tests (tests/test_<set>_checks.cpp): a set's
// Kernels on the backend under test, images filled with a byte, and the two expectations every
// such test makes: a refused call throws Error with exactly the given message and leaves its
// output untouched; a call that just fits runs.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "registry.h"
#include "testing/fixtures.h"

namespace slamperf::testkit {

template <class SetKernelsType>
class ChecksTest : public BackendTest {
 protected:
  // The parameters the kernels are made with (by default the set's backend parameters' defaults).
  virtual ParamSet params() const { return ParamSet(backendParamSpecs(kernelSet())); }
  void SetUp() override {
    BackendTest::SetUp();
    if (IsSkipped()) return;
    kernels_ = makeKernels<SetKernelsType>(kernelSet(), GetParam(), params());
  }

  // An image of `size` whose every byte is `fill`.
  template <class T>
  DeviceImage<T> filled(uint2 size, unsigned char fill = 0x5A) {
    DeviceImage<T> image(kernels_->device(), size);
    image.buffer().write(std::vector<unsigned char>(image.buffer().bytes(), fill).data());
    return image;
  }

  // Expects call() to throw Error with exactly `message` and to leave `out` (all 0x5A) as it was.
  template <class T>
  void expectRefused(const std::string& message, const DeviceImage<T>& out, const std::function<void()>& call) {
    SCOPED_TRACE(message);
    try {
      call();
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), message);
    }
    kernels_->device().synchronize();
    std::vector<unsigned char> bytes(out.buffer().bytes());
    out.buffer().read(bytes.data());
    EXPECT_EQ(bytes, std::vector<unsigned char>(bytes.size(), 0x5A)) << "the refused call wrote its output";
  }

  // Runs a call that fits; it must not throw.
  void expectRuns(const char* what, const std::function<void()>& call) {
    SCOPED_TRACE(what);
    EXPECT_NO_THROW(call());
    kernels_->device().synchronize();
  }

  std::unique_ptr<SetKernelsType> kernels_;
};

}  // namespace slamperf::testkit
