// The CUDA runtime behind a façade without CUDA types. Why: a C++ file cannot include both the
// CUDA runtime's headers (vector_types.h defines float2, float3, ...) and common/types.h (which
// defines its own when not compiled by nvcc), so the backend's host code talks to CUDA only
// through these functions; runtime.cpp is the one host file that includes the CUDA headers.
//
// Every function that can fail throws slamperf::Error: "CUDA error in <what>: <call> returned
// cudaErrorX (text)"; `what` names the kernel or operation. The release functions (free, destroy)
// never throw: they print a warning instead, as they run in destructors.
#pragma once

#include <cstddef>
#include <string>

namespace slamperf::cuda::rt {

using Stream = void*;     // cudaStream_t
using Event = void*;      // cudaEvent_t
using Graph = void*;      // cudaGraph_t
using GraphExec = void*;  // cudaGraphExec_t
using Array = void*;      // cudaArray_t
using Texture = unsigned long long;  // cudaTextureObject_t (0: none)

struct DeviceProperties {
  std::string name;
  int multiprocessors = 0;
  size_t memoryBytes = 0;
  int major = 0, minor = 0;  // compute capability
  int l2Bytes = 0;
};

// The number of devices, or -1 with `error` set to why there are none visible.
int deviceCount(std::string& error);
DeviceProperties properties(int device);
// cudaMemGetInfo on the current device: bytes free now.
size_t freeMemory(const std::string& what);
int runtimeVersion();  // e.g. 13000
int driverVersion();
// Makes `device` current for the calling thread if it is not already.
void useDevice(int device);
bool tryUseDevice(int device) noexcept;  // for destructors

Stream createStream();  // non-blocking: nothing else in the process orders against it
void destroyStream(Stream stream) noexcept;
void synchronize(Stream stream, const std::string& what);
void synchronizeQuietly(Stream stream) noexcept;  // for destructors: a failure is a warning
void synchronizeDevice(const std::string& what);

void* deviceMalloc(size_t bytes, const std::string& what);
void deviceFree(void* pointer, Stream pending) noexcept;  // waits for `pending` first
void* hostMalloc(size_t bytes, const std::string& what);  // page-locked
void hostFree(void* pointer, Stream pending) noexcept;
void copyToDevice(void* dst, const void* src, size_t bytes, Stream stream, const std::string& what);
void copyToHost(void* dst, const void* src, size_t bytes, Stream stream, const std::string& what);
void copyOnDevice(void* dst, const void* src, size_t bytes, Stream stream, const std::string& what);
void fillBytes(void* dst, int value, size_t bytes, Stream stream, const std::string& what);
// `rows` rows of `rowBytes` from host memory of pitch srcPitch to device memory of pitch dstPitch
// (cudaMemcpy2DAsync).
void copy2DToDevice(void* dst, size_t dstPitch, const void* src, size_t srcPitch, size_t rowBytes, size_t rows,
                    Stream stream, const std::string& what);

// Page-locks existing host memory for every device (cudaHostRegister, portable), so that copies
// from it are one DMA and asynchronous; false (and nothing registered) where the system refuses.
bool registerHost(void* pointer, size_t bytes) noexcept;
void unregisterHost(void* pointer) noexcept;

// A width x height array of floats (cudaMallocArray) and a texture object over it that reads one
// element at unnormalised coordinates, without filtering (point sampling, clamped at the edges):
// tex2D at (x + 0.5, y + 0.5) returns element (x, y) exactly.
Array createFloatArray(size_t width, size_t height, const std::string& what);
void destroyArray(Array array) noexcept;
Texture createPointTexture(Array array, const std::string& what);
void destroyTexture(Texture texture) noexcept;
// `rows` rows of `columns` floats from host memory of pitch srcPitch (bytes) into the array at
// column x, row y (cudaMemcpy2DToArrayAsync).
void copy2DToArray(Array array, size_t x, size_t y, const void* src, size_t srcPitch, size_t columns, size_t rows,
                   Stream stream, const std::string& what);

Event createEvent(bool timing, const std::string& what);
void destroyEvent(Event event) noexcept;
void record(Event event, Stream stream, const std::string& what);
// As record, but inside a stream capture it becomes an event-record node of the graph, so that
// every replay records it (plain record only orders the capture).
void recordInGraph(Event event, Stream stream, const std::string& what);
void waitFor(Event event, const std::string& what);
float elapsedMs(Event start, Event stop, const std::string& what);

void beginCapture(Stream stream, const std::string& what);
Graph endCapture(Stream stream, const std::string& what);
void abandonCapture(Stream stream) noexcept;  // after an error during capture
GraphExec instantiate(Graph graph, const std::string& what);
void launch(GraphExec exec, Stream stream, const std::string& what);
void destroyGraph(Graph graph) noexcept;
void destroyGraphExec(GraphExec exec) noexcept;

// A kernel launch's result (the launch functions of launch.h return cudaError_t as an int).
void checkLaunch(int error, const std::string& kernel);

// Defined with the rest of the backend (it needs slamperf::Error, which runtime.cpp cannot see).
[[noreturn]] void throwError(const std::string& message);

}  // namespace slamperf::cuda::rt
