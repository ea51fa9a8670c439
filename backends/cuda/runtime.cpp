// The one host file that includes the CUDA runtime's headers (see runtime.h): every runtime call
// of the backend, each checked.
#include "cuda/runtime.h"

#include <cuda_runtime_api.h>

#include <cstdio>
#include <string>

namespace slamperf::cuda::rt {
namespace {

bool isSticky(cudaError_t e) {
  return e == cudaErrorIllegalAddress || e == cudaErrorLaunchFailure || e == cudaErrorMisalignedAddress ||
         e == cudaErrorIllegalInstruction || e == cudaErrorInvalidAddressSpace || e == cudaErrorInvalidPc ||
         e == cudaErrorHardwareStackError || e == cudaErrorAssert || e == cudaErrorLaunchTimeout;
}

[[noreturn]] void fail(cudaError_t e, const char* call, const std::string& what) {
  std::string message = std::string("CUDA error in ") + what + ": " + call + " returned " +
                        cudaGetErrorName(e) + " (" + cudaGetErrorString(e) + ")";
  if (isSticky(e))
    message +=
        "; a kernel faulted, possibly an earlier one than named here (errors surface at the next "
        "synchronisation): run with --sync, or under compute-sanitizer, to find it";
  throwError(message);
}

void check(cudaError_t e, const char* call, const std::string& what) {
  if (e != cudaSuccess) fail(e, call, what);
}

void warn(cudaError_t e, const char* call) {
  // At exit the runtime may be unloaded before static objects release their memory; the memory goes
  // with the process, so that is not worth a message.
  if (e == cudaSuccess || e == cudaErrorCudartUnloading) return;
  std::fprintf(stderr, "slamperf: warning: CUDA error releasing memory: %s returned %s (%s)\n", call,
               cudaGetErrorName(e), cudaGetErrorString(e));
}

#define RT_CHECK(call, what) check((call), #call, (what))
#define RT_WARN(call) warn((call), #call)

cudaStream_t stream(Stream s) { return static_cast<cudaStream_t>(s); }
cudaEvent_t event(Event e) { return static_cast<cudaEvent_t>(e); }

}  // namespace

int deviceCount(std::string& error) {
  int count = 0;
  const cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess) {
    cudaGetLastError();  // clear it: later calls should report their own errors
    error = std::string("cudaGetDeviceCount returned ") + cudaGetErrorName(e) + " (" + cudaGetErrorString(e) +
            ")";
    return -1;
  }
  if (count == 0) error = "cudaGetDeviceCount found none";
  return count;
}

DeviceProperties properties(int device) {
  cudaDeviceProp p{};
  RT_CHECK(cudaGetDeviceProperties(&p, device), "reading the device's properties");
  DeviceProperties d;
  d.name = p.name;
  d.multiprocessors = p.multiProcessorCount;
  d.memoryBytes = p.totalGlobalMem;
  d.major = p.major;
  d.minor = p.minor;
  d.l2Bytes = p.l2CacheSize;
  return d;
}

size_t freeMemory(const std::string& what) {
  size_t free = 0, total = 0;
  RT_CHECK(cudaMemGetInfo(&free, &total), what);
  return free;
}

int runtimeVersion() {
  int v = 0;
  cudaRuntimeGetVersion(&v);
  return v;
}

int driverVersion() {
  int v = 0;
  cudaDriverGetVersion(&v);
  return v;
}

void useDevice(int device) {
  int current = -1;
  RT_CHECK(cudaGetDevice(&current), "selecting the device");
  if (current != device) RT_CHECK(cudaSetDevice(device), "selecting the device");
}

bool tryUseDevice(int device) noexcept {
  int current = -1;
  if (cudaGetDevice(&current) != cudaSuccess) return false;
  return current == device || cudaSetDevice(device) == cudaSuccess;
}

Stream createStream() {
  cudaStream_t s = nullptr;
  RT_CHECK(cudaStreamCreateWithFlags(&s, cudaStreamNonBlocking), "creating the stream");
  return s;
}

