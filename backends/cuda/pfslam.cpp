// The CUDA backend's particle-filter kernels, host side: launches of cuda/pfslam_launch.h's table
// on the backend's stream, of calls that pfslam::Kernels has checked, and the copies between host
// and device, all on that stream, in order:
//   upload, download, resample's ancestors  through pinned staging (a host copy into it, then one
//             DMA; a stage is rewritten only once the copy queued from it has finished)
//   regionUpload  the box of the host's score map, cudaMemcpy2DAsync into the linear copy
//             (cuda.map_read=global) or cudaMemcpy2DToArrayAsync into the texture's array
//             (texture), straight from the host map, which is page-locked once (cudaHostRegister,
//             held by the map's scorePin) where the system allows, else from pageable memory;
//             the call returns once the copy has read the map
//   resample  gathers the particles into a second buffer, which then becomes the particles'
//             (CudaBuffer::swapMemory), so nothing is copied back
// mapUpdate is the host's (kernels.h's default). Kernel times come from the device's timer
// (CudaTimer: events).
#include "cuda/pfslam.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cuda/device.h"
#include "cuda/kfusion.h"
#include "cuda/pfslam_launch.h"

namespace slamperf::cuda {

namespace {

using pfslam::CellBox;
using pfslam::EstimateSums;
using pfslam::HostMap;
using pfslam::HostPin;
using pfslam::PfGrid;

static_assert(sizeof(EstimateSums) == sizeof(double) * kPfEstimateSums, "the estimate's sums");

// Page-locked host memory that copies to or from the device go through, reused call after call.
class PinnedStage {
 public:
  PinnedStage(std::shared_ptr<const Context> context, const char* what)
      : context_(std::move(context)), what_(what), copied_(rt::createEvent(false, what)) {}
  ~PinnedStage() {
    if (rt::tryUseDevice(context_->device())) rt::destroyEvent(copied_);
  }
  PinnedStage(const PinnedStage&) = delete;
  PinnedStage& operator=(const PinnedStage&) = delete;

  // Room for `bytes`, once the copy last queued from it has finished.
  void* reserve(size_t bytes) {
    if (pending_) {
      rt::waitFor(copied_, what_);
      pending_ = false;
    }
    if (memory_.bytes() < bytes) memory_ = PinnedMemory(context_, std::max(bytes, 2 * memory_.bytes()), what_);
    return memory_.get();
  }
  // After queuing a copy from the stage.
  void queued() {
    rt::record(copied_, context_->stream(), what_);
    pending_ = true;
  }

 private:
  std::shared_ptr<const Context> context_;
  const char* what_;
  PinnedMemory memory_;
  rt::Event copied_;
  bool pending_ = false;
};

// The backend's copy of the score map: the linear one or the texture's array, as cuda.map_read says.
class DeviceScoreMap {
 public:
  DeviceScoreMap(std::shared_ptr<const Context> context, PfMapRead read) : context_(std::move(context)), read_(read) {}
  ~DeviceScoreMap() { release(); }
  DeviceScoreMap(const DeviceScoreMap&) = delete;
  DeviceScoreMap& operator=(const DeviceScoreMap&) = delete;

  bool holds(int width, int height) const { return width_ == width && height_ == height && width_ > 0; }

  // A copy of width x height cells (its contents undefined until written).
  void allocate(int width, int height) {
    release();
    const std::string what = fmt::format("regionUpload: the score map's copy ({} x {} cells)", width, height);
    if (read_ == PfMapRead::global) {
      linear_ = DeviceMemory(context_, sizeof(float) * size_t(width) * size_t(height), what);
    } else {
      array_ = rt::createFloatArray(size_t(width), size_t(height), what);
      texture_ = rt::createPointTexture(array_, what);
    }
    width_ = width, height_ = height;
  }

  // The box's rows of `score` (width_ x height_ floats, row-major) into the copy, queued.
  void copyBox(const float* score, const CellBox& box) {
    const size_t pitch = sizeof(float) * size_t(width_);
    const size_t columns = size_t(box.x1 - box.x0), rows = size_t(box.y1 - box.y0);
    const size_t first = size_t(box.x0) + size_t(width_) * size_t(box.y0);
    if (read_ == PfMapRead::global)
      rt::copy2DToDevice(linear_.as<float>() + first, pitch, score + first, pitch, sizeof(float) * columns, rows,
                         context_->stream(), "regionUpload");
    else
      rt::copy2DToArray(array_, size_t(box.x0), size_t(box.y0), score + first, pitch, columns, rows, context_->stream(),
                        "regionUpload");
  }

  PfMapSource source() const { return {linear_.as<const float>(), texture_}; }

 private:
  void release() noexcept {
    if (array_ && rt::tryUseDevice(context_->device())) {
      rt::synchronizeQuietly(context_->stream());  // a queued weight may still read it
      rt::destroyTexture(texture_);
      rt::destroyArray(array_);
    }
    array_ = nullptr, texture_ = 0;
    linear_ = DeviceMemory();
    width_ = height_ = 0;
  }

