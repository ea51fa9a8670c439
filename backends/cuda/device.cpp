#include "cuda/device.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <utility>

#include "cuda/kfusion.h"

namespace slamperf::cuda {

namespace rt {
void throwError(const std::string& message) { throw Error(message); }
}  // namespace rt

// ---- context --------------------------------------------------------------------------------------

Context::Context(int device) : device_(device) {
  rt::useDevice(device);
  properties_ = rt::properties(device);
  stream_ = rt::createStream();
}

Context::~Context() {
  if (rt::tryUseDevice(device_)) rt::destroyStream(stream_);
}

void Context::synchronize(const std::string& what) const {
  rt::useDevice(device_);
  rt::synchronize(stream_, what);
}

// ---- memory ---------------------------------------------------------------------------------------

template <MemoryKind kind>
OwnedMemory<kind>::OwnedMemory(std::shared_ptr<const Context> context, size_t bytes, const std::string& what)
    : context_(std::move(context)), bytes_(bytes) {
  if (bytes == 0) return;
  context_->makeCurrent();
  data_ = kind == MemoryKind::device ? rt::deviceMalloc(bytes, what) : rt::hostMalloc(bytes, what);
}

template <MemoryKind kind>
OwnedMemory<kind>& OwnedMemory<kind>::operator=(OwnedMemory&& other) noexcept {
  if (this != &other) {
    release();
    context_ = std::move(other.context_);
    data_ = other.data_;
    bytes_ = other.bytes_;
    other.data_ = nullptr;
    other.bytes_ = 0;
  }
  return *this;
}

template <MemoryKind kind>
void OwnedMemory<kind>::release() noexcept {
  if (data_ && rt::tryUseDevice(context_->device())) {
    if (kind == MemoryKind::device) rt::deviceFree(data_, context_->stream());
    else rt::hostFree(data_, context_->stream());
  }
  data_ = nullptr;
}

template class OwnedMemory<MemoryKind::device>;
template class OwnedMemory<MemoryKind::pinned>;

CudaBuffer::CudaBuffer(std::shared_ptr<const Context> context, size_t bytes)
    : Buffer(bytes), context_(context), memory_(std::move(context), bytes, "allocating a buffer") {}

void CudaBuffer::write(const void* src) {
  if (bytes() == 0) return;
  context_->makeCurrent();
  rt::copyToDevice(memory_.get(), src, bytes(), context_->stream(), "Buffer::write");
  rt::synchronize(context_->stream(), "Buffer::write");
}

void CudaBuffer::read(void* dst) const {
  if (bytes() == 0) return;
  context_->makeCurrent();
  rt::copyToHost(dst, memory_.get(), bytes(), context_->stream(), "Buffer::read");
  rt::synchronize(context_->stream(), "Buffer::read");
}

void CudaBuffer::swapMemory(DeviceMemory& other) {
  if (other.bytes() != memory_.bytes())
    throw Error(fmt::format("cuda backend: swapping a buffer of {} bytes with memory of {}", memory_.bytes(),
                            other.bytes()));
  std::swap(memory_, other);
}

void* deviceAddress(const Buffer& buffer) {
  const auto* cuda = dynamic_cast<const CudaBuffer*>(&buffer);
  if (!cuda) throw Error("cuda backend: given a buffer that another backend allocated");
  return cuda->data();
}

// ---- timer ----------------------------------------------------------------------------------------

namespace {
// Created up front so that the first frames do not pay for event creation; a KinectFusion frame
// with the default 19 ICP iterations records about 70 pairs.
constexpr size_t kInitialRecords = 256;
// A caller that never collects (a benchmark loop) must not grow the pool without end: past this
// many pairs the timer waits for them and keeps their sums for the next collect().
constexpr size_t kMaxRecords = 4096;
}  // namespace

CudaTimer::CudaTimer(std::shared_ptr<const Context> context, std::vector<std::string> kernelNames,
                     TimingMode mode)
    : context_(std::move(context)),
      names_(std::move(kernelNames)),
      mode_(mode),
      open_(names_.size(), -1),
      ms_(names_.size(), 0.0),
      calls_(names_.size(), 0),
      hostStart_(names_.size()) {
  if (mode_ != TimingMode::events) return;
  context_->makeCurrent();
  records_.resize(kInitialRecords);
  for (Record& r : records_) {
    r.start = rt::createEvent(true, "creating timer events");
    r.stop = rt::createEvent(true, "creating timer events");
  }
}

CudaTimer::~CudaTimer() {
  if (!rt::tryUseDevice(context_->device())) return;
  for (Record& r : records_) {
    rt::destroyEvent(r.start);
    rt::destroyEvent(r.stop);
  }
}

const std::string& CudaTimer::name(int kernel) const {
  static const std::string unknown = "a kernel";
  return kernel >= 0 && size_t(kernel) < names_.size() ? names_[kernel] : unknown;
}

void CudaTimer::checkIndex(int kernel) const {
  if (kernel < 0 || size_t(kernel) >= names_.size())
    throw Error(fmt::format("cuda timer: kernel index {} out of range (made for {})", kernel, names_.size()));
}

CudaTimer::Record& CudaTimer::nextRecord() {
  if (used_ == kMaxRecords) drain();
  if (used_ == records_.size()) {
    Record r;
    r.start = rt::createEvent(true, "creating timer events");
    r.stop = rt::createEvent(true, "creating timer events");
    records_.push_back(r);
  }
  return records_[used_++];
}

void CudaTimer::begin(int kernel) {
  checkIndex(kernel);
  context_->makeCurrent();
  if (mode_ == TimingMode::sync) {
    rt::synchronizeDevice(fmt::format("the work before {}", name(kernel)));
    hostStart_[kernel] = std::chrono::steady_clock::now();
    return;
  }
  Record& r = nextRecord();
  r.kernel = kernel;
  r.stopped = false;
  rt::record(r.start, context_->stream(), fmt::format("timing {}", name(kernel)));
  open_[kernel] = int(&r - records_.data());
}

void CudaTimer::end(int kernel) {
  checkIndex(kernel);
  context_->makeCurrent();
  if (mode_ == TimingMode::sync) {
    rt::synchronizeDevice(name(kernel));
    ms_[kernel] +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - hostStart_[kernel])
            .count();
    ++calls_[kernel];
    return;
  }
  const int index = open_[kernel];
  if (index < 0) throw Error(fmt::format("cuda timer: end({}) without begin", name(kernel)));
  Record& r = records_[size_t(index)];
  rt::record(r.stop, context_->stream(), fmt::format("timing {}", name(kernel)));
  r.stopped = true;
  open_[kernel] = -1;
}