void destroyStream(Stream s) noexcept {
  if (!s) return;
  RT_WARN(cudaStreamSynchronize(stream(s)));
  RT_WARN(cudaStreamDestroy(stream(s)));
}

void synchronize(Stream s, const std::string& what) { RT_CHECK(cudaStreamSynchronize(stream(s)), what); }

void synchronizeQuietly(Stream s) noexcept {
  if (s) RT_WARN(cudaStreamSynchronize(stream(s)));
}

void synchronizeDevice(const std::string& what) { RT_CHECK(cudaDeviceSynchronize(), what); }

void* deviceMalloc(size_t bytes, const std::string& what) {
  void* p = nullptr;
  const cudaError_t e = cudaMalloc(&p, bytes);
  if (e != cudaSuccess) {
    cudaGetLastError();  // out of memory is not sticky: clear it so that later calls still work
    fail(e, ("cudaMalloc of " + std::to_string(bytes) + " bytes").c_str(), what);
  }
  return p;
}

void deviceFree(void* p, Stream pending) noexcept {
  if (!p) return;
  if (pending) RT_WARN(cudaStreamSynchronize(stream(pending)));  // queued work may still use it
  RT_WARN(cudaFree(p));
}

void* hostMalloc(size_t bytes, const std::string& what) {
  void* p = nullptr;
  const cudaError_t e = cudaMallocHost(&p, bytes);
  if (e != cudaSuccess) {
    cudaGetLastError();
    fail(e, ("cudaMallocHost of " + std::to_string(bytes) + " bytes").c_str(), what);
  }
  return p;
}

void hostFree(void* p, Stream pending) noexcept {
  if (!p) return;
  if (pending) RT_WARN(cudaStreamSynchronize(stream(pending)));
  RT_WARN(cudaFreeHost(p));
}

void copyToDevice(void* dst, const void* src, size_t bytes, Stream s, const std::string& what) {
  RT_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyHostToDevice, stream(s)), what);
}

void copyToHost(void* dst, const void* src, size_t bytes, Stream s, const std::string& what) {
  RT_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDeviceToHost, stream(s)), what);
}

void copyOnDevice(void* dst, const void* src, size_t bytes, Stream s, const std::string& what) {
  RT_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDeviceToDevice, stream(s)), what);
}

void fillBytes(void* dst, int value, size_t bytes, Stream s, const std::string& what) {
  RT_CHECK(cudaMemsetAsync(dst, value, bytes, stream(s)), what);
}

void copy2DToDevice(void* dst, size_t dstPitch, const void* src, size_t srcPitch, size_t rowBytes, size_t rows,
                    Stream s, const std::string& what) {
  RT_CHECK(cudaMemcpy2DAsync(dst, dstPitch, src, srcPitch, rowBytes, rows, cudaMemcpyHostToDevice, stream(s)), what);
}

bool registerHost(void* p, size_t bytes) noexcept {
  if (cudaHostRegister(p, bytes, cudaHostRegisterPortable) == cudaSuccess) return true;
  cudaGetLastError();  // not sticky: the copies go from pageable memory instead
  return false;
}

void unregisterHost(void* p) noexcept {
  if (p) RT_WARN(cudaHostUnregister(p));
}

Array createFloatArray(size_t width, size_t height, const std::string& what) {
  cudaArray_t a = nullptr;
  const cudaChannelFormatDesc format = cudaCreateChannelDesc(32, 0, 0, 0, cudaChannelFormatKindFloat);
  const cudaError_t e = cudaMallocArray(&a, &format, width, height);
  if (e != cudaSuccess) {
    cudaGetLastError();
    fail(e, ("cudaMallocArray of " + std::to_string(width) + " x " + std::to_string(height) + " floats").c_str(),
         what);
  }
  return a;
}

void destroyArray(Array a) noexcept {
  if (a) RT_WARN(cudaFreeArray(static_cast<cudaArray_t>(a)));
}