  std::shared_ptr<const Context> context_;
  PfMapRead read_;
  DeviceMemory linear_;
  rt::Array array_ = nullptr;
  rt::Texture texture_ = 0;
  int width_ = 0, height_ = 0;
};

class CudaPfSlamKernels final : public pfslam::Kernels {
 public:
  CudaPfSlamKernels(int device, const PfKernelTable& table, const PfSlamOptions& options)
      : context_(std::make_shared<Context>(device)),
        table_(table),
        mapRead_(options.mapRead),
        pinHostMap_(options.pinHostMap),
        beamStage_(context_, "upload (pinned staging)"),
        ancestorStage_(context_, "resample (pinned staging)"),
        weightStage_(context_, "download (pinned staging)"),
        map_(context_, options.mapRead) {
    const rt::DeviceProperties& p = context_->properties();
    try {
      rt::checkLaunch(table.probe(), fmt::format("loading the kernels on device {} ({})", device, describeDevice(p)));
    } catch (const Error& e) {
      throw Error(
          fmt::format("backend 'cuda': {}; this build is for sm_{}: reconfigure with "
                      "-DCMAKE_CUDA_ARCHITECTURES={}{}",
                      e.what(), compiledArchitectures(), p.major, p.minor));
    }
    device_ = std::make_unique<CudaDevice>(
        context_, kernelNames(pfslam::kKernels),
        fmt::format("{}, score map read {}", table.variant, kPfMapReadNames[int(mapRead_)]));
    context_->makeCurrent();
    mapCopied_ = rt::createEvent(false, "regionUpload");
    partials_ = DeviceMemory(context_, sizeof(double) * kPfMaxReduceBlocks * kPfEstimateSums, "estimate");
    ticket_ = DeviceMemory(context_, sizeof(unsigned), "estimate");
    totals_ = DeviceMemory(context_, sizeof(double) * kPfEstimateSums, "estimate");
    totalsHost_ = PinnedMemory(context_, sizeof(double) * kPfEstimateSums, "estimate");
    rt::fillBytes(ticket_.get(), 0, sizeof(unsigned), context_->stream(), "estimate");
    context_->synchronize("setting up the cuda backend for pfslam");
  }

  ~CudaPfSlamKernels() override {
    if (rt::tryUseDevice(context_->device())) {
      rt::synchronizeQuietly(context_->stream());
      rt::destroyEvent(mapCopied_);
    }
  }

  Device& device() override { return *device_; }

 private:
  // Launches of calls that pfslam::Kernels has checked.
  void runMotion(DeviceImage<float>& particles, const pfslam::PfMotion& motion, pfslam::PhiloxKey key,
                 unsigned cycle) override {
    launch("motion", table_.motion, devicePointer(particles), count(particles), motion, key, cycle);
  }

  void runUpload(DeviceImage<float2>& beams, const float2* host, int count) override {
    if (count == 0) return;
    const size_t bytes = sizeof(float2) * size_t(count);
    context_->makeCurrent();
    void* stage = beamStage_.reserve(bytes);
    std::memcpy(stage, host, bytes);
    rt::copyToDevice(devicePointer(beams), stage, bytes, context_->stream(), "upload");
    beamStage_.queued();
  }

  void runWeight(DeviceImage<float>& logWeight, const DeviceImage<float>& particles, const DeviceImage<float2>& beams,
                 int count, const PfGrid& grid) override {
    launch("weight", table_.weight, devicePointer(logWeight), devicePointer(particles), this->count(particles),
           devicePointer(beams), count, grid, map_.source(), mapRead_ == PfMapRead::texture);
  }

  void runDownload(float* host, const DeviceImage<float>& logWeight) override {
    const size_t bytes = sizeof(float) * logWeight.count();
    if (bytes == 0) return;
    context_->makeCurrent();
    void* stage = weightStage_.reserve(bytes);
    rt::copyToHost(stage, devicePointer(logWeight), bytes, context_->stream(), "download");
    context_->synchronize("download");
    std::memcpy(host, stage, bytes);
  }

  void runResample(DeviceImage<float>& particles, DeviceImage<float>& logWeight, const std::vector<int>* ancestors,
                   float shift) override {
    const int n = count(particles);
    if (!ancestors) {
      launch("resample", table_.shift, devicePointer(logWeight), n, shift);
      return;
    }
    context_->makeCurrent();
    const size_t ancestorBytes = sizeof(int) * size_t(n);
    if (ancestorsDevice_.bytes() < ancestorBytes)
      ancestorsDevice_ = DeviceMemory(context_, ancestorBytes, "resample (ancestors)");
    if (gathered_.bytes() != particles.buffer().bytes())
      gathered_ = DeviceMemory(context_, particles.buffer().bytes(), "resample (the gathered particles)");
    void* stage = ancestorStage_.reserve(ancestorBytes);
    std::memcpy(stage, ancestors->data(), ancestorBytes);
    rt::copyToDevice(ancestorsDevice_.get(), stage, ancestorBytes, context_->stream(), "resample");
    ancestorStage_.queued();
    launch("resample", table_.gather, gathered_.as<float>(), devicePointer(particles), ancestorsDevice_.as<int>(),
           devicePointer(logWeight), n);
    cudaBufferOf(particles).swapMemory(gathered_);  // the old particles are the next gather's target
  }

