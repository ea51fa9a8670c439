// The KinectFusion kernels in OpenCL C 1.2: kernels/kfusion/math.h restated function by function
// (same operations in the same order), wrapped in one kernel per Kernels method. The host side
// is backends/opencl/kfusion.cpp. Images are row-major with the width as stride; 3-vector images
// are packed float triples, colour images uchar quadruples, volumes (tsdf * 32766, weight) pairs
// of shorts with x fastest. Every kernel's NDRange is padded to whole work-groups, hence the
// bounds checks.
//
// Precision: with contraction off (below, and in common.cl) and -cl-fp32-correctly-rounded-divide-sqrt
// (runtime.cpp passes it where the device offers it) every float operation here is correctly
// rounded, as in C++. Only x / y and sqrt would otherwise be looser (2.5 and 3 ulp); floor, ceil, fmin,
// fmax, fabs and conversions are exact in OpenCL. The built-ins whose precision OpenCL leaves
// looser than C's (exp and the other transcendentals, native_*, half_*, rsqrt, mad, and the
// geometric dot, length, normalize, cross) are not used: expNonPositive is a polynomial of its own.
#pragma OPENCL FP_CONTRACT OFF

#define INVALID_NORMAL (-2.0f)
#define TSDF_TO_SHORT 32766.0f
#define SHORT_TO_TSDF 0.00003051944088f

#define TRACK_INLIER 1
#define TRACK_NO_INPUT (-1)
#define TRACK_OUTSIDE (-2)
#define TRACK_NO_REFERENCE (-3)
#define TRACK_TOO_FAR (-4)
#define TRACK_BAD_NORMAL (-5)

// kfusion::TrackData: 32 bytes, the same layout on host and device.
typedef struct {
  int result;
  float error;
  float J[6];
} TrackData;

#define REDUCTION_SIZE 32

// ---- preprocessing ----

kernel void mm2meters(global float* restrict out, uint width, uint height, global const ushort* restrict in,
                      uint inWidth, uint ratio) {
  const uint x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  out[x + width * y] = in[x * ratio + inWidth * (y * ratio)] / 1000.0f;
}

// e^x for x <= 0 (math.h expNonPositive): Cody-Waite reduction and a degree-6 Taylor polynomial.
// floorToInt gives floorf's value (|argument| < 126) without PoCL's software floor.
INLINE float expNonPositive(float x) {
  x = maxf(x, -87.0f);
  const int i = floorToInt(x * 1.44269504f + 0.5f);
  const float n = (float)i;
  const float f = (x - n * 0.693145752f) - n * 1.42860677e-6f;
  const float p =
      1 + f * (1 + f * (0.5f + f * (1.0f / 6 + f * (1.0f / 24 + f * (1.0f / 120 + f * (1.0f / 720))))));
  return p * as_float((i + 127) << 23);
}

// math.h bilateralWeight: range terms below e^-30 weigh nothing, and no lane computes a denormal.
INLINE float bilateralWeight(float sample, float centre, float spatial, float rangeScale) {
  const float exponent = sq(sample - centre) * rangeScale;
  const bool counts = (sample > 0) & (exponent >= -30.0f);
  return (counts ? spatial : 0.0f) * expNonPositive(maxNonPositive(exponent, -30.0f));
}

// Adds the taps of pixels x0 .. x0 + PIXELS_PER_ITEM - 1 of row y to their sums, rows j outer,
// columns i inner, as math.h bilateralPixel. `interior`: no tap needs clamping to the row, so a
// tap's samples of neighbouring pixels are neighbours, read as one vector (a clamped index makes
// them a gather).
INLINE void bilateralTaps(float* weighted, float* sum, const float* centre, global const float* in, int x0,
                          int y, int w, int h, constant float* gaussian, float rangeScale, int r, bool interior) {
  for (int j = -r; j <= r; ++j) {
    global const float* row = in + w * clampi(y + j, 0, h - 1);
    for (int i = -r; i <= r; ++i) {
      const float spatial = gaussian[i + r] * gaussian[j + r];
      for (int k = 0; k < PIXELS_PER_ITEM; ++k) {
        const float sample = row[interior ? x0 + k + i : clampi(x0 + k + i, 0, w - 1)];
        const float factor = bilateralWeight(sample, centre[k], spatial, rangeScale);
        weighted[k] += factor * sample;
        sum[k] += factor;
      }
    }
  }
}

// Each work-item filters PIXELS_PER_ITEM neighbouring pixels of a row (1 on GPUs): with the
// pixels as the innermost loop, a CPU compiler vectorises across them.
kernel void bilateralFilter(global float* restrict out, global const float* restrict in, uint width,
                            uint height, constant float* gaussian, float eDelta, int r) {
  const int x0 = get_global_id(0) * PIXELS_PER_ITEM, y = get_global_id(1);
  if (x0 >= (int)width || y >= (int)height) return;
  const int w = (int)width;
  const float rangeScale = -1.0f / (2 * eDelta * eDelta);
  float centre[PIXELS_PER_ITEM], sum[PIXELS_PER_ITEM], weighted[PIXELS_PER_ITEM];
  for (int k = 0; k < PIXELS_PER_ITEM; ++k) {
    centre[k] = in[min(x0 + k, w - 1) + w * y];
    sum[k] = 0;
    weighted[k] = 0;
  }
  if (x0 >= r && x0 + PIXELS_PER_ITEM + r <= w)
    bilateralTaps(weighted, sum, centre, in, x0, y, w, (int)height, gaussian, rangeScale, r, true);
  else
    bilateralTaps(weighted, sum, centre, in, x0, y, w, (int)height, gaussian, rangeScale, r, false);
  for (int k = 0; k < PIXELS_PER_ITEM; ++k)
    if (x0 + k < w) out[x0 + k + w * y] = centre[k] == 0 ? 0.0f : weighted[k] / sum[k];
}

kernel void halfSample(global float* restrict out, uint width, uint height, global const float* restrict in,
                       uint inWidth, uint inHeight, float eDelta, int r) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= (int)width || y >= (int)height) return;
  const int cx = 2 * x, cy = 2 * y;
  const float centre = in[cx + inWidth * cy];
  float sum = 0, count = 0;
  for (int j = -r + 1; j <= r; ++j) {
    const int py = clampi(cy + j, 0, (int)inHeight - 1);
    for (int i = -r + 1; i <= r; ++i) {
      const int px = clampi(cx + i, 0, (int)inWidth - 1);
      const float sample = in[px + inWidth * py];
      if (fabs(sample - centre) < eDelta) {
        sum += sample;
        count += 1;
      }
    }
  }
  out[x + width * y] = sum / count;
}

kernel void depth2vertex(global float* restrict vertex, global const float* restrict depth, uint width,
                         uint height, Mat4 invK) {
  const uint x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const uint i = x + width * y;
  const float d = depth[i];
  store3(vertex, i, d > 0 ? scale3(rotate3(invK, vec3((float)x, (float)y, 1.0f)), d) : splat3(0.0f));
}