Texture createPointTexture(Array a, const std::string& what) {
  cudaResourceDesc resource{};
  resource.resType = cudaResourceTypeArray;
  resource.res.array.array = static_cast<cudaArray_t>(a);
  cudaTextureDesc texture{};
  texture.addressMode[0] = texture.addressMode[1] = cudaAddressModeClamp;
  texture.filterMode = cudaFilterModePoint;
  texture.readMode = cudaReadModeElementType;
  texture.normalizedCoords = 0;
  cudaTextureObject_t t = 0;
  RT_CHECK(cudaCreateTextureObject(&t, &resource, &texture, nullptr), what);
  return t;
}

void destroyTexture(Texture t) noexcept {
  if (t) RT_WARN(cudaDestroyTextureObject(cudaTextureObject_t(t)));
}

void copy2DToArray(Array a, size_t x, size_t y, const void* src, size_t srcPitch, size_t columns, size_t rows,
                   Stream s, const std::string& what) {
  RT_CHECK(cudaMemcpy2DToArrayAsync(static_cast<cudaArray_t>(a), x * sizeof(float), y, src, srcPitch,
                                    columns * sizeof(float), rows, cudaMemcpyHostToDevice, stream(s)),
           what);
}

Event createEvent(bool timing, const std::string& what) {
  cudaEvent_t e = nullptr;
  RT_CHECK(cudaEventCreateWithFlags(&e, timing ? cudaEventDefault : cudaEventDisableTiming), what);
  return e;
}

// Destroying an event the device has not reached yet is allowed: it is released once reached.
void destroyEvent(Event e) noexcept {
  if (e) RT_WARN(cudaEventDestroy(event(e)));
}

void record(Event e, Stream s, const std::string& what) {
  RT_CHECK(cudaEventRecord(event(e), stream(s)), what);
}

void recordInGraph(Event e, Stream s, const std::string& what) {
  // The external flag is refused outside a capture.
  cudaStreamCaptureStatus capture = cudaStreamCaptureStatusNone;
  RT_CHECK(cudaStreamIsCapturing(stream(s), &capture), what);
  if (capture == cudaStreamCaptureStatusActive)
    RT_CHECK(cudaEventRecordWithFlags(event(e), stream(s), cudaEventRecordExternal), what);
  else
    RT_CHECK(cudaEventRecord(event(e), stream(s)), what);
}

void waitFor(Event e, const std::string& what) { RT_CHECK(cudaEventSynchronize(event(e)), what); }

float elapsedMs(Event start, Event stop, const std::string& what) {
  float ms = 0;
  RT_CHECK(cudaEventElapsedTime(&ms, event(start), event(stop)), what);
  return ms;
}

void beginCapture(Stream s, const std::string& what) {
  RT_CHECK(cudaStreamBeginCapture(stream(s), cudaStreamCaptureModeThreadLocal), what);
}

Graph endCapture(Stream s, const std::string& what) {
  cudaGraph_t g = nullptr;
  RT_CHECK(cudaStreamEndCapture(stream(s), &g), what);
  return g;
}

void abandonCapture(Stream s) noexcept {
  cudaGraph_t g = nullptr;
  if (cudaStreamEndCapture(stream(s), &g) == cudaSuccess && g) cudaGraphDestroy(g);
  cudaGetLastError();
}

GraphExec instantiate(Graph g, const std::string& what) {
  cudaGraphExec_t exec = nullptr;
  RT_CHECK(cudaGraphInstantiate(&exec, static_cast<cudaGraph_t>(g), 0), what);
  return exec;
}

void launch(GraphExec exec, Stream s, const std::string& what) {
  RT_CHECK(cudaGraphLaunch(static_cast<cudaGraphExec_t>(exec), stream(s)), what);
}

void destroyGraph(Graph g) noexcept {
  if (g) RT_WARN(cudaGraphDestroy(static_cast<cudaGraph_t>(g)));
}

void destroyGraphExec(GraphExec exec) noexcept {
  if (exec) RT_WARN(cudaGraphExecDestroy(static_cast<cudaGraphExec_t>(exec)));
}

void checkLaunch(int error, const std::string& kernel) {
  check(static_cast<cudaError_t>(error), "the kernel launch", kernel);
}

}  // namespace slamperf::cuda::rt
