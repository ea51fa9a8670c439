#include "opencl/runtime.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include <sys/mman.h>

#include <fmt/format.h>

#include "opencl/embedded_sources.h"

namespace slamperf::opencl {

const char* errorName(cl_int status) {
  switch (status) {
#define SLAMPERF_CL_ERROR(code) \
  case code: return #code;
    SLAMPERF_CL_ERROR(CL_SUCCESS)
    SLAMPERF_CL_ERROR(CL_DEVICE_NOT_FOUND)
    SLAMPERF_CL_ERROR(CL_DEVICE_NOT_AVAILABLE)
    SLAMPERF_CL_ERROR(CL_COMPILER_NOT_AVAILABLE)
    SLAMPERF_CL_ERROR(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    SLAMPERF_CL_ERROR(CL_OUT_OF_RESOURCES)
    SLAMPERF_CL_ERROR(CL_OUT_OF_HOST_MEMORY)
    SLAMPERF_CL_ERROR(CL_PROFILING_INFO_NOT_AVAILABLE)
    SLAMPERF_CL_ERROR(CL_BUILD_PROGRAM_FAILURE)
    SLAMPERF_CL_ERROR(CL_INVALID_VALUE)
    SLAMPERF_CL_ERROR(CL_INVALID_DEVICE)
    SLAMPERF_CL_ERROR(CL_INVALID_PLATFORM)
    SLAMPERF_CL_ERROR(CL_INVALID_CONTEXT)
    SLAMPERF_CL_ERROR(CL_INVALID_COMMAND_QUEUE)
    SLAMPERF_CL_ERROR(CL_INVALID_MEM_OBJECT)
    SLAMPERF_CL_ERROR(CL_INVALID_BUILD_OPTIONS)
    SLAMPERF_CL_ERROR(CL_INVALID_PROGRAM)
    SLAMPERF_CL_ERROR(CL_INVALID_PROGRAM_EXECUTABLE)
    SLAMPERF_CL_ERROR(CL_INVALID_KERNEL_NAME)
    SLAMPERF_CL_ERROR(CL_INVALID_KERNEL)
    SLAMPERF_CL_ERROR(CL_INVALID_ARG_INDEX)
    SLAMPERF_CL_ERROR(CL_INVALID_ARG_VALUE)
    SLAMPERF_CL_ERROR(CL_INVALID_ARG_SIZE)
    SLAMPERF_CL_ERROR(CL_INVALID_KERNEL_ARGS)
    SLAMPERF_CL_ERROR(CL_INVALID_WORK_DIMENSION)
    SLAMPERF_CL_ERROR(CL_INVALID_WORK_GROUP_SIZE)
    SLAMPERF_CL_ERROR(CL_INVALID_WORK_ITEM_SIZE)
    SLAMPERF_CL_ERROR(CL_INVALID_GLOBAL_WORK_SIZE)
    SLAMPERF_CL_ERROR(CL_INVALID_EVENT)
    SLAMPERF_CL_ERROR(CL_INVALID_OPERATION)
    SLAMPERF_CL_ERROR(CL_INVALID_BUFFER_SIZE)
    SLAMPERF_CL_ERROR(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)
#undef SLAMPERF_CL_ERROR
    case -1001: return "CL_PLATFORM_NOT_FOUND_KHR";
    default: return "an unknown OpenCL error";
  }
}

void check(cl_int status, const char* what) {
  if (status != CL_SUCCESS)
    throw Error(fmt::format("OpenCL: {} failed: {} ({})", what, errorName(status), status));
}

// ---- platforms and devices ----------------------------------------------------------------------

namespace {

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\0' || std::isspace(static_cast<unsigned char>(s.back())))) s.pop_back();
  const size_t first = s.find_first_not_of(' ');
  return first == std::string::npos ? std::string() : s.substr(first);
}

// A string from clGet*Info: query(size, buffer, &size) asked once for the size, then for the text.
template <class Query>
std::string infoString(Query query) {
  size_t bytes = 0;
  if (query(0, nullptr, &bytes) != CL_SUCCESS) return "?";
  std::string s(bytes, '\0');
  query(bytes, s.data(), nullptr);
  return trimmed(s);
}

std::string platformString(cl_platform_id platform, cl_platform_info what) {
  return infoString([&](size_t n, void* out, size_t* size) { return clGetPlatformInfo(platform, what, n, out, size); });
}

std::string deviceString(cl_device_id device, cl_device_info what) {
  return infoString([&](size_t n, void* out, size_t* size) { return clGetDeviceInfo(device, what, n, out, size); });
}

template <class T>
T deviceValue(cl_device_id device, cl_device_info what) {
  T value{};
  clGetDeviceInfo(device, what, sizeof value, &value, nullptr);
  return value;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

std::string foundList(const Enumeration& e) {
  if (e.devices.empty()) return e.problem;
  std::string list = "found:";
  for (const DeviceEntry& d : e.devices) list += fmt::format("\n  {}: {}", d.index, d.summary());
  return list;
}

}  // namespace

std::string DeviceEntry::typeName() const {
  if (type & CL_DEVICE_TYPE_GPU) return "GPU";
  if (type & CL_DEVICE_TYPE_CPU) return "CPU";
  if (type & CL_DEVICE_TYPE_ACCELERATOR) return "accelerator";
  return "other";
}

std::string DeviceEntry::divideSqrt() const {
  return correctlyRoundedDivideSqrt
             ? "IEEE divide/sqrt"
             : "divide/sqrt not correctly rounded (up to 2.5/3 ulp): results may differ from cpp";
}

std::string DeviceEntry::summary() const {
  return fmt::format("{} ({}, {}, {} compute units, {:.1f} GiB, {}, driver {}, {})", name, platformName,
                     typeName(), computeUnits, double(globalMemory) / double(1ull << 30), openclC,
                     driverVersion, divideSqrt());
}

const Enumeration& enumerate() {
  static const Enumeration found = [] {
    Enumeration e;
    cl_uint platformCount = 0;
    const cl_int status = clGetPlatformIDs(0, nullptr, &platformCount);
    if (status != CL_SUCCESS || platformCount == 0) {
      e.problem = fmt::format(
          "no OpenCL platform found ({}): the OpenCL loader found no vendor driver (*.icd files in "
          "/etc/OpenCL/vendors, or in the folder OCL_ICD_VENDORS names); scripts/setup.sh installs PoCL, "
          "scripts/opencl-nvidia.sh sets up NVIDIA's",
          status == CL_SUCCESS ? "0 platforms" : errorName(status));
      return e;
    }
    std::vector<cl_platform_id> platforms(platformCount);
    clGetPlatformIDs(platformCount, platforms.data(), nullptr);
    for (cl_platform_id p : platforms) {
      cl_uint deviceCount = 0;
      if (clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 0, nullptr, &deviceCount) != CL_SUCCESS) deviceCount = 0;
      e.platforms.push_back(fmt::format("{} ({}): {} device{}", platformString(p, CL_PLATFORM_NAME),
                                        platformString(p, CL_PLATFORM_VERSION), deviceCount,
                                        deviceCount == 1 ? "" : "s"));
      if (deviceCount == 0) {
        e.platformsWithoutDevices.push_back(fmt::format("{} ({})", platformString(p, CL_PLATFORM_NAME),
                                                        platformString(p, CL_PLATFORM_VERSION)));
        continue;
      }
      std::vector<cl_device_id> ids(deviceCount);
      clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, deviceCount, ids.data(), nullptr);
      for (cl_device_id id : ids) {
        DeviceEntry d;
        d.index = int(e.devices.size());
        d.platform = p;
        d.device = id;
        d.platformName = platformString(p, CL_PLATFORM_NAME);
        d.platformVendor = platformString(p, CL_PLATFORM_VENDOR);
        d.platformVersion = platformString(p, CL_PLATFORM_VERSION);
        d.name = deviceString(id, CL_DEVICE_NAME);
        d.vendor = deviceString(id, CL_DEVICE_VENDOR);
        d.version = deviceString(id, CL_DEVICE_VERSION);
        d.driverVersion = deviceString(id, CL_DRIVER_VERSION);
        d.openclC = deviceString(id, CL_DEVICE_OPENCL_C_VERSION);
        d.type = deviceValue<cl_device_type>(id, CL_DEVICE_TYPE);
        d.computeUnits = deviceValue<cl_uint>(id, CL_DEVICE_MAX_COMPUTE_UNITS);
        d.globalMemory = deviceValue<cl_ulong>(id, CL_DEVICE_GLOBAL_MEM_SIZE);
        d.localMemory = deviceValue<cl_ulong>(id, CL_DEVICE_LOCAL_MEM_SIZE);
        d.maxAllocation = deviceValue<cl_ulong>(id, CL_DEVICE_MAX_MEM_ALLOC_SIZE);
        d.maxWorkGroupSize = deviceValue<size_t>(id, CL_DEVICE_MAX_WORK_GROUP_SIZE);
        d.correctlyRoundedDivideSqrt = (deviceValue<cl_device_fp_config>(id, CL_DEVICE_SINGLE_FP_CONFIG) &
                                        CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT) != 0;
        d.fp64 = deviceValue<cl_device_fp_config>(id, CL_DEVICE_DOUBLE_FP_CONFIG) != 0;
        e.devices.push_back(std::move(d));
      }
    }
    if (e.devices.empty())
      e.problem = fmt::format("no OpenCL device found on {} platform{}: {}", platformCount,
                              platformCount == 1 ? "" : "s", fmt::join(e.platforms, "; "));
    return e;
  }();
  return found;
}