  EstimateSums runEstimate(const DeviceImage<float>& particles, const DeviceImage<float>& logWeight) override {
    const PfReduceScratch scratch{partials_.as<double>(), ticket_.as<unsigned>(), totals_.as<double>()};
    launch("estimate", table_.estimate, devicePointer(particles), devicePointer(logWeight), count(particles), scratch,
           totalsHost_.as<double>());
    context_->synchronize("estimate");
    EstimateSums sums;
    std::memcpy(sums.data(), totalsHost_.get(), sizeof sums);
    return sums;
  }

  // The interface sends the whole map when its size changes (the first call too): a new copy then.
  void runRegionUpload(const HostMap& map, const CellBox& box) override {
    context_->makeCurrent();
    if (!map_.holds(map.grid.width, map.grid.height)) map_.allocate(map.grid.width, map.grid.height);
    pin(map);
    map_.copyBox(map.score.data(), box);
    // The copy from page-locked memory runs while the host goes on: wait for it (only it, not the
    // work queued before), so that the host map may change once this returns, as on the CPU backends.
    rt::record(mapCopied_, context_->stream(), "regionUpload");
    rt::waitFor(mapCopied_, "regionUpload");
  }

  // The map's score page-locked once, held by the map itself (map.h's HostPin): released with it, or
  // here when its score has moved.
  void pin(const HostMap& map) {
    if (!pinHostMap_) return;
    HostPin& held = map.scorePin;
    const size_t bytes = sizeof(float) * map.score.size();
    if (held.release && held.pointer == map.score.data() && held.bytes == bytes) return;
    if (refusedPin_ == map.score.data()) return;  // pageable copies, without asking again each cycle
    held = HostPin();                             // the old hold released (a move)
    void* pointer = const_cast<float*>(map.score.data());
    if (!rt::registerHost(pointer, bytes)) {
      refusedPin_ = pointer;
      return;
    }
    // The last holder unregisters, once this stream has passed any copy from the memory.
    const std::shared_ptr<const Context> context = context_;
    held.release = std::shared_ptr<void>(pointer, [context](void* p) {
      if (!rt::tryUseDevice(context->device())) return;
      rt::synchronizeQuietly(context->stream());
      rt::unregisterHost(p);
    });
    held.pointer = pointer;
    held.bytes = bytes;
  }

  template <class Launch, class... Args>
  void launch(const char* kernel, Launch function, Args&&... args) {
    context_->makeCurrent();
    rt::checkLaunch(function(context_->stream(), std::forward<Args>(args)...), kernel);
  }

  // The particles a buffer of kernels.h's planes holds.
  static int count(const DeviceImage<float>& particles) { return int(particles.size().x); }

  static CudaBuffer& cudaBufferOf(DeviceImage<float>& image) {
    auto* buffer = dynamic_cast<CudaBuffer*>(&image.buffer());
    if (!buffer) throw Error("cuda backend: given a buffer that another backend allocated");
    return *buffer;
  }

  std::shared_ptr<const Context> context_;
  const PfKernelTable& table_;
  PfMapRead mapRead_;
  bool pinHostMap_;
  std::unique_ptr<CudaDevice> device_;
  PinnedStage beamStage_, ancestorStage_, weightStage_;
  DeviceMemory ancestorsDevice_, gathered_;
  DeviceMemory partials_, ticket_, totals_;
  PinnedMemory totalsHost_;
  DeviceScoreMap map_;
  rt::Event mapCopied_ = nullptr;
  const void* refusedPin_ = nullptr;
};

}  // namespace

std::unique_ptr<pfslam::Kernels> makePfSlamKernels(const PfSlamOptions& options) {
  const int device = selectDevice(options.device);
  return std::make_unique<CudaPfSlamKernels>(device, exactPfSlamKernels(), options);
}

std::unique_ptr<pfslam::Kernels> makePfSlamKernels(const ParamSet& params) {
  PfSlamOptions options;
  if (params.has("device")) options.device = params.text("device");
  if (params.has("cuda.fmad") && params.boolean("cuda.fmad"))
    throw Error(
        "parameter 'cuda.fmad' = true: the cuda backend's pfslam kernels are built exact only "
        "(-fmad=false), so that motion and weight give cpp's bits; leave it false");
  if (params.has("cuda.map_read"))
    options.mapRead = params.choice("cuda.map_read") == "global" ? PfMapRead::global : PfMapRead::texture;
  return makePfSlamKernels(options);
}

}  // namespace slamperf::cuda