kernel void vertex2normal(global float* restrict normal, global const float* restrict vertex, uint width,
                          uint height) {
  const int x = get_global_id(0), y = get_global_id(1);
  const int w = (int)width, h = (int)height;
  if (x >= w || y >= h) return;
  const Vec3 left = load3(vertex, (x > 0 ? x - 1 : 0) + w * y);
  const Vec3 right = load3(vertex, (x < w - 1 ? x + 1 : w - 1) + w * y);
  const Vec3 up = load3(vertex, x + w * (y > 0 ? y - 1 : 0));
  const Vec3 down = load3(vertex, x + w * (y < h - 1 ? y + 1 : h - 1));
  const bool missing = left.z == 0 || right.z == 0 || up.z == 0 || down.z == 0;
  store3(normal, x + w * y,
         missing ? vec3(INVALID_NORMAL, 0, 0) : normalize3(cross3(sub3(down, up), sub3(right, left))));
}

// ---- tracking ----

// Point-to-plane ICP of one input pixel (math.h trackPoint): every test evaluated, the first
// failing one names the result; rejected rows carry error and J of 0. The tests are computed
// before the choice among them, so that there are no branches (in the choice alone the compiler
// branches around the later tests) and the pixel loop below vectorises.
INLINE void trackPixel(global TrackData* row, Vec3 vertex, Vec3 normal, global const float* refVertex,
                       global const float* refNormal, uint refWidth, uint refHeight, Mat4 Ttrack, Mat4 view,
                       float distThreshold, float normalThreshold) {
  const Vec3 world = transformPoint(Ttrack, vertex);
  const Vec3 projected = transformPoint(view, world);
  const float u = projected.x / projected.z + 0.5f, v = projected.y / projected.z + 0.5f;
  const float maxU = (float)refWidth - 1.0f, maxV = (float)refHeight - 1.0f;
  const bool inImage = (u >= 0) & (u <= maxU) & (v >= 0) & (v <= maxV);
  // The clamped pixel is always safe to read; what it holds only counts when inImage.
  // In int, not size_t: CPU gathers of 32-bit indices take half the registers of 64-bit ones.
  const int ref = 3 * (int)((uint)clampf(u, 0, maxU) + refWidth * (uint)clampf(v, 0, maxV));
  const Vec3 referenceNormal = vec3(refNormal[ref], refNormal[ref + 1], refNormal[ref + 2]);
  const Vec3 diff = sub3(vec3(refVertex[ref], refVertex[ref + 1], refVertex[ref + 2]), world);
  const bool tooFar = length3(diff) > distThreshold;
  const bool badNormal = dot3(rotate3(Ttrack, normal), referenceNormal) < normalThreshold;
  const int result = normal.x == INVALID_NORMAL            ? TRACK_NO_INPUT
                     : !inImage                            ? TRACK_OUTSIDE
                     : referenceNormal.x == INVALID_NORMAL ? TRACK_NO_REFERENCE
                     : tooFar                              ? TRACK_TOO_FAR
                     : badNormal                           ? TRACK_BAD_NORMAL
                                                           : TRACK_INLIER;
  const bool inlier = result == TRACK_INLIER;
  const Vec3 rot = cross3(world, referenceNormal);
  row->result = result;  // field by field: no struct copies
  row->error = inlier ? dot3(referenceNormal, diff) : 0.0f;
  row->J[0] = inlier ? referenceNormal.x : 0.0f;
  row->J[1] = inlier ? referenceNormal.y : 0.0f;
  row->J[2] = inlier ? referenceNormal.z : 0.0f;
  row->J[3] = inlier ? rot.x : 0.0f;
  row->J[4] = inlier ? rot.y : 0.0f;
  row->J[5] = inlier ? rot.z : 0.0f;
}

// Each work-item tracks PIXELS_PER_ITEM neighbouring pixels of a row (1 on GPUs). A CPU runtime
// (PoCL) vectorises this loop over them; it does not vectorise a work-group's loop over its
// items here, because its first optimisation of the single item packs pairs of the item's
// scalars into short vectors, which that loop's vectoriser cannot widen.
kernel void track(global TrackData* restrict out, uint width, uint height,
                  global const float* restrict inVertex, global const float* restrict inNormal, uint inWidth,
                  global const float* restrict refVertex, global const float* restrict refNormal,
                  uint refWidth, uint refHeight, Mat4 Ttrack, Mat4 view, float distThreshold,
                  float normalThreshold) {
  const uint x0 = get_global_id(0) * PIXELS_PER_ITEM, y = get_global_id(1);
  if (x0 >= width || y >= height) return;
  const uint end = min(x0 + PIXELS_PER_ITEM, width);
  for (uint x = x0; x < end; ++x) {
    const uint in = x + inWidth * y;
    trackPixel(out + x + width * y, load3(inVertex, in), load3(inNormal, in), refVertex, refNormal, refWidth,
               refHeight, Ttrack, view, distThreshold, normalThreshold);
  }
}

// Reduction sums: double where the device has it, so that the device's summation order adds
// (next to) no rounding error of its own; float otherwise. The terms themselves are the float
// products math.h accumulateTrack<float> forms.
#ifdef REDUCE_IN_DOUBLE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double ReduceSum;
#else
typedef float ReduceSum;
#endif

// math.h accumulateTrack, with selects instead of an early exit.
INLINE void accumulateTrack(ReduceSum* sums, global const TrackData* row) {
  const int result = row->result;
  const bool inlier = result >= TRACK_INLIER;
  const float e = inlier ? row->error : 0.0f;
  float J[6];
  for (int i = 0; i < 6; ++i) J[i] = inlier ? row->J[i] : 0.0f;
  sums[0] += (ReduceSum)(e * e);
  for (int i = 0; i < 6; ++i) sums[1 + i] += (ReduceSum)(e * J[i]);
  int k = 7;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) sums[k++] += (ReduceSum)(J[i] * J[j]);
  sums[28] += inlier ? 1 : 0;
  sums[29] += result == TRACK_TOO_FAR ? 1 : 0;
  sums[30] += result == TRACK_BAD_NORMAL ? 1 : 0;
  sums[31] += !inlier && result > TRACK_TOO_FAR ? 1 : 0;
}

