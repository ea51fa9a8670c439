// The CUDA backend's device layer (host code): a context (one device and the one stream all of the
// backend's work goes to, in order), memory over cudaMalloc, pinned host memory, and the kernel
// timer over CUDA events. Everything the backend allocates keeps the context alive, so an image
// may outlive the Kernels that allocated it. CUDA is reached only through runtime.h.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "common/device.h"
#include "common/image.h"
#include "cuda/runtime.h"

namespace slamperf::cuda {

class Context {
 public:
  explicit Context(int device);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  int device() const { return device_; }
  rt::Stream stream() const { return stream_; }
  const rt::DeviceProperties& properties() const { return properties_; }
  void makeCurrent() const { rt::useDevice(device_); }
  // Waits for everything queued so far; `what` names the operation in an error.
  void synchronize(const std::string& what) const;

 private:
  int device_;
  rt::DeviceProperties properties_;
  rt::Stream stream_ = nullptr;
};

// Memory owned by this object: on the device (the backend's own scratch; images use CudaBuffer)
// or page-locked on the host (copies to and from it are one DMA and truly asynchronous).
enum class MemoryKind { device, pinned };

template <MemoryKind kind>
class OwnedMemory {
 public:
  OwnedMemory() = default;
  OwnedMemory(std::shared_ptr<const Context> context, size_t bytes, const std::string& what);
  ~OwnedMemory() { release(); }
  OwnedMemory(OwnedMemory&& other) noexcept { *this = std::move(other); }
  OwnedMemory& operator=(OwnedMemory&& other) noexcept;
  void* get() const { return data_; }
  template <class T>
  T* as() const {
    return static_cast<T*>(data_);
  }
  size_t bytes() const { return bytes_; }

 private:
  void release() noexcept;
  std::shared_ptr<const Context> context_;
  void* data_ = nullptr;
  size_t bytes_ = 0;
};

using DeviceMemory = OwnedMemory<MemoryKind::device>;
using PinnedMemory = OwnedMemory<MemoryKind::pinned>;

// A backend image or volume. write/read are whole-buffer and synchronous (queued on the context's
// stream after everything before them, then waited for).
class CudaBuffer final : public Buffer {
 public:
  CudaBuffer(std::shared_ptr<const Context> context, size_t bytes);
  void write(const void* src) override;
  void read(void* dst) const override;
  void* data() const { return memory_.get(); }
  // Exchanges this buffer's device memory with `other`, of the same size (an Error otherwise): a
  // kernel that writes a whole new copy of a buffer into scratch (pfslam's resample gathers the
  // particles) makes it the buffer's without copying it back. The buffer's device address changes:
  // take it afresh (devicePointer) after a call that may swap.
  void swapMemory(DeviceMemory& other);

 private:
  std::shared_ptr<const Context> context_;
  DeviceMemory memory_;
};

// The device address behind a backend buffer; an Error if the buffer belongs to another backend.
void* deviceAddress(const Buffer& buffer);
template <class T>
T* devicePointer(const DeviceImage<T>& image) {
  return static_cast<T*>(deviceAddress(image.buffer()));
}
// Views of backend images for the kernels of any set (an Error if an image belongs to another backend).
template <class T>
ImageView<T> deviceView(DeviceImage<T>& image) {
  return {devicePointer(image), image.size()};
}
template <class T>
ImageView<const T> deviceView(const DeviceImage<T>& image) {
  return {devicePointer(image), image.size()};
}

// Kernel times from a pair of CUDA events recorded on the stream around each call (no host
// synchronisation until collect(), which waits once, for the last event), or in sync mode from the
// host clock with a device synchronisation before and after each call.
class CudaTimer final : public KernelTimer {
 public:
  CudaTimer(std::shared_ptr<const Context> context, std::vector<std::string> kernelNames, TimingMode mode);
  ~CudaTimer() override;
  void begin(int kernel) override;
  void end(int kernel) override;
  void collect(std::vector<double>& ms, std::vector<int>& calls) override;
  void add(int kernel, double ms, int calls) override;
  TimingMode mode() const override { return mode_; }

 private:
  struct Record {
    rt::Event start = nullptr, stop = nullptr;
    int kernel = -1;
    bool stopped = false;
  };
  const std::string& name(int kernel) const;
  void checkIndex(int kernel) const;
  Record& nextRecord();
  void drain();  // waits for the recorded events and adds their times to ms_ / calls_

  std::shared_ptr<const Context> context_;
  std::vector<std::string> names_;
  TimingMode mode_;
  std::vector<Record> records_;  // a pool: events are created once and reused every frame
  size_t used_ = 0;
  std::vector<int> open_;  // per kernel, the record begun and not yet ended (-1: none)
  std::vector<double> ms_;
  std::vector<int> calls_;
  std::vector<std::chrono::steady_clock::time_point> hostStart_;
};

class CudaDevice final : public Device {
 public:
  CudaDevice(std::shared_ptr<const Context> context, std::vector<std::string> kernelNames,
             std::string variant);
  DeviceInfo info() const override;
  std::unique_ptr<Buffer> allocate(size_t bytes) override;
  std::unique_ptr<KernelTimer> makeTimer(int kernels, TimingMode mode) override;
  void synchronize() override { context_->synchronize("synchronize"); }
  std::optional<slamperf::DeviceMemory> memory() const override;

 private:
  std::shared_ptr<const Context> context_;
  std::vector<std::string> kernelNames_;
  std::string variant_;
};

// "NVIDIA H100 80GB HBM3 (132 SMs, 79.1 GiB, compute capability 9.0)".
std::string describeDevice(const rt::DeviceProperties& properties);

// The device a `device` parameter names: empty = device 0, digits = an index, else the first whose
// name contains the text (case-insensitive). Throws Error listing the devices found otherwise, or
// when the device is older than the architectures the kernels were built for.
int selectDevice(const std::string& spec);

}  // namespace slamperf::cuda
