// OpenCL host glue shared by the OpenCL kernel sets: finding platforms and devices, choosing one,
// building programs from the embedded sources, and the Device, Buffer and KernelTimer of
// common/device.h over an in-order command queue with profiling enabled.
#pragma once

#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#include <CL/cl.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "common/device.h"

namespace slamperf::opencl {

// Throws slamperf::Error("OpenCL: <what> failed: CL_... (code)") unless status is CL_SUCCESS.
void check(cl_int status, const char* what);
const char* errorName(cl_int status);

// One device as found on this machine; `index` counts devices over all platforms in order.
struct DeviceEntry {
  int index = 0;
  cl_platform_id platform = nullptr;
  cl_device_id device = nullptr;
  std::string platformName, platformVendor, platformVersion;
  std::string name, vendor, version, driverVersion, openclC;
  cl_device_type type = 0;
  cl_uint computeUnits = 0;
  cl_ulong globalMemory = 0, localMemory = 0, maxAllocation = 0;
  size_t maxWorkGroupSize = 0;
  // CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT in CL_DEVICE_SINGLE_FP_CONFIG: programs are then built
  // with -cl-fp32-correctly-rounded-divide-sqrt. Without it OpenCL allows float x / y 2.5 ulp and
  // sqrt 3 ulp of error, and results cannot match the cpp backend's bits.
  bool correctlyRoundedDivideSqrt = false;
  bool fp64 = false;
  bool isGpu() const { return (type & CL_DEVICE_TYPE_GPU) != 0; }
  bool isCpu() const { return (type & CL_DEVICE_TYPE_CPU) != 0; }
  std::string typeName() const;
  // How the kernels divide and take square roots on this device: "IEEE divide/sqrt" where
  // correctlyRoundedDivideSqrt, else a warning that results may differ from cpp.
  std::string divideSqrt() const;
  // "pthread-... (Portable Computing Language, CPU, 2 compute units, 7.6 GiB, OpenCL C 1.2, driver 6.0,
  // IEEE divide/sqrt)"
  std::string summary() const;
};

struct Enumeration {
  std::vector<DeviceEntry> devices;
  std::vector<std::string> platforms;  // "Portable Computing Language (OpenCL 3.0 PoCL ...): 1 device"
  std::vector<std::string> platformsWithoutDevices;  // "name (version)"
  std::string problem;                               // why there are no devices, when there are none
};

// The platforms and devices of this machine, looked up once per process.
const Enumeration& enumerate();

// The device a selector names: empty = the first GPU, else the first device; digits = an index
// into enumerate().devices; anything else = the first device whose name, platform name or
// platform vendor contains it (case-insensitive). Throws Error listing what was found.
const DeviceEntry& selectDevice(const std::string& selector);

// Whether kernel sets use their CPU work-group layout on this device (rows of items, work inside
// an item that the compiler vectorises) rather than their GPU one (tiles of whole warps): by
// device type, unless SLAMPERF_OPENCL_LAYOUT=cpu|gpu says otherwise (a development aid that lets
// PoCL run, and the tests check, the GPU layout). Throws Error for another value.
bool cpuLayout(const DeviceEntry& device);

// One .cl file of a program.
struct SourceFile {
  std::string name;
  std::string text;
};

// The program sources, in build order, by their embedded names: a .cl file of backends/opencl/cl by
// its file name ("kfusion.cl"), shared math of kernels/ by its path below kernels/
// ("common/portable.h"). They are those embedded at build time, or, when the environment variable
// SLAMPERF_OPENCL_SOURCES lists folders (a development aid: `folder[:folder...]`), the files
// <folder>/<name> of the first folder that has each, e.g.
// SLAMPERF_OPENCL_SOURCES=backends/opencl/cl:kernels for the source tree's own. `origin` says
// which ("embedded" or the folders). Throws Error for a file in none of them.
std::vector<SourceFile> programSources(const std::vector<std::string>& names, std::string& origin);

// A context on one device, with the programs built for it. Shared by every Kernels object on the
// device for the life of the process, so a program is compiled once however often tests create
// backends.
class Context {
 public:
  explicit Context(const DeviceEntry& device);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  cl_context get() const { return context_; }
  const DeviceEntry& device() const { return device_; }
  // Builds (or finds already built) a program from these sources, with `defines` (e.g.
  // "-DX=1") after the common options. A compile error throws Error with the device's build log.
  cl_program program(const std::vector<SourceFile>& sources, const std::string& origin,
                     const std::string& defines = "");
  // The options every program is built with: OpenCL C 1.2, IEEE division and sqrt where the
  // device offers them, no fast-math relaxations.
  std::string buildOptions() const;

