// The DNA-SLAM kernel set on OpenCL. The program is kernels/common/portable.h, kernels/dnaslam/math.h,
// cl/reduce.cl and cl/dnaslam.cl, so each pixel is computed by the same math.h functions as on the
// CPU backends; each method here sets its kernel's arguments and enqueues it. Only scale() and
// normalEquations() wait for the device: they read their work-groups' partial sums and add them
// here, in order.
#include "opencl/dnaslam.h"

#include <algorithm>
#include <array>
#include <vector>

#include "opencl/runtime.h"

namespace slamperf::opencl {
namespace {

using dnaslam::DnaCamera;
using dnaslam::DnaUncertainty;
using dnaslam::DnaWarp;
using dnaslam::DnaWhitening;
using dnaslam::LevelImages;
using dnaslam::NormalEquations;
using dnaslam::ScaleSums;

// Kernel arguments cross as they are: structs of 4-byte scalars, laid out alike by C++ and OpenCL C.
static_assert(sizeof(DnaCamera) == 16 && sizeof(DnaWarp) == 48 && sizeof(DnaUncertainty) == 20 &&
                  sizeof(DnaWhitening) == 16,
              "dnaslam.cl reads math.h's structs with the host's layout");

constexpr size_t kScaleTerms = std::tuple_size_v<ScaleSums>;  // dnaslam.cl DNA_SCALE_TERMS
static_assert(kScaleTerms == 4);

// Work-group shapes: CPU runtimes (PoCL) run a group as a loop over its items and spread groups
// over cores, so rows of items and a few groups per core; GPUs want tiles of whole warps, and
// enough reduction groups to fill every multiprocessor.
struct Shapes {
  std::array<size_t, 2> image;  // per-pixel kernels
  size_t reduceItems;           // a reduction's group size, a power of two
  size_t reduceGroupsMax;
};

Shapes shapesFor(const DeviceEntry& d) {
  if (cpuLayout(d)) return {{64, 1}, 64, std::max<size_t>(4 * d.computeUnits, 1)};
  return {{32, 8}, 256, std::clamp<size_t>(2 * d.computeUnits, 1, 1024)};
}

class OpenCLDnaSlam final : public dnaslam::Kernels {
 public:
  explicit OpenCLDnaSlam(const DeviceEntry& entry)
      : device_(std::make_shared<Queue>(contextFor(entry))),
        shapes_(shapesFor(entry)),
        partials_(device_.sharedQueue(), entry.fp64) {
    std::string origin;
    const std::vector<SourceFile> sources =
        programSources({"common/portable.h", "dnaslam/math.h", "reduce.cl", "dnaslam.cl"}, origin);
    const cl_program program = contextFor(entry)->program(sources, origin, partials_.defines());
    preprocess_ = Kernel(program, "preprocess");
    pyramid_ = Kernel(program, "pyramid");
    gradients_ = Kernel(program, "gradients");
    residuals_ = Kernel(program, "residuals");
    weights_ = Kernel(program, "weights");
    scale_ = Kernel(program, "scale");
    normalEquations_ = Kernel(program, "normalEquations");
    scaleItems_ = scale_.reductionGroupSize(entry, shapes_.reduceItems, kScaleTerms * partials_.sumBytes());
    normalItems_ =
        normalEquations_.reductionGroupSize(entry, shapes_.reduceItems, DNA_NORMAL_TERMS * partials_.sumBytes());
    partials_.reserve(shapes_.reduceGroupsMax * DNA_NORMAL_TERMS);
  }

  Device& device() override { return device_; }

 private:
  void runPreprocess(DeviceImage<float>& intensity, DeviceImage<float>& depth, const DeviceImage<uint8_t>& rgb,
                     const DeviceImage<uint16_t>& depthMm, float minDepth, float maxDepth) override {
    const uint2 size = intensity.size();
    launchImage(preprocess_, size, intensity.buffer(), depth.buffer(), rgb.buffer(), depthMm.buffer(), int(size.x),
                int(size.y), minDepth, maxDepth);
  }