const DeviceEntry& selectDevice(const std::string& selector) {
  const Enumeration& e = enumerate();
  if (e.devices.empty()) throw Error(fmt::format("OpenCL: {}", e.problem));
  if (selector.empty()) {
    for (const DeviceEntry& d : e.devices)
      if (d.isGpu()) return d;
    return e.devices.front();
  }
  if (std::all_of(selector.begin(), selector.end(), [](unsigned char c) { return std::isdigit(c); })) {
    const unsigned long index = std::strtoul(selector.c_str(), nullptr, 10);
    if (selector.size() < 10 && index < e.devices.size()) return e.devices[index];
    throw Error(fmt::format("OpenCL device {} does not exist (devices are numbered from 0); {}", selector,
                            foundList(e)));
  }
  const std::string wanted = lower(selector);
  for (const DeviceEntry& d : e.devices)
    for (const std::string* text : {&d.name, &d.platformName, &d.platformVendor})
      if (lower(*text).find(wanted) != std::string::npos) return d;
  throw Error(
      fmt::format("no OpenCL device matches '{}' (by index, or a part of the device, platform or vendor "
                  "name); {}",
                  selector, foundList(e)));
}

bool cpuLayout(const DeviceEntry& device) {
  if (const char* layout = std::getenv("SLAMPERF_OPENCL_LAYOUT"); layout && *layout) {
    if (std::string(layout) != "cpu" && std::string(layout) != "gpu")
      throw Error(fmt::format("SLAMPERF_OPENCL_LAYOUT={}: expected cpu or gpu", layout));
    return std::string(layout) == "cpu";
  }
  return device.isCpu();
}

