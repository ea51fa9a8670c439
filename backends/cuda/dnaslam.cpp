// The CUDA backend's DNA-SLAM kernels, host side: launches of cuda/dnaslam_launch.h's table on the
// backend's stream, of calls that dnaslam::Kernels has checked, and the checks of this backend's own
// limits (32-bit pixel indices in the reductions). The reductions' scratch is allocated once, when
// the kernels are made (thrust_by_key's expansion when an image first needs it, and again only for a
// larger one); each reduction moves only its totals to the host, in one copy (cuda.tracking=device: the device
// tracker keeps them on the device, cuda/dnaslam_tracker.h). Kernel times come from the device's timer (CudaTimer: events).
#include "cuda/dnaslam.h"

#include <fmt/format.h>

#include <cstring>
#include <vector>

#include "common/checks.h"
#include "cuda/device.h"
#include "cuda/dnaslam_launch.h"
#include "cuda/dnaslam_tracker.h"
#include "cuda/kfusion.h"

namespace slamperf::cuda {

namespace {

using dnaslam::NormalEquations;
using dnaslam::ScaleSums;

DnaLevelViews levelViews(const dnaslam::LevelImages& level) {
  return {deviceView(level.intensity), deviceView(level.depth), deviceView(level.gradient)};
}

class CudaDnaSlamKernels final : public dnaslam::Kernels {
 public:
  CudaDnaSlamKernels(int device, const DnaKernelTable& table, const DnaSlamOptions& options)
      : context_(std::make_shared<Context>(device)),
        table_(table),
        reduction_(options.reduction),
        tracking_(options.tracking) {
    const rt::DeviceProperties& p = context_->properties();
    try {
      rt::checkLaunch(table.probe(), fmt::format("loading the kernels on device {} ({})", device, describeDevice(p)));
    } catch (const Error& e) {
      throw Error(fmt::format("backend 'cuda': {}; this build is for sm_{}: reconfigure with "
                              "-DCMAKE_CUDA_ARCHITECTURES={}{}",
                              e.what(), compiledArchitectures(), p.major, p.minor));
    }
    device_ = std::make_unique<CudaDevice>(context_, kernelNames(dnaslam::kKernels), table.variant);
    context_->makeCurrent();
    size_t cubBytes = 0;
    rt::checkLaunch(table.cubTempBytes(cubBytes), "sizing cub's scratch");
    partials_ = DeviceMemory(context_, sizeof(double) * kDnaMaxReduceBlocks * DNA_NORMAL_TERMS, "reductions");
    ticket_ = DeviceMemory(context_, sizeof(unsigned), "reductions");
    totals_ = DeviceMemory(context_, sizeof(double) * DNA_NORMAL_TERMS, "reductions");
    cubTemp_ = DeviceMemory(context_, cubBytes, "reductions (cub)");
    thrustArena_ = DeviceMemory(context_, kDnaThrustArenaBytes, "reductions (thrust)");
    totalsHost_ = PinnedMemory(context_, sizeof(double) * DNA_NORMAL_TERMS, "reductions");
    scratch_ = {partials_.as<double>(), ticket_.as<unsigned>(), totals_.as<double>(), cubTemp_.get(), cubBytes,
                thrustArena_.get(), nullptr, 0};
    rt::fillBytes(ticket_.get(), 0, sizeof(unsigned), context_->stream(), "reductions");
    context_->synchronize("setting up the cuda backend for dnaslam");
  }

  Device& device() override { return *device_; }

  // The device tracker for cuda.tracking=device, on this backend's stream and reduction scratch.
  std::unique_ptr<dnaslam::Tracker> makeTracker(const dnaslam::TrackRules& rules) override {
    if (tracking_ == DnaTracking::host) return nullptr;
    if (tracking_ == DnaTracking::persistent)
      return std::make_unique<DnaDeviceTracker>(context_, table_, scratch_, DnaReduction::grid, rules, true);
    if (reduction_ != DnaReduction::shuffle && reduction_ != DnaReduction::grid)
      throw Error(fmt::format("parameter 'cuda.tracking' = device (the default): takes cuda.reduction shuffle or "
                              "grid, not '{}' (set cuda.tracking=host for it)",
                              kDnaReductionNames[int(reduction_)]));
    return std::make_unique<DnaDeviceTracker>(context_, table_, scratch_, reduction_, rules);
  }