  void runPyramid(DeviceImage<float>& intensityOut, DeviceImage<float>& depthOut,
                  const DeviceImage<float>& intensityIn, const DeviceImage<float>& depthIn) override {
    const uint2 size = intensityOut.size();
    launchImage(pyramid_, size, intensityOut.buffer(), depthOut.buffer(), intensityIn.buffer(), depthIn.buffer(),
                int(size.x), int(size.y), int(intensityIn.size().x));
  }

  void runGradients(DeviceImage<float>& gradient, const DeviceImage<float>& intensity,
                    const DeviceImage<float>& depth) override {
    const uint2 size = intensity.size();
    launchImage(gradients_, size, gradient.buffer(), intensity.buffer(), depth.buffer(), int(size.x), int(size.y));
  }

  void runResiduals(DeviceImage<float4>& residual, DeviceImage<float>& jacobian, const LevelImages& reference,
                    const LevelImages& current, const DnaCamera& camera, const DnaWarp& warp,
                    const DnaUncertainty& uncertainty) override {
    const uint2 size = residual.size();
    launchImage(residuals_, size, residual.buffer(), jacobian.buffer(), reference.intensity.buffer(),
                reference.depth.buffer(), reference.gradient.buffer(), current.intensity.buffer(),
                current.depth.buffer(), current.gradient.buffer(), int(size.x), int(size.y), camera, warp,
                uncertainty);
  }

  void runWeights(DeviceImage<float>& weight, const DeviceImage<float4>& residual,
                  const DnaWhitening& whitening) override {
    const uint2 size = weight.size();
    launchImage(weights_, size, weight.buffer(), residual.buffer(), int(size.x), int(size.y), whitening);
  }

  ScaleSums runScale(const DeviceImage<float4>& residual, const DnaWhitening& whitening) override {
    const size_t groups = reduce(scale_, scaleItems_, kScaleTerms, residual.count(), residual.buffer(),
                                 cl_uint(residual.count()), whitening);
    return partials_.total<kScaleTerms>(groups);
  }

  NormalEquations runNormalEquations(const DeviceImage<float4>& residual, const DeviceImage<float>& jacobian,
                                     const DeviceImage<float>& weight, const DnaWhitening& whitening) override {
    const size_t groups = reduce(normalEquations_, normalItems_, DNA_NORMAL_TERMS, residual.count(), residual.buffer(),
                                 jacobian.buffer(), weight.buffer(), cl_uint(residual.count()), whitening);
    return partials_.total<DNA_NORMAL_TERMS>(groups);
  }

  // A work-item per pixel of an image of `size`.
  template <class... Args>
  void launchImage(Kernel& kernel, uint2 size, const Args&... args) {
    kernel.enqueue<2>(device_.queue(), {size.x, size.y}, shapes_.image, args...);
  }

  // Enqueues a reduction kernel (arguments: the partials, `args`, then its local scratch) over
  // enough groups of `items` for `count` pixels, about 4 a work-item, at most reduceGroupsMax;
  // returns the number of groups, i.e. of partials it writes.
  template <class... Args>
  size_t reduce(Kernel& kernel, size_t items, size_t terms, size_t count, const Args&... args) {
    const size_t groups = std::clamp<size_t>((count + 4 * items - 1) / (4 * items), 1, shapes_.reduceGroupsMax);
    kernel.enqueue<1>(device_.queue(), {groups * items}, {items}, partials_.get(), args...,
                      Kernel::LocalBytes{items * terms * partials_.sumBytes()});
    return groups;
  }

  OpenCLDevice device_;
  Shapes shapes_;
  PartialSums partials_;  // the last reduction's per-group sums
  Kernel preprocess_, pyramid_, gradients_, residuals_, weights_, scale_, normalEquations_;
  size_t scaleItems_ = 1, normalItems_ = 1;  // the reductions' group sizes
};

}  // namespace

std::unique_ptr<dnaslam::Kernels> makeDnaSlamKernels(const std::string& device) {
  return std::make_unique<OpenCLDnaSlam>(selectDevice(device));
}

std::unique_ptr<dnaslam::Kernels> makeDnaSlamKernels(const ParamSet& params) {
  return makeDnaSlamKernels(params.has("device") ? params.choice("device") : std::string());
}

}  // namespace slamperf::opencl