void CudaTimer::drain() {
  if (used_ == 0) return;
  // Events complete in stream order: waiting for the last one recorded waits for all.
  const Record* last = nullptr;
  for (size_t i = 0; i < used_; ++i)
    if (records_[i].stopped) last = &records_[i];
  if (last)
    rt::waitFor(last->stop, fmt::format("the frame's kernels (the last timed: {})", name(last->kernel)));
  for (size_t i = 0; i < used_; ++i) {
    const Record& r = records_[i];
    if (!r.stopped) continue;  // still open (collected mid-kernel) or abandoned by an exception
    ms_[r.kernel] += rt::elapsedMs(r.start, r.stop, fmt::format("timing {}", name(r.kernel)));
    ++calls_[r.kernel];
  }
  // A kernel still open keeps its record: move it to the front of the pool.
  size_t kept = 0;
  for (size_t k = 0; k < open_.size(); ++k) {
    if (open_[k] < 0) continue;
    const int from = open_[k];
    for (int& other : open_)  // whichever open record sits at `kept` moves to `from`
      if (other == int(kept)) other = from;
    std::swap(records_[kept], records_[size_t(from)]);
    open_[k] = int(kept++);
  }
  used_ = kept;
}

void CudaTimer::add(int kernel, double ms, int calls) {
  checkIndex(kernel);
  ms_[kernel] += ms;
  calls_[kernel] += calls;
}

void CudaTimer::collect(std::vector<double>& ms, std::vector<int>& calls) {
  if (mode_ == TimingMode::events) {
    context_->makeCurrent();
    drain();
  }
  ms = ms_;
  calls = calls_;
  std::fill(ms_.begin(), ms_.end(), 0.0);
  std::fill(calls_.begin(), calls_.end(), 0);
}

// ---- device -----------------------------------------------------------------------------------------

std::string describeDevice(const rt::DeviceProperties& p) {
  return fmt::format("{} ({} SMs, {:.1f} GiB, compute capability {}.{})", p.name, p.multiprocessors,
                     double(p.memoryBytes) / double(1ull << 30), p.major, p.minor);
}

namespace {

std::string versionText(int v) { return fmt::format("{}.{}", v / 1000, v % 1000 / 10); }

}  // namespace

CudaDevice::CudaDevice(std::shared_ptr<const Context> context, std::vector<std::string> kernelNames,
                       std::string variant)
    : context_(std::move(context)), kernelNames_(std::move(kernelNames)), variant_(std::move(variant)) {}

DeviceInfo CudaDevice::info() const {
  const rt::DeviceProperties& p = context_->properties();
  return {"cuda", p.name,
          fmt::format("device {}: {} SMs, {:.1f} GiB, compute capability {}.{}, {} MiB L2; CUDA runtime {}, "
                      "driver {}; kernels for sm_{}, {}",
                      context_->device(), p.multiprocessors, double(p.memoryBytes) / double(1ull << 30),
                      p.major, p.minor, p.l2Bytes >> 20, versionText(rt::runtimeVersion()),
                      versionText(rt::driverVersion()), compiledArchitectures(), variant_)};
}

std::optional<slamperf::DeviceMemory> CudaDevice::memory() const {
  rt::useDevice(context_->device());
  const size_t free = rt::freeMemory("reading the device's free memory");
  return slamperf::DeviceMemory{free, free, fmt::format("free on CUDA device {} (cudaMemGetInfo)", context_->device())};
}

