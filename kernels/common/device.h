// What every backend provides, whatever kernel set it runs: memory it owns, and a timer for its
// kernels. Pipelines hold buffers only through these handles, so data stays where the backend
// put it (host memory, a CUDA allocation, an OpenCL buffer) for the whole run.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/types.h"

namespace slamperf {

// A block of backend-owned memory. Host copies are whole-buffer and synchronous.
class Buffer {
 public:
  explicit Buffer(size_t bytes) : bytes_(bytes) {}
  virtual ~Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  size_t bytes() const { return bytes_; }
  virtual void write(const void* src) = 0;
  virtual void read(void* dst) const = 0;

 private:
  size_t bytes_;
};

// How kernel times are taken.
enum class TimingMode {
  events,  // device events (or the host clock on CPU backends); no synchronisation is added
  sync,    // synchronise the device after every kernel and read the host clock, as SLAMBench did
};

// Times kernels by index. Calls of the same kernel within a frame add up.
class KernelTimer {
 public:
  virtual ~KernelTimer() = default;
  virtual void begin(int kernel) = 0;
  virtual void end(int kernel) = 0;
  // Waits for the frame's work to finish, then gives each kernel's time (ms) and call count
  // since the last collect().
  virtual void collect(std::vector<double>& ms, std::vector<int>& calls) = 0;
  // Adds `calls` calls that took `ms` in all, timed by other means (a backend's own events inside
  // a CUDA graph, where begin/end cannot run).
  virtual void add(int kernel, double ms, int calls) = 0;
  virtual TimingMode mode() const = 0;
};

// Runs f as one call of `kernel`, timed by `timer` (pipelines wrap every kernel call in this).
template <class F>
void timedCall(KernelTimer& timer, int kernel, F&& f) {
  timer.begin(kernel);
  f();
  timer.end(kernel);
}

// The names of a set's kernels (its kKernels table, entries with a `name`), in their index order,
// as a KernelTimer's owner labels them.
template <class KernelTable>
std::vector<std::string> kernelNames(const KernelTable& kernels) {
  std::vector<std::string> names;
  for (const auto& k : kernels) names.push_back(k.name);
  return names;
}

struct DeviceInfo {
  std::string backend;      // "cpp", "openmp", "opencl", "cuda"
  std::string name;         // the device, as the driver names it
  std::string description;  // compute units, memory, threads, ...
};

// What a device can still allocate, as its API reports it: bytes free (or in all, where the API
// tells no more) and the largest single buffer; `source` says where the figures come from.
struct DeviceMemory {
  uint64_t availableBytes = 0;
  uint64_t largestBuffer = 0;
  std::string source;
};

class Device {
 public:
  virtual ~Device() = default;
  virtual DeviceInfo info() const = 0;
  virtual std::unique_ptr<Buffer> allocate(size_t bytes) = 0;
  virtual std::unique_ptr<KernelTimer> makeTimer(int kernels, TimingMode mode) = 0;
  virtual void synchronize() {}
  // Nothing for a device whose buffers are plain host memory (the harness checks the host's).
  virtual std::optional<DeviceMemory> memory() const { return std::nullopt; }
};

// One kernel set's kernels on one backend: what every set's interface (kfusion::Kernels, ...)
// derives from, so that the backend registry can hold any set's factories.
class SetKernels {
 public:
  virtual ~SetKernels() = default;
  virtual Device& device() = 0;
};

// A 2D image of T in backend memory.
template <class T>
class DeviceImage {
 public:
  DeviceImage() = default;
  DeviceImage(Device& device, uint2 size)
      : buffer_(device.allocate(sizeof(T) * size.x * size.y)), size_(size) {}
  uint2 size() const { return size_; }
  size_t count() const { return size_t(size_.x) * size_.y; }
  Buffer& buffer() const { return *buffer_; }
  void upload(const T* host) { buffer_->write(host); }
  void download(T* host) const { buffer_->read(host); }
  std::vector<T> download() const {
    std::vector<T> host(count());
    download(host.data());
    return host;
  }
  explicit operator bool() const { return buffer_ != nullptr; }

 private:
  std::unique_ptr<Buffer> buffer_;
  uint2 size_{0, 0};
};

}  // namespace slamperf
