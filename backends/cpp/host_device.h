// Host memory and host-clock timing, shared by the backends that run on the CPU (cpp, openmp).
#pragma once

#include <chrono>
#include <cstring>
#include <vector>

#include "common/device.h"

namespace slamperf {

class HostBuffer final : public Buffer {
 public:
  explicit HostBuffer(size_t bytes);
  ~HostBuffer() override;
  // An empty buffer has no memory (data_ null), which memcpy may not be given even for 0 bytes.
  void write(const void* src) override {
    if (bytes() > 0) std::memcpy(data_, src, bytes());
  }
  void read(void* dst) const override {
    if (bytes() > 0) std::memcpy(dst, data_, bytes());
  }
  void* data() { return data_; }

 private:
  void* data_;
};

// Typed host pointers to backend images, for the CPU backends' loops.
template <class T>
T* hostData(const DeviceImage<T>& image) {
  return static_cast<T*>(static_cast<HostBuffer&>(image.buffer()).data());
}

class HostTimer final : public KernelTimer {
 public:
  explicit HostTimer(int kernels) : ms_(kernels, 0.0), calls_(kernels, 0), start_(kernels) {}
  void begin(int kernel) override { start_[kernel] = std::chrono::steady_clock::now(); }
  void end(int kernel) override {
    ms_[kernel] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_[kernel]).count();
    ++calls_[kernel];
  }
  void collect(std::vector<double>& ms, std::vector<int>& calls) override;
  void add(int kernel, double ms, int calls) override {
    ms_[kernel] += ms;
    calls_[kernel] += calls;
  }
  TimingMode mode() const override { return TimingMode::events; }

 private:
  std::vector<double> ms_;
  std::vector<int> calls_;
  std::vector<std::chrono::steady_clock::time_point> start_;
};

class HostDevice : public Device {
 public:
  HostDevice(std::string backend, std::string description);
  DeviceInfo info() const override { return info_; }
  std::unique_ptr<Buffer> allocate(size_t bytes) override { return std::make_unique<HostBuffer>(bytes); }
  // CPU kernels are synchronous, so both timing modes read the host clock around each call.
  std::unique_ptr<KernelTimer> makeTimer(int kernels, TimingMode) override {
    return std::make_unique<HostTimer>(kernels);
  }

 private:
  DeviceInfo info_;
};

// The processor's name, from /proc/cpuinfo where there is one.
std::string cpuName();

}  // namespace slamperf
