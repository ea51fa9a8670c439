// Small POD math shared by every backend: vectors, a 4x4 matrix, and the host/device macro.
// Under nvcc the CUDA vector types are used as they are, so the same functions serve host and
// device code; elsewhere this header defines layout-compatible equivalents.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__CUDACC__)
#define SLAMPERF_HD __host__ __device__ __forceinline__
#include <vector_types.h>
#else
#define SLAMPERF_HD inline
// Aligned as CUDA's vector types, so buffers and structs lay out the same on both sides.
struct alignas(8) float2 { float x, y; };
struct float3 { float x, y, z; };
struct alignas(16) float4 { float x, y, z, w; };
struct alignas(8) int2 { int x, y; };
struct int3 { int x, y, z; };
struct alignas(8) uint2 { unsigned x, y; };
struct uint3 { unsigned x, y, z; };
struct alignas(4) short2 { short x, y; };
struct alignas(4) uchar4 { unsigned char x, y, z, w; };
#endif

namespace slamperf {

SLAMPERF_HD float2 make2(float x, float y) { return {x, y}; }
SLAMPERF_HD float3 make3(float x, float y, float z) { return {x, y, z}; }
SLAMPERF_HD float4 make4(float x, float y, float z, float w) { return {x, y, z, w}; }
SLAMPERF_HD float3 make3(float s) { return {s, s, s}; }
SLAMPERF_HD float3 xyz(float4 v) { return {v.x, v.y, v.z}; }

SLAMPERF_HD float3 operator+(float3 a, float3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
SLAMPERF_HD float3 operator-(float3 a, float3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
SLAMPERF_HD float3 operator-(float3 a) { return {-a.x, -a.y, -a.z}; }
SLAMPERF_HD float3 operator*(float3 a, float3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
SLAMPERF_HD float3 operator*(float3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
SLAMPERF_HD float3 operator*(float s, float3 a) { return {a.x * s, a.y * s, a.z * s}; }
SLAMPERF_HD float3 operator/(float3 a, float3 b) { return {a.x / b.x, a.y / b.y, a.z / b.z}; }
SLAMPERF_HD float3& operator+=(float3& a, float3 b) { a = a + b; return a; }
SLAMPERF_HD float2 operator+(float2 a, float2 b) { return {a.x + b.x, a.y + b.y}; }
SLAMPERF_HD float2 operator-(float2 a, float2 b) { return {a.x - b.x, a.y - b.y}; }
SLAMPERF_HD float2 operator*(float2 a, float s) { return {a.x * s, a.y * s}; }

SLAMPERF_HD float dot(float3 a, float3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
SLAMPERF_HD float3 cross(float3 a, float3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
SLAMPERF_HD float length(float3 a) { return sqrtf(dot(a, a)); }
SLAMPERF_HD float3 normalize(float3 a) { return a * (1.0f / sqrtf(dot(a, a))); }
SLAMPERF_HD float3 fminf3(float3 a, float3 b) { return {fminf(a.x, b.x), fminf(a.y, b.y), fminf(a.z, b.z)}; }
SLAMPERF_HD float3 fmaxf3(float3 a, float3 b) { return {fmaxf(a.x, b.x), fmaxf(a.y, b.y), fmaxf(a.z, b.z)}; }
// Select-based min/max: unlike fminf/fmaxf they let GCC vectorise loops that index with them.
SLAMPERF_HD float minf(float a, float b) { return a < b ? a : b; }
SLAMPERF_HD float maxf(float a, float b) { return a > b ? a : b; }
SLAMPERF_HD float clampf(float v, float lo, float hi) { return minf(maxf(v, lo), hi); }
SLAMPERF_HD int clampi(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }
SLAMPERF_HD float sq(float v) { return v * v; }
SLAMPERF_HD float bitsToFloat(int bits) {
#if defined(__CUDA_ARCH__)
  return __int_as_float(bits);
#else
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
#endif
}
SLAMPERF_HD int floatToBits(float f) {
#if defined(__CUDA_ARCH__)
  return __float_as_int(f);
#else
  int bits;
  std::memcpy(&bits, &f, sizeof bits);
  return bits;
#endif
}
// max(x, lo) for x, lo <= 0 (either zero): the integer min of their bits, since a negative
// float's bits grow with its magnitude. An integer min is one instruction, not a select: GCC
// rewrites f(maxf(x, lo)) as x > lo ? f(x) : f(lo), which evaluates f of the unclamped x in every
// SIMD lane; this clamp holds in every lane.
SLAMPERF_HD float maxNonPositive(float x, float lo) {
  const int a = floatToBits(x), b = floatToBits(lo);
  return bitsToFloat(a < b ? a : b);
}

// Row-major 4x4 matrix: a rigid transform or a projection. data[r] is row r.
struct Mat4 {
  float4 data[4];
};

SLAMPERF_HD Mat4 identity4() {
  return {{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};
}
SLAMPERF_HD float dot4(float4 a, float4 b) { return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w; }
SLAMPERF_HD float dot3(float4 row, float3 v) { return row.x * v.x + row.y * v.y + row.z * v.z; }

// M * (v, 1): transform a point.
SLAMPERF_HD float3 transformPoint(const Mat4& m, float3 v) {
  return {dot3(m.data[0], v) + m.data[0].w, dot3(m.data[1], v) + m.data[1].w,
          dot3(m.data[2], v) + m.data[2].w};
}
// The 3x3 part of M times v: rotate a direction.
SLAMPERF_HD float3 rotate(const Mat4& m, float3 v) {
  return {dot3(m.data[0], v), dot3(m.data[1], v), dot3(m.data[2], v)};
}
SLAMPERF_HD float3 translation(const Mat4& m) { return {m.data[0].w, m.data[1].w, m.data[2].w}; }

SLAMPERF_HD Mat4 operator*(const Mat4& a, const Mat4& b) {
  Mat4 r;
  for (int i = 0; i < 4; ++i) {
    const float4 row = a.data[i];
    const float4 c0 = {b.data[0].x, b.data[1].x, b.data[2].x, b.data[3].x};
    const float4 c1 = {b.data[0].y, b.data[1].y, b.data[2].y, b.data[3].y};
    const float4 c2 = {b.data[0].z, b.data[1].z, b.data[2].z, b.data[3].z};
    const float4 c3 = {b.data[0].w, b.data[1].w, b.data[2].w, b.data[3].w};
    r.data[i] = {dot4(row, c0), dot4(row, c1), dot4(row, c2), dot4(row, c3)};
  }
  return r;
}

// Inverse of a rigid transform [R t; 0 1]: [R^T -R^T t; 0 1].
SLAMPERF_HD Mat4 inverseRigid(const Mat4& m) {
  Mat4 r;
  const float3 t = translation(m);
  for (int i = 0; i < 3; ++i) {
    const float3 col = {(&m.data[0].x)[i], (&m.data[1].x)[i], (&m.data[2].x)[i]};
    r.data[i] = {col.x, col.y, col.z, -dot(col, t)};
  }
  r.data[3] = {0, 0, 0, 1};
  return r;
}

// Pinhole intrinsics of the (possibly downsampled) image the kernels see.
struct Intrinsics {
  float fx, fy, cx, cy;
};

SLAMPERF_HD Intrinsics scaled(Intrinsics k, float s) { return {k.fx * s, k.fy * s, k.cx * s, k.cy * s}; }

// K as a 4x4 matrix (pixel = K * camera point, then divide by z) and its inverse.
SLAMPERF_HD Mat4 cameraMatrix(Intrinsics k) {
  return {{{k.fx, 0, k.cx, 0}, {0, k.fy, k.cy, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};
}
SLAMPERF_HD Mat4 inverseCameraMatrix(Intrinsics k) {
  return {{{1.0f / k.fx, 0, -k.cx / k.fx, 0}, {0, 1.0f / k.fy, -k.cy / k.fy, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};
}

}  // namespace slamperf