std::unique_ptr<Buffer> CudaDevice::allocate(size_t bytes) {
  return std::make_unique<CudaBuffer>(context_, bytes);
}

std::unique_ptr<KernelTimer> CudaDevice::makeTimer(int kernels, TimingMode mode) {
  std::vector<std::string> names(size_t(std::max(kernels, 0)));
  for (size_t k = 0; k < names.size(); ++k)
    names[k] = k < kernelNames_.size() ? kernelNames_[k] : fmt::format("kernel {}", k);
  return std::make_unique<CudaTimer>(context_, std::move(names), mode);
}

// ---- which devices ------------------------------------------------------------------------------------

namespace {

// The lowest architecture in CMAKE_CUDA_ARCHITECTURES ("90", "90-real,100"), or 0 when it names
// none ("native", "all"): older devices cannot run the kernels.
int lowestCompiledArchitecture() {
  const std::string list = compiledArchitectures();
  int lowest = 0;
  size_t i = 0;
  while (i < list.size()) {
    if (!std::isdigit(static_cast<unsigned char>(list[i]))) {
      ++i;
      continue;
    }
    int value = 0;
    while (i < list.size() && std::isdigit(static_cast<unsigned char>(list[i])))
      value = value * 10 + (list[i++] - '0');
    if (lowest == 0 || value < lowest) lowest = value;
    while (i < list.size() && list[i] != ',') ++i;  // skip "-real" and the like
  }
  return lowest;
}

struct FoundDevices {
  std::string error;  // why there are none
  std::vector<rt::DeviceProperties> devices;
};

FoundDevices findDevices() {
  FoundDevices found;
  const int count = rt::deviceCount(found.error);
  for (int i = 0; i < count; ++i) found.devices.push_back(rt::properties(i));
  return found;
}

bool usable(const rt::DeviceProperties& p) {
  const int lowest = lowestCompiledArchitecture();
  return lowest == 0 || p.major * 10 + p.minor >= lowest;
}

std::string listing(const FoundDevices& found) {
  std::vector<std::string> items;
  for (size_t i = 0; i < found.devices.size(); ++i)
    items.push_back(fmt::format("{}: {}", i, describeDevice(found.devices[i])));
  return fmt::format("{}", fmt::join(items, "; "));
}

std::string lower(std::string text) {
  for (char& c : text) c = char(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

}  // namespace

BackendStatus status() {
  FoundDevices found;
  try {
    found = findDevices();
  } catch (const Error& e) {
    return {"cuda", false, fmt::format("no CUDA device: {}", e.what())};
  }
  if (found.devices.empty()) return {"cuda", false, "no CUDA device: " + found.error};
  bool any = false;
  std::vector<std::string> items;
  for (size_t i = 0; i < found.devices.size(); ++i) {
    const rt::DeviceProperties& p = found.devices[i];
    const bool ok = usable(p);
    any = any || ok;
    std::string item = describeDevice(p);
    if (!ok)
      item += fmt::format(" (not usable: this build's kernels are for sm_{})", compiledArchitectures());
    items.push_back(found.devices.size() == 1 ? item : fmt::format("{}: {}", i, item));
  }
  return {"cuda", any, fmt::format("{}", fmt::join(items, "; "))};
}

int selectDevice(const std::string& spec) {
  const FoundDevices found = findDevices();
  if (found.devices.empty()) throw Error("backend 'cuda' is unavailable: no CUDA device: " + found.error);
  int chosen = -1;
  const bool digits = !spec.empty() && std::all_of(spec.begin(), spec.end(), [](char c) {
    return std::isdigit(static_cast<unsigned char>(c));
  });
  if (spec.empty()) {
    chosen = 0;
  } else if (digits) {
    const long index = spec.size() > 6 ? -1 : std::stol(spec);
    if (index < 0 || index >= long(found.devices.size()))
      throw Error(fmt::format("parameter 'device' = '{}': there is no CUDA device {} (found: {})", spec, spec,
                              listing(found)));
    chosen = int(index);
  } else {
    for (size_t i = 0; i < found.devices.size() && chosen < 0; ++i)
      if (lower(found.devices[i].name).find(lower(spec)) != std::string::npos) chosen = int(i);
    if (chosen < 0)
      throw Error(fmt::format("parameter 'device' = '{}': no CUDA device's name contains it (found: {})",
                              spec, listing(found)));
  }
  const rt::DeviceProperties& p = found.devices[size_t(chosen)];
  if (!usable(p))
    throw Error(
        fmt::format("CUDA device {} ({}) cannot run this build's kernels (sm_{}): reconfigure with "
                    "-DCMAKE_CUDA_ARCHITECTURES={}{}",
                    chosen, describeDevice(p), compiledArchitectures(), p.major, p.minor));
  return chosen;
}

}  // namespace slamperf::cuda
