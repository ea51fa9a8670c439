// The dialect that C++, CUDA (nvcc) and OpenCL C all compile, for per-element math written once:
// a kernel set's math.h includes this and nothing else, and the OpenCL backend prepends both files
// to its .cl sources (OpenCL C has no include path; hence the guard around every #include here
// and in such a math.h). Inside that dialect: free functions and typedef'd structs of scalars,
// float arrays, float2 and float4 (never float3 in a struct that crosses host/device: OpenCL's is
// 16 bytes, C++'s 12); no templates, references, overloads, operators on structs or C++ headers.
//
//   SLAMPERF_FN             a function's qualifiers: inline and always inlined (C++: a CPU loop over
//                           pixels vectorises only with its per-pixel function inlined, and GCC
//                           leaves large ones out of line), __host__ __device__ __forceinline__
//                           (CUDA, as common/types.h's SLAMPERF_HD), static inline (OpenCL C, whose
//                           plain inline has C99's semantics)
//   SLAMPERF_GLOBAL         the address space of pointers into images and buffers: __global in
//                           OpenCL C, nothing elsewhere
//   make_float2, make_float4 vector constructors, spelt as CUDA spells them
//   sqrtf, fabsf, floorf, fminf, fmaxf   C's float functions; OpenCL C calls them by their
//                           overloaded names (sqrt, ...), so they are macros there (floorf: see
//                           SLAMPERF_FLOOR_BY_TRUNCATION below)
//   SLAMPERF_NAMESPACE_BEGIN(set) / SLAMPERF_NAMESPACE_END   namespace slamperf::set in C++ and
//                           CUDA, nothing in OpenCL C (whose functions carry a prefix instead)
//   SLAMPERF_UNROLL_LOOP    before a loop of fixed trip count: unroll it completely (GCC otherwise
//                           keeps a small triangle of loops rolled and a SIMD loop around it scalar;
//                           GPUs keep the small arrays in registers)
//
// Arithmetic is IEEE operation by operation everywhere: the C++ build passes -ffp-contract=off,
// CUDA --fmad=false, and OpenCL C turns FP_CONTRACT off below, so no backend fuses a multiply-add
// that another does not.
#ifndef SLAMPERF_COMMON_PORTABLE_H
#define SLAMPERF_COMMON_PORTABLE_H

#if defined(__OPENCL_C_VERSION__) || defined(__OPENCL_VERSION__)  // OpenCL C (the second for 1.0 and 1.1)

#pragma OPENCL FP_CONTRACT OFF
#define SLAMPERF_FN static inline
#define SLAMPERF_GLOBAL __global
#define SLAMPERF_UNROLL_LOOP _Pragma("unroll")
#define SLAMPERF_NAMESPACE_BEGIN(set)
#define SLAMPERF_NAMESPACE_END
#define make_float2(x, y) ((float2)((x), (y)))
#define make_float4(x, y, z, w) ((float4)((x), (y), (z), (w)))
#define sqrtf sqrt
#define fabsf fabs
// floorf is the built-in, except in programs built with -DSLAMPERF_FLOOR_BY_TRUNCATION (the OpenCL
// backend's pfslam on CPU devices: PoCL's floor is a branchy library call that its vectoriser
// cannot widen, and a scan score floors twice a beam, which made weight 4x slower): the same value
// by truncation and a correction, exactly (a float of magnitude 2^23 or more is an integer
// already; -0, NaN and infinities come back as they are).
#ifdef SLAMPERF_FLOOR_BY_TRUNCATION
static inline float slamperf_floorf(float x) {
  const float t = (float)(int)x;
  return fabs(x) < 8388608.0f && x != 0.0f ? (t > x ? t - 1.0f : t) : x;
}
#define floorf slamperf_floorf
#else
#define floorf floor
#endif
#define fminf fmin
#define fmaxf fmax

#else  // C++ and CUDA

#include "common/types.h"  // float2 and float4 (CUDA's own under nvcc)
#if defined(__CUDACC__)
#include <vector_functions.h>  // make_float2, make_float4
#define SLAMPERF_FN __host__ __device__ __forceinline__
#else
#define SLAMPERF_FN inline __attribute__((always_inline))
SLAMPERF_FN float2 make_float2(float x, float y) { return {x, y}; }
SLAMPERF_FN float4 make_float4(float x, float y, float z, float w) { return {x, y, z, w}; }
#endif
#define SLAMPERF_GLOBAL
#if defined(__CUDACC__) || defined(__clang__)
#define SLAMPERF_UNROLL_LOOP _Pragma("unroll")
#else
#define SLAMPERF_UNROLL_LOOP _Pragma("GCC unroll 64")
#endif
#define SLAMPERF_NAMESPACE_BEGIN(set) namespace slamperf::set {
#define SLAMPERF_NAMESPACE_END }

#endif

#endif  // SLAMPERF_COMMON_PORTABLE_H
