// The OpenCL C sources, embedded into the binary at build time: the .cl files of
// backends/opencl/cl and the shared per-element math of kernels/ that opencl.cmake lists;
// embed_sources.cmake writes them as raw string literals into a generated source file.
#pragma once

#include <cstddef>

namespace slamperf::opencl {

struct EmbeddedSource {
  const char* name;  // a .cl file's name ("kfusion.cl"), a header's path below kernels/ ("dnaslam/math.h")
  const char* text;
};

extern const EmbeddedSource kEmbeddedSources[];
extern const size_t kEmbeddedSourceCount;

}  // namespace slamperf::opencl