  // One update step on the device (dnaslam_tracker.h's runTrackUpdate).
  void trackUpdate(DnaTrackState& state, DnaTrackStep step, int level, bool endsLevel) {
    context_->makeCurrent();
    DeviceMemory device(context_, sizeof(DnaTrackState), "device tracking update");
    PinnedMemory host(context_, sizeof(DnaTrackState), "device tracking update");
    std::memcpy(host.get(), &state, sizeof state);
    const rt::Stream s = context_->stream();
    rt::copyToDevice(device.get(), host.get(), sizeof state, s, "device tracking update");
    rt::checkLaunch(table_.trackUpdate(s, device.as<DnaTrackState>(), step, level, endsLevel ? 1 : 0),
                    "device tracking update");
    rt::copyToHost(host.get(), device.get(), sizeof state, s, "device tracking update");
    context_->synchronize("device tracking update");
    std::memcpy(&state, host.get(), sizeof state);
  }

 private:
  // Launches of calls that dnaslam::Kernels has checked.
  void runPreprocess(DeviceImage<float>& intensity, DeviceImage<float>& depth, const DeviceImage<uint8_t>& rgb,
                     const DeviceImage<uint16_t>& depthMm, float minDepth, float maxDepth) override {
    launch("preprocess", table_.preprocess, deviceView(intensity), deviceView(depth), devicePointer(rgb),
           devicePointer(depthMm), minDepth, maxDepth);
  }

  void runPyramid(DeviceImage<float>& intensityOut, DeviceImage<float>& depthOut,
                  const DeviceImage<float>& intensityIn, const DeviceImage<float>& depthIn) override {
    launch("pyramid", table_.pyramid, deviceView(intensityOut), deviceView(depthOut), deviceView(intensityIn),
           deviceView(depthIn));
  }

  void runGradients(DeviceImage<float>& gradient, const DeviceImage<float>& intensity,
                    const DeviceImage<float>& depth) override {
    launch("gradients", table_.gradients, deviceView(gradient), deviceView(intensity), deviceView(depth));
  }

  void runResiduals(DeviceImage<float4>& residual, DeviceImage<float>& jacobian,
                    const dnaslam::LevelImages& reference, const dnaslam::LevelImages& current,
                    const dnaslam::DnaCamera& camera, const dnaslam::DnaWarp& warp,
                    const dnaslam::DnaUncertainty& uncertainty) override {
    launch("residuals", table_.residuals, deviceView(residual), deviceView(jacobian), levelViews(reference),
           levelViews(current), camera, warp, uncertainty);
  }

  void runWeights(DeviceImage<float>& weight, const DeviceImage<float4>& residual,
                  const dnaslam::DnaWhitening& whitening) override {
    launch("weights", table_.weights, deviceView(weight), deviceView(residual), whitening);
  }

  // The interface has refused an empty residual, which the reductions' launches cannot take.
  ScaleSums runScale(const DeviceImage<float4>& residual, const dnaslam::DnaWhitening& whitening) override {
    ScaleSums sums{};
    prepareReduction("scale", residual.count(), sums.size());
    rt::checkLaunch(table_.scale(context_->stream(), reduction_, deviceView(residual), whitening, scratch_,
                                 totalsHost_.as<double>()),
                    "scale");
    return totalsAfterSync("scale", sums);
  }