// ---- sources and programs -------------------------------------------------------------------------

std::vector<SourceFile> programSources(const std::vector<std::string>& names, std::string& origin) {
  std::vector<SourceFile> sources;
  const char* folders = std::getenv("SLAMPERF_OPENCL_SOURCES");
  if (folders && *folders) {
    origin = folders;
    std::vector<std::string> searched;
    for (size_t start = 0, end;; start = end + 1) {
      end = std::min(origin.find(':', start), origin.size());
      if (end > start) searched.push_back(origin.substr(start, end - start));
      if (end == origin.size()) break;
    }
    for (const std::string& name : names) {
      std::ifstream in;
      for (const std::string& folder : searched) {
        in.open(folder + "/" + name, std::ios::binary);
        if (in) break;
        in.clear();
      }
      if (!in.is_open())
        throw Error(fmt::format("OpenCL: cannot read {} in {} (SLAMPERF_OPENCL_SOURCES={} must hold {})", name,
                                fmt::join(searched, " or "), folders, fmt::join(names, ", ")));
      std::ostringstream text;
      text << in.rdbuf();
      sources.push_back({name, text.str()});
    }
    return sources;
  }
  origin = "embedded";
  for (const std::string& name : names) {
    const EmbeddedSource* found = nullptr;
    for (size_t i = 0; i < kEmbeddedSourceCount; ++i)
      if (name == kEmbeddedSources[i].name) found = &kEmbeddedSources[i];
    if (!found)
      throw Error(fmt::format("OpenCL: {} was not embedded at build time (see opencl.cmake)", name));
    sources.push_back({name, found->text});
  }
  return sources;
}