// Each work-item sums a strided share of the rows of the width x height region (image stride
// `stride`), then the work-group adds its items' sums in a tree in local memory (`scratch`:
// 32 sums per item, local size a power of two) and writes 32 partial sums per group. The host
// adds the groups' partials in double.
kernel void reduce(global ReduceSum* restrict partials, global const TrackData* restrict rows, uint width,
                   uint height, uint stride, local ReduceSum* scratch) {
  ReduceSum sums[REDUCTION_SIZE];
  for (int k = 0; k < REDUCTION_SIZE; ++k) sums[k] = 0;
  const uint count = width * height;
  for (uint i = get_global_id(0); i < count; i += get_global_size(0)) {
    const uint y = i / width, x = i - y * width;
    accumulateTrack(sums, rows + x + stride * y);
  }
  const uint item = get_local_id(0), items = get_local_size(0);
  for (int k = 0; k < REDUCTION_SIZE; ++k) scratch[k * items + item] = sums[k];
  barrier(CLK_LOCAL_MEM_FENCE);
  for (uint span = items / 2; span > 0; span /= 2) {
    if (item < span)
      for (int k = 0; k < REDUCTION_SIZE; ++k) scratch[k * items + item] += scratch[k * items + item + span];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  for (uint k = item; k < REDUCTION_SIZE; k += items)
    partials[get_group_id(0) * REDUCTION_SIZE + k] = scratch[k * items];
}

// The CPU devices' reduction (kfusion_host.h reduceRow restated): one work-item per row of the
// width x height region, writing the row's 32 sums to rowSums[32 * y]; the host adds the rows in
// order, so the result has the cpp backend's bits. PoCL does not vectorise across work-items
// whose body is a loop, so the SIMD is written out: per pixel, `lanes` is its TrackData as 8
// floats (lane 0, the result's bits, zeroed) and each sum c_i adds w_i times it, w = (e, J), under
// an inlier mask (a select, not a branch); c_i's lane 1 + j then sums w_i w_j. Pixels add in order
// in float over chunks of 64, the chunks in ReduceSum. The scalars w_i are loaded before the
// vector: loaded after it, the compiler extracts them from it with shuffles instead of multiplying
// by broadcasts from memory, and the loop takes about a third longer.
#define REDUCE_CHUNK 64
#ifdef REDUCE_IN_DOUBLE
typedef double4 ReduceSum4;
typedef double8 ReduceSum8;
#define convert_ReduceSum8 convert_double8
#else
typedef float4 ReduceSum4;
typedef float8 ReduceSum8;
#define convert_ReduceSum8(v) (v)
#endif

kernel void reduceRows(global ReduceSum* restrict rowSums, global const TrackData* restrict rows, uint width,
                       uint height, uint stride) {
  const uint y = get_global_id(0);
  if (y >= height) return;
  global const float* row = (global const float*)(rows + stride * y);
  // Counts in lanes 0..3 (sums 28..31): the result codes in [countLow, countHigh] of each lane.
  const int4 countLow = (int4)(TRACK_INLIER, TRACK_TOO_FAR, TRACK_BAD_NORMAL, TRACK_TOO_FAR + 1);
  const int4 countHigh = (int4)(INT_MAX, TRACK_TOO_FAR, TRACK_BAD_NORMAL, TRACK_INLIER - 1);
  const int8 dataLanes = (int8)(0, -1, -1, -1, -1, -1, -1, -1);
  // Named sums, not arrays: PoCL keeps arrays of vectors in memory.
  ReduceSum8 p0 = 0, p1 = 0, p2 = 0, p3 = 0, p4 = 0, p5 = 0, p6 = 0;
  int4 counts = 0;
  for (uint x0 = 0; x0 < width; x0 += REDUCE_CHUNK) {
    float8 c0 = 0, c1 = 0, c2 = 0, c3 = 0, c4 = 0, c5 = 0, c6 = 0;
    const uint end = min(width, x0 + REDUCE_CHUNK);
    for (uint x = x0; x < end; ++x) {
      global const float* pixel = row + 8 * x;
      const int result = ((global const int*)pixel)[0];
      const float w0 = pixel[1], w1 = pixel[2], w2 = pixel[3], w3 = pixel[4], w4 = pixel[5], w5 = pixel[6],
                  w6 = pixel[7];
      const float8 lanes = as_float8(as_int8(vload8(0, pixel)) & dataLanes);
      const int8 inlier = (int8)(result) >= (int8)(TRACK_INLIER);  // all bits set where true
      c0 = select(c0, c0 + w0 * lanes, inlier);
      c1 = select(c1, c1 + w1 * lanes, inlier);
      c2 = select(c2, c2 + w2 * lanes, inlier);
      c3 = select(c3, c3 + w3 * lanes, inlier);
      c4 = select(c4, c4 + w4 * lanes, inlier);
      c5 = select(c5, c5 + w5 * lanes, inlier);
      c6 = select(c6, c6 + w6 * lanes, inlier);
      counts -= ((int4)(result) >= countLow) & ((int4)(result) <= countHigh);
    }
    p0 += convert_ReduceSum8(c0);
    p1 += convert_ReduceSum8(c1);
    p2 += convert_ReduceSum8(c2);
    p3 += convert_ReduceSum8(c3);
    p4 += convert_ReduceSum8(c4);
    p5 += convert_ReduceSum8(c5);
    p6 += convert_ReduceSum8(c6);
  }
  // Sum k = (i, j), j >= i, in accumulateTrack's order: lane 1 + j of p_i.
  global ReduceSum* sums = rowSums + REDUCTION_SIZE * y;
  vstore8((ReduceSum8)(p0.s1234, p0.s567, p1.s2), 0, sums);
  vstore8((ReduceSum8)(p1.s3456, p1.s7, p2.s345), 1, sums);
  vstore8((ReduceSum8)(p2.s67, p3.s4567, p4.s56), 2, sums);
  vstore4((ReduceSum4)(p4.s7, p5.s67, p6.s7), 6, sums);
  sums[28] = counts.x;
  sums[29] = counts.y;
  sums[30] = counts.z;
  sums[31] = counts.w;
}

// ---- the TSDF volume ----

// A volume of (tsdf, weight) short pairs; `size` voxels spanning `dim` metres.
typedef struct {
  global short* data;
  uint sx, sy, sz;
  Vec3 dim;
} Volume;

INLINE Volume makeVolume(global short* data, uint4 size, float4 dim) {
  Volume v;
  v.data = data;
  v.sx = size.x;
  v.sy = size.y;
  v.sz = size.z;
  v.dim = vec3(dim.x, dim.y, dim.z);
  return v;
}

// Voxel indices are int, as in math.h: at most 2^30 voxels, and CPU compilers gather 8 voxels an
// AVX2 instruction with 32-bit indices, 4 with 64-bit ones.
INLINE int voxelIndex(Volume v, int x, int y, int z) { return x + (int)v.sx * (y + (int)v.sy * z); }
// The stored TSDF (tsdf * 32766) of voxel i, read as the voxel's 32-bit word where the tsdf is
// its low half: CPU compilers vectorise gathers of 32-bit words, not of 16-bit ones.
INLINE short storedTsdf(Volume v, int i) {
#ifdef __ENDIAN_LITTLE__
  return (short)((global const int*)v.data)[i];
#else
  return v.data[2 * (size_t)i];
#endif
}
INLINE float voxelTsdf(Volume v, int x, int y, int z) {
  return storedTsdf(v, voxelIndex(v, x, y, z)) * SHORT_TO_TSDF;
}
INLINE Vec3 voxelSize(Volume v) {
  return vec3(v.dim.x / (float)v.sx, v.dim.y / (float)v.sy, v.dim.z / (float)v.sz);
}

INLINE Vec3 toVoxel(Volume v, Vec3 pos) {
  return vec3(pos.x * (float)v.sx / v.dim.x - 0.5f, pos.y * (float)v.sy / v.dim.y - 0.5f,
              pos.z * (float)v.sz / v.dim.z - 0.5f);
}
INLINE Vec3 directionToVoxel(Volume v, Vec3 dir) {
  return vec3(dir.x * (float)v.sx / v.dim.x, dir.y * (float)v.sy / v.dim.y, dir.z * (float)v.sz / v.dim.z);
}

// Trilinear interpolation of the TSDF at a position in voxel units (edge voxels repeat outside).
INLINE float interpVoxel(Volume v, Vec3 g) {
  const int bx = floorToInt(g.x), by = floorToInt(g.y), bz = floorToInt(g.z);
  const float fx = g.x - bx, fy = g.y - by, fz = g.z - bz;
  const int sx = (int)v.sx, sy = (int)v.sy, sz = (int)v.sz;
  const int x0 = clampi(bx, 0, sx - 1), y0 = clampi(by, 0, sy - 1), z0 = clampi(bz, 0, sz - 1);
  // Offsets of the +x, +y and +z neighbours in voxels; 0 at the grid's edge (clamped).
  const int dx = (bx >= 0 && bx < sx - 1) ? 1 : 0;
  const int dy = (by >= 0 && by < sy - 1) ? sx : 0;
  const int dz = (bz >= 0 && bz < sz - 1) ? sx * sy : 0;
  const int i = x0 + sx * (y0 + sy * z0);
  const float c00 = storedTsdf(v, i) * (1 - fx) + storedTsdf(v, i + dx) * fx;
  const float c10 = storedTsdf(v, i + dy) * (1 - fx) + storedTsdf(v, i + dy + dx) * fx;
  const float c01 = storedTsdf(v, i + dz) * (1 - fx) + storedTsdf(v, i + dz + dx) * fx;
  const float c11 = storedTsdf(v, i + dz + dy) * (1 - fx) + storedTsdf(v, i + dz + dy + dx) * fx;
  return ((c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz) * SHORT_TO_TSDF;
}

INLINE float nearestVoxel(Volume v, Vec3 g) {
  return voxelTsdf(v, clampi(floorToInt(g.x + 0.5f), 0, (int)v.sx - 1),
                   clampi(floorToInt(g.y + 0.5f), 0, (int)v.sy - 1),
                   clampi(floorToInt(g.z + 0.5f), 0, (int)v.sz - 1));
}

INLINE float trilinear8(float c000, float c100, float c010, float c110, float c001, float c101, float c011,
                        float c111, float fx, float fy, float fz) {
  const float c00 = c000 * (1 - fx) + c100 * fx;
  const float c10 = c010 * (1 - fx) + c110 * fx;
  const float c01 = c001 * (1 - fx) + c101 * fx;
  const float c11 = c011 * (1 - fx) + c111 * fx;
  return (c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz;
}

// The central difference along unit offset (ex, ey, ez) of the raw grid values around cell corner
// (a, b, c); xs, ys, zs hold the clamped coordinates b - 1 .. b + 2 of the cell (math.h gradTsdf).
INLINE float cornerDifference(Volume v, const int* xs, const int* ys, const int* zs, int a, int b, int c,
                              int ex, int ey, int ez) {
  const float plus = storedTsdf(v, voxelIndex(v, xs[a + 1 + ex], ys[b + 1 + ey], zs[c + 1 + ez]));
  const float minus = storedTsdf(v, voxelIndex(v, xs[a + 1 - ex], ys[b + 1 - ey], zs[c + 1 - ez]));
  return plus - minus;
}

INLINE float gradientAxis(Volume v, const int* xs, const int* ys, const int* zs, int ex, int ey, int ez,
                          float fx, float fy, float fz) {
  return trilinear8(cornerDifference(v, xs, ys, zs, 0, 0, 0, ex, ey, ez),
                    cornerDifference(v, xs, ys, zs, 1, 0, 0, ex, ey, ez),
                    cornerDifference(v, xs, ys, zs, 0, 1, 0, ex, ey, ez),
                    cornerDifference(v, xs, ys, zs, 1, 1, 0, ex, ey, ez),
                    cornerDifference(v, xs, ys, zs, 0, 0, 1, ex, ey, ez),
                    cornerDifference(v, xs, ys, zs, 1, 0, 1, ex, ey, ez),
                    cornerDifference(v, xs, ys, zs, 0, 1, 1, ex, ey, ez),
                    cornerDifference(v, xs, ys, zs, 1, 1, 1, ex, ey, ez), fx, fy, fz);
}

INLINE Vec3 gradTsdf(Volume v, Vec3 pos) {
  const Vec3 g = toVoxel(v, pos);
  const int bx = floorToInt(g.x), by = floorToInt(g.y), bz = floorToInt(g.z);
  const float fx = g.x - bx, fy = g.y - by, fz = g.z - bz;
  // Written out: as a loop, the compiler vectorises it on its own, and then cannot vectorise
  // raycastLanes' loop over rays around it.
  const int mx = (int)v.sx - 1, my = (int)v.sy - 1, mz = (int)v.sz - 1;
  const int xs[4] = {clampi(bx - 1, 0, mx), clampi(bx, 0, mx), clampi(bx + 1, 0, mx), clampi(bx + 2, 0, mx)};
  const int ys[4] = {clampi(by - 1, 0, my), clampi(by, 0, my), clampi(by + 1, 0, my), clampi(by + 2, 0, my)};
  const int zs[4] = {clampi(bz - 1, 0, mz), clampi(bz, 0, mz), clampi(bz + 1, 0, mz), clampi(bz + 2, 0, mz)};
  const float gx = gradientAxis(v, xs, ys, zs, 1, 0, 0, fx, fy, fz);
  const float gy = gradientAxis(v, xs, ys, zs, 0, 1, 0, fx, fy, fz);
  const float gz = gradientAxis(v, xs, ys, zs, 0, 0, 1, fx, fy, fz);
  return div3(scale3(vec3(gx, gy, gz), SHORT_TO_TSDF), voxelSize(v));
}

// Camera-frame centre of voxel (0, y, z) and the offset of one voxel along x (math.h voxelRow).
INLINE Vec3 voxelRowBase(Vec3 size, Mat4 invTrack, uint y, uint z) {
  return transformPoint(invTrack, vec3(0.5f * size.x, (y + 0.5f) * size.y, (z + 0.5f) * size.z));
}
INLINE Vec3 voxelRowStep(Vec3 size, Mat4 invTrack) { return rotate3(invTrack, vec3(size.x, 0, 0)); }

// One voxel's TSDF update (math.h tsdfUpdated), without early exits: voxel points at its pair.
INLINE void tsdfUpdate(global short* voxel, Vec3 pos, global const float* depth, uint depthWidth,
                       uint depthHeight, Mat4 K, float mu, float maxWeight) {
  const Vec3 cam = rotate3(K, pos);
  // One reciprocal of z (cam.z is pos.z) and mu's, as math.h tsdfUpdated.
  const float invZ = 1.0f / pos.z;
  const float u = cam.x * invZ + 0.5f, v = cam.y * invZ + 0.5f;
  const float maxU = (float)depthWidth - 1.0f, maxV = (float)depthHeight - 1.0f;
  const bool inside = (pos.z >= 0.0001f) & (u >= 0) & (u <= maxU) & (v >= 0) & (v <= maxV);
  // The clamped index is always safe to read; its sample only counts when inside.
  const float d = depth[(int)clampf(u, 0, maxU) + (int)depthWidth * (int)clampf(v, 0, maxV)];
  const float diff = (d - pos.z) * sqrt(1 + sq(pos.x * invZ) + sq(pos.y * invZ));
  const float sdf = minf(1.0f, diff * (1.0f / mu));
  const short oldTsdf = voxel[0], oldWeight = voxel[1];
  const float tsdf = oldTsdf * SHORT_TO_TSDF, weight = oldWeight;
  const float fused = clampf((weight * tsdf + sdf) / (weight + 1), -1.0f, 1.0f);
  const bool update = inside & (d != 0) & (diff > -mu);
  voxel[0] = update ? (short)(fused * TSDF_TO_SHORT) : oldTsdf;
  voxel[1] = update ? (short)minf(weight + 1, maxWeight) : oldWeight;
}

// Keeps a * x + b >= 0 within [lo, hi] (the clip of math.h rowInFrustum).
INLINE void clipRange(float a, float b, float* lo, float* hi) {
  if (a > 0)
    *lo = fmax(*lo, -b / a);
  else if (a < 0)
    *hi = fmin(*hi, -b / a);
  else if (b < 0)
    *hi = *lo - 1;
}

// The x range [first, last) of a voxel row whose centres can project into the depth image and
// lie no deeper than maxZ (math.h rowInFrustum, its clips in the same order).
INLINE int2 rowInFrustum(Vec3 base, Vec3 xStep, Mat4 K, uint depthWidth, uint depthHeight, int resolution,
                         float maxZ) {
  float lo = 0, hi = (float)resolution;
  const Vec3 c = rotate3(K, base), dc = rotate3(K, xStep);
  clipRange(dc.z, c.z - 0.0001f, &lo, &hi);
  clipRange(-dc.z, maxZ - c.z, &lo, &hi);
  clipRange(dc.x + 0.5f * dc.z, c.x + 0.5f * c.z, &lo, &hi);
  clipRange(((float)depthWidth - 1.5f) * dc.z - dc.x, ((float)depthWidth - 1.5f) * c.z - c.x, &lo, &hi);
  clipRange(dc.y + 0.5f * dc.z, c.y + 0.5f * c.z, &lo, &hi);
  clipRange(((float)depthHeight - 1.5f) * dc.z - dc.y, ((float)depthHeight - 1.5f) * c.z - c.y, &lo, &hi);
  if (!(hi >= lo)) return (int2)(0, 0);
  return (int2)((int)fmax(floor(lo) - 1, 0.0f), (int)fmin(ceil(hi) + 2, (float)resolution));
}

// The deepest depth sample, for integrateRows' bound, as the CPU loops find it (the largest
// sample, 0 if none is positive). Its bits go through atomic_max as an unsigned integer, which
// orders non-negative floats as their values; the host zeroes *deepestBits first. NaN samples,
// which never update a voxel, are left out. Each work-group reduces its items' maxima in `scratch`
// (one uint per item, local size a power of two) and merges its own with one atomic.
kernel void deepestSample(global uint* deepestBits, global const float* restrict depth, uint count,
                          local uint* scratch) {
  uint deepest = 0;
  for (uint i = get_global_id(0); i < count; i += get_global_size(0)) {
    const float d = depth[i];
    deepest = d > 0 ? max(deepest, as_uint(d)) : deepest;
  }
  const uint item = get_local_id(0), items = get_local_size(0);
  scratch[item] = deepest;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (uint span = items / 2; span > 0; span /= 2) {
    if (item < span) scratch[item] = max(scratch[item], scratch[item + span]);
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (item == 0) atomic_max(deepestBits, scratch[0]);
}

// One work-item per voxel row (y, z), walking x over the row's part inside the frustum and no
// deeper than the deepest sample + mu (deeper voxels never change), as the CPU backends loop: the
// layout for CPU devices, whose compilers vectorise the walk. deepestBits: deepestSample's result.
kernel void integrateRows(global short* restrict volume, uint4 size, float4 dim,
                          global const float* restrict depth, uint depthWidth, uint depthHeight,
                          Mat4 invTrack, Mat4 K, float mu, float maxWeight,
                          global const uint* restrict deepestBits) {
  const uint y = get_global_id(0), z = get_global_id(1);
  if (y >= size.y || z >= size.z) return;
  const Volume v = makeVolume(volume, size, dim);
  const Vec3 vs = voxelSize(v);
  const Vec3 base = voxelRowBase(vs, invTrack, y, z), xStep = voxelRowStep(vs, invTrack);
  const float maxZ = as_float(*deepestBits) + mu;
  const int2 range = rowInFrustum(base, xStep, K, depthWidth, depthHeight, (int)size.x, maxZ);
  global short* row = volume + 2 * (size_t)voxelIndex(v, 0, y, z);
  for (int x = range.x; x < range.y; ++x)
    tsdfUpdate(row + 2 * x, add3(base, scale3(xStep, (float)x)), depth, depthWidth, depthHeight, K, mu,
               maxWeight);
}

// One work-item per voxel column (x, y), walking z: neighbouring work-items touch neighbouring
// voxels, the layout for GPUs. Voxels are positioned exactly as in integrateRows.
kernel void integrateColumns(global short* restrict volume, uint4 size, float4 dim,
                             global const float* restrict depth, uint depthWidth, uint depthHeight,
                             Mat4 invTrack, Mat4 K, float mu, float maxWeight) {
  const uint x = get_global_id(0), y = get_global_id(1);
  if (x >= size.x || y >= size.y) return;
  const Volume v = makeVolume(volume, size, dim);
  const Vec3 vs = voxelSize(v);
  const Vec3 xStep = voxelRowStep(vs, invTrack);
  for (uint z = 0; z < size.z; ++z) {
    const Vec3 base = voxelRowBase(vs, invTrack, y, z);
    tsdfUpdate(volume + 2 * (size_t)voxelIndex(v, x, y, z), add3(base, scale3(xStep, (float)x)), depth, depthWidth,
               depthHeight, K, mu, maxWeight);
  }
}

// ---- raycasting ----

// The zero crossing along origin + t * direction as (position, t), or t = 0 (math.h raycastRay).
INLINE float raycastRay(Volume v, Vec3 origin, Vec3 direction, float nearPlane, float farPlane, float step,
                        float largeStep, float mu, Vec3* hit) {
  const Vec3 inv = vec3(1.0f / direction.x, 1.0f / direction.y, 1.0f / direction.z);
  const Vec3 tBottom = mul3(neg3(origin), inv), tTop = mul3(sub3(v.dim, origin), inv);
  const Vec3 tMin = fmin3(tTop, tBottom), tMax = fmax3(tTop, tBottom);
  const float tNear = fmax(fmax(fmax(tMin.x, tMin.y), tMin.z), nearPlane);
  const float tFar = fmin(fmin(fmin(tMax.x, tMax.y), tMax.z), farPlane);
  if (!(tNear < tFar)) return 0;
  const Vec3 o = toVoxel(v, origin), d = directionToVoxel(v, direction);
  float fT = interpVoxel(v, add3(o, scale3(d, tNear)));
  if (!(fT > 0)) return 0;
  // A saturated voxel (TSDF 1) has no surface within mu: step mu there, the large step elsewhere.
  // Runs of saturated voxels are a loop of their own: its exit is a branch the CPU predicts, so
  // the next sample's load need not wait for this one's value (a select of the step would).
  float t = tNear, lastStep = 0;
  for (;;) {
    if (!(t < tFar)) break;
    float f = nearestVoxel(v, add3(o, scale3(d, t)));
    while (f >= 1.0f) {
      lastStep = mu;
      t += mu;
      if (!(t < tFar)) break;
      f = nearestVoxel(v, add3(o, scale3(d, t)));
    }
    if (!(t < tFar) || !(f >= 0.8f)) break;
    lastStep = largeStep;
    t += largeStep;
  }
  if (!(t < tFar)) return 0;
  if (t > tNear) {
    t = fmax(t - lastStep, tNear);
    fT = interpVoxel(v, add3(o, scale3(d, t)));
  }
  float fTT = fT, stepSize = fmax(step, 0.5f * fT * mu);
  for (t += stepSize; t < tFar; t += stepSize) {
    fTT = interpVoxel(v, add3(o, scale3(d, t)));
    if (fTT < 0) break;
    fT = fTT;
    stepSize = fmax(step, 0.5f * fT * mu);
  }
  if (!(fTT < 0)) return 0;
  t -= stepSize * fTT / (fTT - fT);
  *hit = add3(origin, scale3(direction, t));
  return t;
}

// march: (near plane, far plane, step, large step) of kfusion::RaycastParams; mu apart.
INLINE float raycastPixel(Volume v, uint x, uint y, Mat4 view, float4 march, float mu, Vec3* hit) {
  return raycastRay(v, translation3(view), rotate3(view, vec3((float)x, (float)y, 1.0f)), march.x, march.y,
                    march.z, march.w, mu, hit);
}

INLINE Vec3 surfaceNormal(Volume v, Vec3 hit) {
  const Vec3 g = gradTsdf(v, hit);
  const float n = length3(g);
  return n > 0 ? scale3(g, 1.0f / n) : vec3(INVALID_NORMAL, 0, 0);
}

kernel void raycast(global float* restrict vertex, global float* restrict normal, uint width, uint height,
                    global short* restrict volume, uint4 size, float4 dim, Mat4 view, float4 march,
                    float mu) {
  const uint x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const Volume v = makeVolume(volume, size, dim);
  Vec3 hit;
  const uint i = x + width * y;
  if (raycastPixel(v, x, y, view, march, mu, &hit) > 0) {
    store3(vertex, i, hit);
    store3(normal, i, surfaceNormal(v, hit));
  } else {
    store3(vertex, i, splat3(0.0f));
    store3(normal, i, vec3(INVALID_NORMAL, 0, 0));
  }
}

// ---- raycasting in lanes (CPU devices) ----

// One ray alone is a chain of dependent loads and branches that leaves a CPU core mostly waiting.
// raycastLanes marches the rays of RAY_SEGMENT neighbouring pixels of a row in SIMD lanes, as the
// CPU backends' raycastRow does: math.h's phases (rayStart, coarseStep, backUp, fineStep, rayHit)
// restated as branch-free steps on per-ray state, each phase a loop over rays that the compiler
// vectorises, so that the volume's loads become gathers of many rays. The results are
// raycastRay's bits.
// RAY_SEGMENT, the rays per work-item, is defined by the host (kfusion.cpp kRaySegment).
#define RAY_LANES 16  // rays marched at once
#define PHASE_COARSE 0
#define PHASE_BACK_UP 1
#define PHASE_FINE 2
#define PHASE_HIT 3
#define PHASE_MISS 4

// math.h fminSelect, fmaxSelect: fminf and fmaxf as selects, dropping a NaN as they do.
INLINE float fminSelect(float a, float b) { return ((a < b) | (b != b)) ? a : b; }
INLINE float fmaxSelect(float a, float b) { return ((a > b) | (b != b)) ? a : b; }

// The march states of a segment's rays, one array per member, as in the CPU backends.
typedef struct {
  float oX[RAY_SEGMENT], oY[RAY_SEGMENT], oZ[RAY_SEGMENT];  // origin and direction in voxel units
  float dX[RAY_SEGMENT], dY[RAY_SEGMENT], dZ[RAY_SEGMENT];
  float tNear[RAY_SEGMENT], tFar[RAY_SEGMENT], t[RAY_SEGMENT], lastStep[RAY_SEGMENT];
  float fT[RAY_SEGMENT], fTT[RAY_SEGMENT], stepSize[RAY_SEGMENT];
  int phase[RAY_SEGMENT];
} RaySegment;

// The fine march's lanes: the states of the rays they march, and which rays those are (-1: none).
typedef struct {
  float oX[RAY_LANES], oY[RAY_LANES], oZ[RAY_LANES], dX[RAY_LANES], dY[RAY_LANES], dZ[RAY_LANES];
  float tFar[RAY_LANES], t[RAY_LANES], fT[RAY_LANES], fTT[RAY_LANES], stepSize[RAY_LANES];
  int phase[RAY_LANES], ray[RAY_LANES];
} FineLanes;

// The phase loops take their state through restrict pointers: without them the compiler cannot
// tell the state from the volume and does not vectorise.

// coarseStep for the kCoarse rays among rays first .. first + RAY_LANES - 1 (neighbours, which
// take about as many coarse steps): nearest-voxel samples, mu through saturated voxels, the large
// step elsewhere; kBackUp where the TSDF falls below 0.8, kMiss past tFar. Returns how many rays
// are still in kCoarse.
INLINE int coarseSteps(RaySegment* restrict r, int first, Volume v, float largeStep, float mu) {
  int marching = 0;
  for (int l = first; l < first + RAY_LANES; ++l) {
    if (r->phase[l] == PHASE_COARSE) {
      const float tl = r->t[l];
      const bool inside = tl < r->tFar[l];
      const float f =
          nearestVoxel(v, vec3(r->oX[l] + r->dX[l] * tl, r->oY[l] + r->dY[l] * tl, r->oZ[l] + r->dZ[l] * tl));
      const bool surface = !(f >= 0.8f);
      const bool moves = inside & !surface;
      const float taken = f >= 1.0f ? mu : largeStep;
      r->lastStep[l] = moves ? taken : r->lastStep[l];
      r->t[l] = moves ? tl + taken : tl;
      r->phase[l] = !inside ? PHASE_MISS : surface ? PHASE_BACK_UP : PHASE_COARSE;
      marching += moves;
    }
  }
  return marching;
}

// backUp for the kBackUp rays: one large step back (none from the start) and the fine march's
// first step.
INLINE void backUps(RaySegment* restrict r, Volume v, float step, float mu) {
  for (int l = 0; l < RAY_SEGMENT; ++l) {
    if (r->phase[l] == PHASE_BACK_UP) {
      const float tl = r->t[l];
      const bool back = tl > r->tNear[l];
      const float tb = back ? fmaxSelect(tl - r->lastStep[l], r->tNear[l]) : tl;
      const float f =
          interpVoxel(v, vec3(r->oX[l] + r->dX[l] * tb, r->oY[l] + r->dY[l] * tb, r->oZ[l] + r->dZ[l] * tb));
      const float ft = back ? f : r->fT[l];
      const float fine = fmaxSelect(step, 0.5f * ft * mu);
      r->fT[l] = ft, r->fTT[l] = ft, r->stepSize[l] = fine, r->t[l] = tb + fine;
      r->phase[l] = PHASE_FINE;
    }
  }
}

// fineStep in every kFine lane: trilinear samples until one is behind the surface (kHit); kMiss
// (or kHit after a back-up onto a negative sample) past tFar.
INLINE void fineSteps(FineLanes* restrict r, Volume v, float step, float mu) {
  for (int l = 0; l < RAY_LANES; ++l) {
    if (r->phase[l] == PHASE_FINE) {
      const float tl = r->t[l];
      const bool inside = tl < r->tFar[l];
      const float f =
          interpVoxel(v, vec3(r->oX[l] + r->dX[l] * tl, r->oY[l] + r->dY[l] * tl, r->oZ[l] + r->dZ[l] * tl));
      const bool behind = f < 0;
      const bool moves = inside & !behind;
      const float fine = fmaxSelect(step, 0.5f * f * mu);
      r->phase[l] = !inside ? (r->fTT[l] < 0 ? PHASE_HIT : PHASE_MISS) : behind ? PHASE_HIT : PHASE_FINE;
      r->fTT[l] = inside ? f : r->fTT[l];
      r->fT[l] = moves ? f : r->fT[l];
      r->stepSize[l] = moves ? fine : r->stepSize[l];
      r->t[l] = moves ? tl + fine : tl;
    }
  }
}

// Puts the segment's next ray in kFine, from *next on, into lane l; false (lane l empty) if none.
INLINE bool takeFineRay(FineLanes* lanes, const RaySegment* r, int* next, int l) {
  while (*next < RAY_SEGMENT && r->phase[*next] != PHASE_FINE) ++*next;
  if (*next == RAY_SEGMENT) {
    // An empty lane still goes through fineSteps' vector arithmetic (masked out): give it zeros
    // rather than whatever the stack held (a denormal costs a microcode assist on Intel CPUs).
    lanes->oX[l] = lanes->oY[l] = lanes->oZ[l] = lanes->dX[l] = lanes->dY[l] = lanes->dZ[l] = 0;
    lanes->tFar[l] = lanes->t[l] = lanes->fT[l] = lanes->fTT[l] = lanes->stepSize[l] = 0;
    lanes->ray[l] = -1, lanes->phase[l] = PHASE_MISS;
    return false;
  }
  const int x = (*next)++;
  lanes->oX[l] = r->oX[x], lanes->oY[l] = r->oY[x], lanes->oZ[l] = r->oZ[x];
  lanes->dX[l] = r->dX[x], lanes->dY[l] = r->dY[x], lanes->dZ[l] = r->dZ[x];
  lanes->tFar[l] = r->tFar[x], lanes->t[l] = r->t[x], lanes->fT[l] = r->fT[x], lanes->fTT[l] = r->fTT[x];
  lanes->stepSize[l] = r->stepSize[x], lanes->phase[l] = PHASE_FINE, lanes->ray[l] = x;
  return true;
}

// Marches the rays of pixels x0 .. x0 + RAY_SEGMENT - 1 of row y to their ends: kHit or kMiss.
// march: (near plane, far plane, step, large step) of kfusion::RaycastParams; mu apart. Returns
// how many of those pixels the row has.
INLINE int marchSegment(RaySegment* restrict r, Volume v, uint x0, uint y, uint width, Mat4 view, float4 march,
                         float mu) {
  const float nearPlane = march.x, farPlane = march.y, step = march.z, largeStep = march.w;
  const Vec3 origin = translation3(view);

  // rayStart. Rays past the row's end are kMiss.
  for (int l = 0; l < RAY_SEGMENT; ++l) {
    const Vec3 direction = rotate3(view, vec3((float)(x0 + l), (float)y, 1.0f));
    const Vec3 inv = vec3(1.0f / direction.x, 1.0f / direction.y, 1.0f / direction.z);
    const Vec3 tBottom = mul3(neg3(origin), inv), tTop = mul3(sub3(v.dim, origin), inv);
    const float tMinX = fminSelect(tTop.x, tBottom.x), tMinY = fminSelect(tTop.y, tBottom.y),
                tMinZ = fminSelect(tTop.z, tBottom.z);
    const float tMaxX = fmaxSelect(tTop.x, tBottom.x), tMaxY = fmaxSelect(tTop.y, tBottom.y),
                tMaxZ = fmaxSelect(tTop.z, tBottom.z);
    const float tn = fmaxSelect(fmaxSelect(fmaxSelect(tMinX, tMinY), tMinZ), nearPlane);
    const float tf = fminSelect(fminSelect(fminSelect(tMaxX, tMaxY), tMaxZ), farPlane);
    const Vec3 o = toVoxel(v, origin), d = directionToVoxel(v, direction);
    const bool enters = (x0 + l < width) & (tn < tf);
    // A ray that misses the volume is sampled at its origin instead: a finite, harmless position.
    const float f = interpVoxel(v, add3(o, scale3(d, enters ? tn : 0.0f)));
    r->oX[l] = o.x, r->oY[l] = o.y, r->oZ[l] = o.z, r->dX[l] = d.x, r->dY[l] = d.y, r->dZ[l] = d.z;
    r->tNear[l] = tn, r->tFar[l] = tf, r->t[l] = tn, r->lastStep[l] = 0;
    r->fT[l] = enters ? f : 0.0f, r->fTT[l] = 0, r->stepSize[l] = 0;
    r->phase[l] = (enters & (f > 0)) ? PHASE_COARSE : PHASE_MISS;
  }
  for (int first = 0; first < RAY_SEGMENT; first += RAY_LANES) {
    while (coarseSteps(r, first, v, largeStep, mu) > 0) {
    }
  }
  backUps(r, v, step, mu);

  // The fine march takes from one to a dozen steps, so rays in lockstep would leave most lanes
  // waiting: instead a lane whose ray ends takes the segment's next ray in kFine.
  FineLanes lanes;
  int next = 0, occupied = 0;
  for (int l = 0; l < RAY_LANES; ++l) occupied += takeFineRay(&lanes, r, &next, l);
  while (occupied > 0) {
    fineSteps(&lanes, v, step, mu);
    for (int l = 0; l < RAY_LANES; ++l) {
      const int x = lanes.ray[l];
      if (x < 0 || lanes.phase[l] == PHASE_FINE) continue;
      r->t[x] = lanes.t[l], r->fT[x] = lanes.fT[l], r->fTT[x] = lanes.fTT[l], r->stepSize[x] = lanes.stepSize[l];
      r->phase[x] = lanes.phase[l];
      if (!takeFineRay(&lanes, r, &next, l)) --occupied;
    }
  }
  return min(RAY_SEGMENT, (int)(width - x0));
}

// rayHit of ray l: its zero crossing, or (0, 0, 0) where there is none (found false).
INLINE Vec3 segmentHit(const RaySegment* r, int l, uint x0, uint y, Mat4 view, bool* found) {
  const Vec3 direction = rotate3(view, vec3((float)(x0 + l), (float)y, 1.0f));
  const float th = r->t[l] - r->stepSize[l] * r->fTT[l] / (r->fTT[l] - r->fT[l]);
  const Vec3 position = add3(translation3(view), scale3(direction, th));
  *found = (r->phase[l] == PHASE_HIT) & (th > 0);
  // Selects are per component: a select of whole Vec3 values is one of their ABI type, a short
  // vector, which the vectoriser cannot widen.
  return vec3(*found ? position.x : 0.0f, *found ? position.y : 0.0f, *found ? position.z : 0.0f);
}

// surfaceNormal at a hit, without branches: computed even without a hit (valid false then).
INLINE Vec3 segmentNormal(Volume v, Vec3 hit, bool found, bool* valid) {
  const Vec3 g = gradTsdf(v, hit);
  const float length = length3(g);
  *valid = found & (length > 0);
  const Vec3 n = scale3(g, 1.0f / length);
  return vec3(*valid ? n.x : INVALID_NORMAL, *valid ? n.y : 0.0f, *valid ? n.z : 0.0f);
}

// Work-item (i, y) casts the rays of pixels RAY_SEGMENT * i .. of row y. The normals are computed
// for every ray and kept where there is a hit, so that the loop has no branches.
kernel void raycastLanes(global float* restrict vertex, global float* restrict normal, uint width, uint height,
                         global short* restrict volume, uint4 size, float4 dim, Mat4 view, float4 march,
                         float mu) {
  const uint x0 = get_global_id(0) * RAY_SEGMENT, y = get_global_id(1);
  if (x0 >= width || y >= height) return;
  const Volume v = makeVolume(volume, size, dim);
  RaySegment r;
  const int rays = marchSegment(&r, v, x0, y, width, view, march, mu);
  global float* vertexRow = vertex + 3 * (size_t)(x0 + width * y);
  global float* normalRow = normal + 3 * (size_t)(x0 + width * y);
  for (int l = 0; l < rays; ++l) {
    bool found, valid;
    const Vec3 hit = segmentHit(&r, l, x0, y, view, &found);
    store3(vertexRow, l, hit);
    store3(normalRow, l, segmentNormal(v, hit, found, &valid));
  }
}

// ---- rendering ----

kernel void renderDepth(global uchar* restrict out, global const float* restrict depth, uint width,
                        uint height, float nearPlane, float farPlane) {
  const uint x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const uint i = x + width * y;
  const float d = depth[i];
  const float h = (d - nearPlane) / (farPlane - nearPlane) * 2.0f;
  const float r = clampf(1 - h, 0, 1), g = clampf(h < 1 ? h : 2 - h, 0, 1), b = clampf(h - 1, 0, 1);
  if (d <= 0)
    storeColour(out, i, 0, 0, 0);
  else if (d < nearPlane || d > farPlane)
    storeColour(out, i, 255, 255, 255);
  else
    storeColour(out, i, (uchar)(r * 255), (uchar)(g * 255), (uchar)(b * 255));
}

kernel void renderTrack(global uchar* restrict out, global const TrackData* restrict rows, uint width,
                        uint height) {
  const uint x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const uint i = x + width * y;
  switch (rows[i].result) {
    case TRACK_INLIER: storeColour(out, i, 128, 128, 128); break;
    case TRACK_NO_INPUT: storeColour(out, i, 0, 0, 0); break;
    case TRACK_OUTSIDE: storeColour(out, i, 255, 0, 0); break;
    case TRACK_NO_REFERENCE: storeColour(out, i, 0, 255, 0); break;
    case TRACK_TOO_FAR: storeColour(out, i, 0, 0, 255); break;
    case TRACK_BAD_NORMAL: storeColour(out, i, 255, 255, 0); break;
    default: storeColour(out, i, 255, 255, 255);
  }
}

// shadeSurface's colour (0..255 per channel) of a surface point with normal n.
INLINE Vec3 shade(Vec3 pos, Vec3 n, float4 light, float4 ambient) {
  const float diffuse = fmax(dot3(n, normalize3(sub3(vec3(light.x, light.y, light.z), pos))), 0.0f);
  return scale3(vec3(clampf(diffuse + ambient.x, 0, 1), clampf(diffuse + ambient.y, 0, 1),
                     clampf(diffuse + ambient.z, 0, 1)),
                255.0f);
}

kernel void renderVolume(global uchar* restrict out, uint width, uint height, global short* restrict volume,
                         uint4 size, float4 dim, Mat4 view, float4 march, float mu, float4 light,
                         float4 ambient) {
  const uint x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const uint i = x + width * y;
  const Volume v = makeVolume(volume, size, dim);
  Vec3 pos;
  if (raycastPixel(v, x, y, view, march, mu, &pos) <= 0) {
    storeColour(out, i, 0, 0, 0);
    return;
  }
  const Vec3 n = surfaceNormal(v, pos);
  if (n.x == INVALID_NORMAL) {
    storeColour(out, i, 0, 0, 0);
    return;
  }
  const Vec3 c = shade(pos, n, light, ambient);
  storeColour(out, i, (uchar)c.x, (uchar)c.y, (uchar)c.z);
}

// renderVolume for CPU devices: its rays marched in lanes as raycastLanes marches them, then
// shaded without branches (black where there is no hit or no normal).
kernel void renderVolumeLanes(global uchar* restrict out, uint width, uint height, global short* restrict volume,
                              uint4 size, float4 dim, Mat4 view, float4 march, float mu, float4 light,
                              float4 ambient) {
  const uint x0 = get_global_id(0) * RAY_SEGMENT, y = get_global_id(1);
  if (x0 >= width || y >= height) return;
  const Volume v = makeVolume(volume, size, dim);
  RaySegment r;
  const int rays = marchSegment(&r, v, x0, y, width, view, march, mu);
  global uchar* row = out + 4 * (size_t)(x0 + width * y);
  for (int l = 0; l < rays; ++l) {
    bool found, valid;
    const Vec3 pos = segmentHit(&r, l, x0, y, view, &found);
    const Vec3 n = segmentNormal(v, pos, found, &valid);
    const Vec3 c = shade(pos, n, light, ambient);
    storeColour(row, l, valid ? (uchar)c.x : 0, valid ? (uchar)c.y : 0, valid ? (uchar)c.z : 0);
  }
}