  NormalEquations runNormalEquations(const DeviceImage<float4>& residual, const DeviceImage<float>& jacobian,
                                     const DeviceImage<float>& weight,
                                     const dnaslam::DnaWhitening& whitening) override {
    NormalEquations sums{};
    prepareReduction("normalEquations", residual.count(), sums.size());
    rt::checkLaunch(table_.normalEquations(context_->stream(), reduction_, deviceView(residual), deviceView(jacobian),
                                           deviceView(weight), whitening, scratch_, totalsHost_.as<double>()),
                    "normalEquations");
    return totalsAfterSync("normalEquations", sums);
  }

  template <class Launch, class... Args>
  void launch(const char* kernel, Launch function, Args&&... args) {
    context_->makeCurrent();
    rt::checkLaunch(function(context_->stream(), std::forward<Args>(args)...), kernel);
  }

  // The kernels index pixels (and thrust_by_key the pixels' values) in 32 bits; thrust_by_key's
  // expansion must hold values x pixels floats.
  void prepareReduction(const char* kernel, size_t pixels, size_t values) {
    requireArgument(pixels * DNA_NORMAL_TERMS <= 0xffffffffu, "cuda", kernel,
                    "{} pixels (the reductions index {} values a pixel in 32 bits)", pixels, DNA_NORMAL_TERMS);
    context_->makeCurrent();
    if (reduction_ == DnaReduction::thrustByKey && scratch_.expansionFloats < pixels * values) {
      // Sized for the normal equations, so that the scale's calls on the same image reuse it.
      const size_t floats = pixels * DNA_NORMAL_TERMS;
      expansion_ = DeviceMemory(context_, sizeof(float) * floats, "reductions (thrust_by_key)");
      scratch_.expansion = expansion_.as<float>();
      scratch_.expansionFloats = floats;
    }
  }

  template <size_t N>
  std::array<double, N> totalsAfterSync(const char* kernel, std::array<double, N>& sums) {
    context_->synchronize(kernel);
    std::memcpy(sums.data(), totalsHost_.get(), sizeof sums);
    return sums;
  }

  std::shared_ptr<const Context> context_;
  const DnaKernelTable& table_;
  DnaReduction reduction_;
  DnaTracking tracking_;
  std::unique_ptr<CudaDevice> device_;
  DeviceMemory partials_, ticket_, totals_, cubTemp_, thrustArena_, expansion_;
  PinnedMemory totalsHost_;
  DnaReduceScratch scratch_{};
};

}  // namespace

std::unique_ptr<dnaslam::Kernels> makeDnaSlamKernels(const DnaSlamOptions& options) {
  const int device = selectDevice(options.device);
  return std::make_unique<CudaDnaSlamKernels>(
      device, options.fusedMultiplyAdd ? fusedDnaSlamKernels() : exactDnaSlamKernels(), options);
}

std::unique_ptr<dnaslam::Kernels> makeDnaSlamKernels(const ParamSet& params) {
  DnaSlamOptions options;
  if (params.has("device")) options.device = params.text("device");
  if (params.has("cuda.fmad")) options.fusedMultiplyAdd = params.boolean("cuda.fmad");
  if (params.has("cuda.reduction")) {
    const std::string& chosen = params.choice("cuda.reduction");  // ParamSet has refused any other
    for (size_t i = 0; i < std::size(kDnaReductionNames); ++i)
      if (chosen == kDnaReductionNames[i]) options.reduction = DnaReduction(i);
  }
  if (params.has("cuda.tracking")) {
    const std::string& chosen = params.choice("cuda.tracking");
    for (size_t i = 0; i < std::size(kDnaTrackingNames); ++i)
      if (chosen == kDnaTrackingNames[i]) options.tracking = DnaTracking(i);
  }
  return makeDnaSlamKernels(options);
}

void runTrackUpdate(dnaslam::Kernels& kernels, DnaTrackState& state, DnaTrackStep step, int level, bool endsLevel) {
  auto* cuda = dynamic_cast<CudaDnaSlamKernels*>(&kernels);
  if (!cuda) throw Error("the device tracking update needs the cuda backend's dnaslam kernels");
  cuda->trackUpdate(state, step, level, endsLevel);
}

}  // namespace slamperf::cuda