Context::Context(const DeviceEntry& device) : device_(device) {
  const cl_context_properties properties[] = {CL_CONTEXT_PLATFORM, cl_context_properties(device.platform), 0};
  cl_int status = CL_SUCCESS;
  context_ = clCreateContext(properties, 1, &device.device, nullptr, nullptr, &status);
  check(status, "clCreateContext");
}

Context::~Context() {
  for (auto& [key, program] : programs_) clReleaseProgram(program);
  if (context_) clReleaseContext(context_);
}

std::string Context::buildOptions() const {
  // The kernels must compute what the C++ reference computes, so never -cl-fast-relaxed-math,
  // -cl-unsafe-math-optimizations, -cl-mad-enable (multiply-adds of lower precision) or
  // -cl-denorms-are-zero; the sources turn FP_CONTRACT off themselves. By default OpenCL lets
  // float division be off by 2.5 ulp and sqrt by 3 (GPU drivers use such approximations), so ask
  // for IEEE ones wherever the device offers them (the option is not allowed where it does not).
  std::string options = "-cl-std=CL1.2";
  if (device_.correctlyRoundedDivideSqrt) options += " -cl-fp32-correctly-rounded-divide-sqrt";
  return options;
}

cl_program Context::program(const std::vector<SourceFile>& sources, const std::string& origin,
                            const std::string& defines) {
  const std::string options = defines.empty() ? buildOptions() : buildOptions() + " " + defines;
  // #line restarts the numbering per file, so build logs point into the right .cl file.
  std::vector<std::string> texts;
  std::string key = options;
  std::vector<std::string> names;
  for (const SourceFile& s : sources) {
    texts.push_back(fmt::format("#line 1 \"{}\"\n{}\n", s.name, s.text));
    key += '\n' + texts.back();
    names.push_back(s.name);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [builtKey, built] : programs_)
    if (builtKey == key) return built;

  std::vector<const char*> strings;
  std::vector<size_t> lengths;
  for (const std::string& t : texts) {
    strings.push_back(t.c_str());
    lengths.push_back(t.size());
  }
  cl_int status = CL_SUCCESS;
  cl_program program =
      clCreateProgramWithSource(context_, cl_uint(strings.size()), strings.data(), lengths.data(), &status);
  check(status, "clCreateProgramWithSource");
  status = clBuildProgram(program, 1, &device_.device, options.c_str(), nullptr, nullptr);
  if (status != CL_SUCCESS) {
    size_t bytes = 0;
    clGetProgramBuildInfo(program, device_.device, CL_PROGRAM_BUILD_LOG, 0, nullptr, &bytes);
    std::string log(bytes, '\0');
    clGetProgramBuildInfo(program, device_.device, CL_PROGRAM_BUILD_LOG, bytes, log.data(), nullptr);
    clReleaseProgram(program);
    throw Error(fmt::format("OpenCL: building {} ({}) for {} with '{}' failed: {} ({}); build log:\n{}",
                            fmt::join(names, ", "), origin, device_.name, options, errorName(status), status,
                            trimmed(log)));
  }
  programs_.emplace_back(key, program);
  return program;
}

std::shared_ptr<Context> contextFor(const DeviceEntry& device) {
  // Never destroyed: releasing OpenCL objects from static destructors races the drivers' own
  // teardown at exit.
  static auto* mutex = new std::mutex;
  static auto* contexts = new std::map<cl_device_id, std::shared_ptr<Context>>;
  std::lock_guard<std::mutex> lock(*mutex);
  std::shared_ptr<Context>& context = (*contexts)[device.device];
  if (!context) context = std::make_shared<Context>(device);
  return context;
}

