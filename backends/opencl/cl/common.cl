// Small math shared by the OpenCL kernel sets: the OpenCL C restatement of kernels/common/types.h.
// Every helper performs the same float operations in the same order as its C++ twin, so that
// with contraction off and correctly rounded division and sqrt the results are the same bits.
// The built-ins dot, length, normalize, cross and clamp are avoided on purpose: an implementation
// may evaluate them in another order or with fused multiply-adds.
//
// 3-vectors are a struct of three floats, not OpenCL's float3, and images are accessed as arrays
// of scalars: CPU runtimes (PoCL) vectorise a work-group's loop over its items only when every
// per-item value is a scalar, and GPUs work on scalars anyway.
#pragma OPENCL FP_CONTRACT OFF

// Helpers are always inlined: a call per ray-march step, with its arguments spilled, costs more
// than the step.
#define INLINE inline __attribute__((always_inline))

typedef struct {
  float x, y, z;
} Vec3;

INLINE Vec3 vec3(float x, float y, float z) {
  Vec3 v;
  v.x = x;
  v.y = y;
  v.z = z;
  return v;
}
INLINE Vec3 splat3(float s) { return vec3(s, s, s); }
INLINE Vec3 add3(Vec3 a, Vec3 b) { return vec3(a.x + b.x, a.y + b.y, a.z + b.z); }
INLINE Vec3 sub3(Vec3 a, Vec3 b) { return vec3(a.x - b.x, a.y - b.y, a.z - b.z); }
INLINE Vec3 neg3(Vec3 a) { return vec3(-a.x, -a.y, -a.z); }
INLINE Vec3 mul3(Vec3 a, Vec3 b) { return vec3(a.x * b.x, a.y * b.y, a.z * b.z); }
INLINE Vec3 scale3(Vec3 a, float s) { return vec3(a.x * s, a.y * s, a.z * s); }
INLINE Vec3 div3(Vec3 a, Vec3 b) { return vec3(a.x / b.x, a.y / b.y, a.z / b.z); }
INLINE float dot3(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
INLINE Vec3 cross3(Vec3 a, Vec3 b) {
  return vec3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
INLINE float length3(Vec3 a) { return sqrt(dot3(a, a)); }
INLINE Vec3 normalize3(Vec3 a) { return scale3(a, 1.0f / sqrt(dot3(a, a))); }
INLINE Vec3 fmin3(Vec3 a, Vec3 b) { return vec3(fmin(a.x, b.x), fmin(a.y, b.y), fmin(a.z, b.z)); }
INLINE Vec3 fmax3(Vec3 a, Vec3 b) { return vec3(fmax(a.x, b.x), fmax(a.y, b.y), fmax(a.z, b.z)); }

// Images of 3-vectors: packed triples of floats (the host's 12-byte float3).
INLINE Vec3 load3(global const float* image, size_t i) {
  return vec3(image[3 * i], image[3 * i + 1], image[3 * i + 2]);
}
INLINE void store3(global float* image, size_t i, Vec3 v) {
  image[3 * i] = v.x;
  image[3 * i + 1] = v.y;
  image[3 * i + 2] = v.z;
}

// Select-based min/max and clamps, as types.h (fmin/fmax where types.h uses fminf/fmaxf).
INLINE float minf(float a, float b) { return a < b ? a : b; }
INLINE float maxf(float a, float b) { return a > b ? a : b; }
INLINE float clampf(float v, float lo, float hi) { return minf(maxf(v, lo), hi); }
INLINE int clampi(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }
INLINE float sq(float v) { return v * v; }
// types.h maxNonPositive: max(x, lo) for x, lo <= 0 as the integer min of their bits, a clamp
// that holds in every SIMD lane.
INLINE float maxNonPositive(float x, float lo) { return as_float(min(as_int(x), as_int(lo))); }
// (int)floor(x) for |x| < 2^31, by truncation and a correction. Some CPU runtimes (PoCL) implement
// the built-in floor in software with branches, and a ray march floors four times a sample.
INLINE int floorToInt(float x) {
  const int i = (int)x;
  return (float)i > x ? i - 1 : i;
}

// A row-major 4x4 matrix (common/types.h Mat4) passed as float16: s0123 is row 0, s4567 row 1, ...
typedef float16 Mat4;

// M * (v, 1) and the 3x3 part of M times v: row . v (+ w), summed left to right as types.h dot3.
INLINE Vec3 transformPoint(Mat4 m, Vec3 v) {
  return vec3(m.s0 * v.x + m.s1 * v.y + m.s2 * v.z + m.s3, m.s4 * v.x + m.s5 * v.y + m.s6 * v.z + m.s7,
              m.s8 * v.x + m.s9 * v.y + m.sa * v.z + m.sb);
}
INLINE Vec3 rotate3(Mat4 m, Vec3 v) {
  return vec3(m.s0 * v.x + m.s1 * v.y + m.s2 * v.z, m.s4 * v.x + m.s5 * v.y + m.s6 * v.z,
              m.s8 * v.x + m.s9 * v.y + m.sa * v.z);
}
INLINE Vec3 translation3(Mat4 m) { return vec3(m.s3, m.s7, m.sb); }

// A colour as the host's uchar4 (x, y, z, w bytes in that order).
INLINE void storeColour(global uchar* image, size_t i, uchar r, uchar g, uchar b) {
  image[4 * i] = r;
  image[4 * i + 1] = g;
  image[4 * i + 2] = b;
  image[4 * i + 3] = 255;
}