 private:
  DeviceEntry device_;
  cl_context context_ = nullptr;
  std::mutex mutex_;
  std::vector<std::pair<std::string, cl_program>> programs_;  // keyed by the sources' text
};

// The process-wide context of a device.
std::shared_ptr<Context> contextFor(const DeviceEntry& device);

class Timer;

// An in-order queue with profiling on. While a Timer is between begin() and end() of a kernel,
// every command enqueued through the queue records an event for it.
class Queue {
 public:
  explicit Queue(std::shared_ptr<Context> context);
  ~Queue();
  Queue(const Queue&) = delete;
  Queue& operator=(const Queue&) = delete;
  cl_command_queue get() const { return queue_; }
  const Context& context() const { return *context_; }
  // Where an enqueue call should put its event: a slot when a timer records, else nullptr. Called
  // as the enqueue's argument, so before the command is enqueued (the timer notes the time).
  cl_event* event();
  // Hands the event an enqueue call just produced to the recording timer.
  void enqueued();
  void finish();
  void setRecorder(Timer* timer) { recorder_ = timer; }
  Timer* recorder() const { return recorder_; }

 private:
  std::shared_ptr<Context> context_;
  cl_command_queue queue_ = nullptr;
  Timer* recorder_ = nullptr;
  cl_event pending_ = nullptr;
};

// Device memory; host copies are blocking, on the owning queue (so they wait for the kernels
// before them).
class DeviceBuffer final : public Buffer {
 public:
  DeviceBuffer(std::shared_ptr<Queue> queue, size_t bytes);
  ~DeviceBuffer() override;
  void write(const void* src) override;
  void read(void* dst) const override;
  cl_mem get() const { return mem_; }

 private:
  std::shared_ptr<Queue> queue_;
  cl_mem mem_ = nullptr;
};

inline cl_mem memOf(const Buffer& buffer) { return static_cast<const DeviceBuffer&>(buffer).get(); }

// Kernel times from profiling events (events mode: recorded per command, read in collect()
// after one wait for the frame's last event), or from the host clock around a finish of the
// queue after each kernel (sync mode). A kernel call that enqueues nothing (the host-side solve)
// is timed with the host clock in either mode; one that works on the host before its first
// command (pfslam's resample picks the ancestors, then gathers on the device) adds that lead,
// by the host clock, to its commands' times, as a CUDA event recorded before the host work
// counts it.
class Timer final : public KernelTimer {
 public:
  Timer(std::shared_ptr<Queue> queue, int kernels, TimingMode mode);
  ~Timer() override;
  void begin(int kernel) override;
  void end(int kernel) override;
  void collect(std::vector<double>& ms, std::vector<int>& calls) override;
  void add(int kernel, double ms, int calls) override {
    ms_.at(size_t(kernel)) += ms;
    calls_.at(size_t(kernel)) += calls;
  }
  TimingMode mode() const override { return mode_; }
  // A command is about to be enqueued; then its event.
  void commandStarts();
  void record(cl_event event);

 private:
  struct Recorded {
    int kernel;
    cl_event event;
  };
  void releaseEvents();
  std::shared_ptr<Queue> queue_;
  TimingMode mode_;
  std::vector<double> ms_;
  std::vector<int> calls_;
  std::vector<Recorded> events_;
  int current_ = -1;
  size_t eventsAtBegin_ = 0;
  std::chrono::steady_clock::time_point start_;
  double hostLeadMs_ = 0;  // the current call's host time before its first command
  bool leadTaken_ = false;
};

class OpenCLDevice final : public Device {
 public:
  explicit OpenCLDevice(std::shared_ptr<Queue> queue);
  DeviceInfo info() const override;
  std::unique_ptr<Buffer> allocate(size_t bytes) override;
  std::unique_ptr<KernelTimer> makeTimer(int kernels, TimingMode mode) override;
  void synchronize() override { queue_->finish(); }
  std::optional<DeviceMemory> memory() const override;
  Queue& queue() { return *queue_; }
  std::shared_ptr<Queue> sharedQueue() const { return queue_; }
  const DeviceEntry& entry() const { return queue_->context().device(); }

 private:
  std::shared_ptr<Queue> queue_;
};

// A kernel object of a built program: one call sets its arguments and enqueues it.
class Kernel {
 public:
  Kernel() = default;
  Kernel(cl_program program, const char* name);
  ~Kernel();
  Kernel(Kernel&& other) noexcept;
  Kernel& operator=(Kernel&& other) noexcept;
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;