// ---- queue, buffers, timer, device ----------------------------------------------------------------

Queue::Queue(std::shared_ptr<Context> context) : context_(std::move(context)) {
  cl_int status = CL_SUCCESS;
  queue_ =
      clCreateCommandQueue(context_->get(), context_->device().device, CL_QUEUE_PROFILING_ENABLE, &status);
  check(status, "clCreateCommandQueue");
}

Queue::~Queue() {
  clFinish(queue_);
  clReleaseCommandQueue(queue_);
}

cl_event* Queue::event() {
  if (!recorder_) return nullptr;
  recorder_->commandStarts();
  return &pending_;
}

void Queue::enqueued() {
  if (recorder_ && pending_) recorder_->record(pending_);
  pending_ = nullptr;
}

void Queue::finish() { check(clFinish(queue_), "clFinish"); }

DeviceBuffer::DeviceBuffer(std::shared_ptr<Queue> queue, size_t bytes)
    : Buffer(bytes), queue_(std::move(queue)) {
  const DeviceEntry& device = queue_->context().device();
  if (bytes > device.maxAllocation)
    throw Error(
        fmt::format("OpenCL: a buffer of {} bytes exceeds the largest allocation {} allows ({} bytes)", bytes,
                    device.name, device.maxAllocation));
  // A CPU device's memory is host memory: large buffers are allocated here, 2 MiB aligned and on
  // huge pages, as the CPU backends' are (cpp/host_device.cpp says why: the volume's rays and
  // columns stride through it a page at a time), and given to the runtime to use in place.
  // The runtime frees nothing of it; the destructor callback does, once the buffer is gone.
  constexpr size_t kHuge = size_t(2) << 20;
  void* host = nullptr;
  cl_mem_flags flags = CL_MEM_READ_WRITE;
  if (device.isCpu() && bytes >= kHuge) {
    host = std::aligned_alloc(kHuge, (bytes + kHuge - 1) / kHuge * kHuge);
    if (!host)
      throw Error(fmt::format("OpenCL: out of host memory allocating {} bytes for {}", bytes, device.name));
#ifdef MADV_HUGEPAGE
    madvise(host, (bytes + kHuge - 1) / kHuge * kHuge, MADV_HUGEPAGE);  // a hint: failure is harmless
#endif
    flags |= CL_MEM_USE_HOST_PTR;
  }
  cl_int status = CL_SUCCESS;
  mem_ = clCreateBuffer(queue_->context().get(), flags, std::max<size_t>(bytes, 1), host, &status);
  if (status == CL_SUCCESS && host) {
    status = clSetMemObjectDestructorCallback(
        mem_, [](cl_mem, void* p) { std::free(p); }, host);
    if (status != CL_SUCCESS) std::free(host);  // not registered: the buffer is released below
  }
  if (status != CL_SUCCESS) {
    if (mem_)
      clReleaseMemObject(mem_);
    else
      std::free(host);
    mem_ = nullptr;
  }
  if (status == CL_MEM_OBJECT_ALLOCATION_FAILURE || status == CL_OUT_OF_RESOURCES ||
      status == CL_OUT_OF_HOST_MEMORY)
    throw Error(fmt::format("OpenCL: out of device memory allocating {} bytes on {}", bytes, device.name));
  check(status, "clCreateBuffer");
}

DeviceBuffer::~DeviceBuffer() {
  if (mem_) clReleaseMemObject(mem_);
}

void DeviceBuffer::write(const void* src) {
  if (bytes() == 0) return;
  check(clEnqueueWriteBuffer(queue_->get(), mem_, CL_TRUE, 0, bytes(), src, 0, nullptr, queue_->event()),
        "clEnqueueWriteBuffer");
  queue_->enqueued();
}

void DeviceBuffer::read(void* dst) const {
  if (bytes() == 0) return;
  check(clEnqueueReadBuffer(queue_->get(), mem_, CL_TRUE, 0, bytes(), dst, 0, nullptr, queue_->event()),
        "clEnqueueReadBuffer");
  queue_->enqueued();
}

Timer::Timer(std::shared_ptr<Queue> queue, int kernels, TimingMode mode)
    : queue_(std::move(queue)), mode_(mode), ms_(kernels, 0.0), calls_(kernels, 0) {}

Timer::~Timer() {
  if (queue_->recorder() == this) queue_->setRecorder(nullptr);
  releaseEvents();
}

void Timer::begin(int kernel) {
  if (mode_ == TimingMode::sync)
    queue_->finish();  // nothing earlier may count
  else
    queue_->setRecorder(this);
  current_ = kernel;
  eventsAtBegin_ = events_.size();
  hostLeadMs_ = 0;
  leadTaken_ = false;
  start_ = std::chrono::steady_clock::now();
}

void Timer::commandStarts() {
  if (leadTaken_) return;
  leadTaken_ = true;
  hostLeadMs_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
}

void Timer::record(cl_event event) { events_.push_back({current_, event}); }

void Timer::end(int kernel) {
  if (mode_ == TimingMode::sync)
    queue_->finish();
  else
    queue_->setRecorder(nullptr);
  if (mode_ == TimingMode::sync || events_.size() == eventsAtBegin_)
    ms_[kernel] +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  else
    ms_[kernel] += hostLeadMs_;
  ++calls_[kernel];
  current_ = -1;
}

void Timer::collect(std::vector<double>& ms, std::vector<int>& calls) {
  if (!events_.empty()) {
    std::vector<cl_event> wait;
    for (const Recorded& r : events_) wait.push_back(r.event);
    check(clWaitForEvents(cl_uint(wait.size()), wait.data()), "clWaitForEvents");
    for (const Recorded& r : events_) {
      cl_ulong start = 0, end = 0;
      check(clGetEventProfilingInfo(r.event, CL_PROFILING_COMMAND_START, sizeof start, &start, nullptr),
            "clGetEventProfilingInfo");
      check(clGetEventProfilingInfo(r.event, CL_PROFILING_COMMAND_END, sizeof end, &end, nullptr),
            "clGetEventProfilingInfo");
      ms_[r.kernel] += end > start ? double(end - start) * 1e-6 : 0.0;
    }
    releaseEvents();
  }
  ms = ms_;
  calls = calls_;
  std::fill(ms_.begin(), ms_.end(), 0.0);
  std::fill(calls_.begin(), calls_.end(), 0);
}

void Timer::releaseEvents() {
  for (const Recorded& r : events_) clReleaseEvent(r.event);
  events_.clear();
}

OpenCLDevice::OpenCLDevice(std::shared_ptr<Queue> queue) : queue_(std::move(queue)) {}

DeviceInfo OpenCLDevice::info() const {
  const DeviceEntry& d = entry();
  return {"opencl", d.name,
          fmt::format("OpenCL device {}: {} on {} ({}), {} compute units, {:.1f} GiB, {}, driver {}, {}",
                      d.index, d.typeName(), d.platformName, d.platformVersion, d.computeUnits,
                      double(d.globalMemory) / double(1ull << 30), d.openclC, d.driverVersion,
                      d.divideSqrt())};
}

// OpenCL tells a device's memory in all, not what is free, and the largest buffer it allocates.
std::optional<DeviceMemory> OpenCLDevice::memory() const {
  const DeviceEntry& d = entry();
  return DeviceMemory{d.globalMemory, d.maxAllocation,
                      fmt::format("OpenCL device {}'s global memory and CL_DEVICE_MAX_MEM_ALLOC_SIZE", d.index)};
}

std::unique_ptr<Buffer> OpenCLDevice::allocate(size_t bytes) {
  return std::make_unique<DeviceBuffer>(queue_, bytes);
}

std::unique_ptr<KernelTimer> OpenCLDevice::makeTimer(int kernels, TimingMode mode) {
  return std::make_unique<Timer>(queue_, kernels, mode);
}

// ---- kernels ---------------------------------------------------------------------------------------