  // Local memory of `bytes` for a `local` pointer argument.
  struct LocalBytes {
    size_t bytes;
  };
  // Sets the arguments (buffers, cl_mem, LocalBytes or plain values), in order, and enqueues the
  // kernel over `global` work-items, each dimension rounded up to whole work-groups of `local`
  // fitted to the device (fitted()). An empty range enqueues nothing (OpenCL would reject it).
  template <size_t Dims, class... Args>
  void enqueue(Queue& queue, const std::array<size_t, Dims>& global, const std::array<size_t, Dims>& local,
               const Args&... values) {
    static_assert(Dims >= 1 && Dims <= 3, "an NDRange has 1 to 3 dimensions");
    cl_uint index = 0;
    (setArg(index++, values), ...);
    const std::array<size_t, Dims> group = fitted(queue, local);
    launch(queue, int(Dims), global.data(), group.data());
  }
  // A work-group shape this kernel can run with on the queue's device: `local` halved, the last
  // dimension above 1 first, until it fits.
  template <size_t Dims>
  std::array<size_t, Dims> fitted(const Queue& queue, std::array<size_t, Dims> local) const {
    const size_t limit = std::max<size_t>(maxWorkGroupSize(queue.context().device().device), 1);
    auto items = [&] {
      size_t n = 1;
      for (size_t l : local) n *= l;
      return n;
    };
    while (items() > limit) {
      size_t d = Dims - 1;
      while (d > 0 && local[d] == 1) --d;
      local[d] /= 2;
    }
    return local;
  }
  // The largest work-group this kernel can run with on the device (asked once).
  size_t maxWorkGroupSize(cl_device_id device) const;
  // A work-group size for a tree reduction in local memory: `preferred` (a power of two) halved
  // until the kernel and the device's local memory, at localBytesPerItem an item, allow it.
  size_t reductionGroupSize(const DeviceEntry& device, size_t preferred, size_t localBytesPerItem) const;
  const std::string& name() const { return name_; }

 private:
  void launch(Queue& queue, int dims, const size_t* global, const size_t* local);
  void setRaw(cl_uint index, size_t bytes, const void* value);
  void setArg(cl_uint index, const Buffer& buffer) {
    const cl_mem mem = memOf(buffer);
    setRaw(index, sizeof mem, &mem);
  }
  void setArg(cl_uint index, cl_mem mem) { setRaw(index, sizeof mem, &mem); }
  void setArg(cl_uint index, const LocalBytes& local) { setRaw(index, local.bytes, nullptr); }
  template <class T>
  void setArg(cl_uint index, const T& value) {
    static_assert(std::is_trivially_copyable_v<T>, "kernel arguments are plain values");
    setRaw(index, sizeof(T), &value);
  }

  cl_kernel kernel_ = nullptr;
  std::string name_;
  mutable size_t maxWorkGroupSize_ = 0;
};

// A reduction's partial sums (one per work-group or per row, each of a fixed number of values):
// written by the kernel into get(), in double on devices with cl_khr_fp64 (whose programs are
// built with defines() to match), else float; read back in one blocking read and added here, in
// double, partial after partial, so the total does not depend on how the device scheduled groups.
class PartialSums {
 public:
  PartialSums(std::shared_ptr<Queue> queue, bool inDouble);
  // "-DREDUCE_IN_DOUBLE=1" where the sums are double, else "": for the program's build.
  std::string defines() const { return sumBytes_ == sizeof(double) ? "-DREDUCE_IN_DOUBLE=1" : ""; }
  size_t sumBytes() const { return sumBytes_; }
  // Room for `values` sums on the device and here (kept when there is).
  void reserve(size_t values);
  cl_mem get() const { return buffer_ ? buffer_->get() : nullptr; }
  // Reads `count` partials of N values (partial p's value k at p * N + k) and adds them up.
  template <size_t N>
  std::array<double, N> total(size_t count) {
    read(count * N);
    std::array<double, N> sums{};
    for (size_t p = 0; p < count; ++p)
      for (size_t k = 0; k < N; ++k) sums[k] += value(p * N + k);
    return sums;
  }

 private:
  void read(size_t values);
  double value(size_t i) const;
  std::shared_ptr<Queue> queue_;
  size_t sumBytes_;
  std::unique_ptr<DeviceBuffer> buffer_;
  std::vector<unsigned char> host_;
};

}  // namespace slamperf::opencl