Kernel::Kernel(cl_program program, const char* name) : name_(name) {
  cl_int status = CL_SUCCESS;
  kernel_ = clCreateKernel(program, name, &status);
  if (status != CL_SUCCESS)
    throw Error(
        fmt::format("OpenCL: kernel '{}' is not in the program: {} ({})", name, errorName(status), status));
}

Kernel::~Kernel() {
  if (kernel_) clReleaseKernel(kernel_);
}

Kernel::Kernel(Kernel&& other) noexcept
    : kernel_(other.kernel_), name_(std::move(other.name_)), maxWorkGroupSize_(other.maxWorkGroupSize_) {
  other.kernel_ = nullptr;
}

Kernel& Kernel::operator=(Kernel&& other) noexcept {
  std::swap(kernel_, other.kernel_);
  std::swap(name_, other.name_);
  std::swap(maxWorkGroupSize_, other.maxWorkGroupSize_);
  return *this;
}

void Kernel::setRaw(cl_uint index, size_t bytes, const void* value) {
  const cl_int status = clSetKernelArg(kernel_, index, bytes, value);
  if (status != CL_SUCCESS)
    throw Error(fmt::format("OpenCL: setting argument {} of kernel '{}' failed: {} ({})", index, name_,
                            errorName(status), status));
}

void Kernel::launch(Queue& queue, int dims, const size_t* global, const size_t* local) {
  size_t padded[3];
  for (int i = 0; i < dims; ++i) {
    if (global[i] == 0) return;  // an empty range: nothing to do (OpenCL rejects it)
    padded[i] = (global[i] + local[i] - 1) / local[i] * local[i];
  }
  const cl_int status = clEnqueueNDRangeKernel(queue.get(), kernel_, cl_uint(dims), nullptr, padded, local, 0,
                                               nullptr, queue.event());
  if (status != CL_SUCCESS)
    throw Error(
        fmt::format("OpenCL: launching kernel '{}' failed: {} ({})", name_, errorName(status), status));
  queue.enqueued();
}

size_t Kernel::maxWorkGroupSize(cl_device_id device) const {
  if (maxWorkGroupSize_ == 0)
    check(clGetKernelWorkGroupInfo(kernel_, device, CL_KERNEL_WORK_GROUP_SIZE, sizeof maxWorkGroupSize_,
                                   &maxWorkGroupSize_, nullptr),
          "clGetKernelWorkGroupInfo");
  return maxWorkGroupSize_;
}

size_t Kernel::reductionGroupSize(const DeviceEntry& device, size_t preferred, size_t localBytesPerItem) const {
  const size_t limit =
      std::min(maxWorkGroupSize(device.device), size_t(device.localMemory / std::max<size_t>(localBytesPerItem, 1)));
  size_t items = preferred;
  while (items > 1 && items > limit) items /= 2;
  return items;
}

// ---- reductions' partial sums ----

PartialSums::PartialSums(std::shared_ptr<Queue> queue, bool inDouble)
    : queue_(std::move(queue)), sumBytes_(inDouble ? sizeof(double) : sizeof(float)) {}

void PartialSums::reserve(size_t values) {
  const size_t bytes = std::max<size_t>(values, 1) * sumBytes_;
  if (buffer_ && buffer_->bytes() >= bytes) return;
  buffer_ = std::make_unique<DeviceBuffer>(queue_, bytes);
  host_.resize(bytes);
}

void PartialSums::read(size_t values) {
  if (values == 0) return;
  if (!buffer_ || values * sumBytes_ > buffer_->bytes())
    throw Error(fmt::format("OpenCL: reading {} partial sums from a buffer reserved for fewer", values));
  check(clEnqueueReadBuffer(queue_->get(), buffer_->get(), CL_TRUE, 0, values * sumBytes_, host_.data(), 0,
                            nullptr, queue_->event()),
        "clEnqueueReadBuffer (partial sums)");
  queue_->enqueued();
}

double PartialSums::value(size_t i) const {
  if (sumBytes_ == sizeof(double)) {
    double v;
    std::memcpy(&v, host_.data() + i * sizeof v, sizeof v);
    return v;
  }
  float v;
  std::memcpy(&v, host_.data() + i * sizeof v, sizeof v);
  return v;
}

}  // namespace slamperf::opencl
