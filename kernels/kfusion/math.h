// KinectFusion's per-element math, written once for every backend that can include C++ (cpp,
// openmp, cuda). Each function computes one pixel or one voxel; backends only loop, launch and
// reduce. OpenCL restates these in backends/opencl/*.cl; cross-backend tests keep them equal.
#pragma once

#include "common/image.h"
#include "common/types.h"
#include "kfusion/kernels.h"

namespace slamperf::kfusion {

// A normal whose x is this marks "no normal" (SLAMBench's convention).
constexpr float kInvalidNormal = -2.0f;
// short <-> float TSDF scaling.
constexpr float kTsdfToShort = 32766.0f;
constexpr float kShortToTsdf = 0.00003051944088f;

// ---- preprocessing ----

SLAMPERF_HD float mm2metersPixel(ImageView<const uint16_t> in, unsigned x, unsigned y, int ratio) {
  return in(x * ratio, y * ratio) / 1000.0f;
}

// e^x for x <= 0 (0 below about -87): Cody-Waite reduction to e^f * 2^n with |f| <= ln(2)/2 and
// a degree-6 Taylor polynomial (relative error under 3e-7). Unlike expf it has no branches or
// calls, so CPU loops over it vectorise; every backend uses it, so all agree.
SLAMPERF_HD float expNonPositive(float x) {
  x = maxf(x, -87.0f);
  const float n = floorf(x * 1.44269504f + 0.5f);
  const float f = (x - n * 0.693145752f) - n * 1.42860677e-6f;
  const float p =
      1 + f * (1 + f * (0.5f + f * (1.0f / 6 + f * (1.0f / 24 + f * (1.0f / 120 + f * (1.0f / 720))))));
  return p * bitsToFloat((int(n) + 127) << 23);
}

// One tap of the bilateral filter: the spatial weight times the range term on the depth
// difference to the centre; missing samples (0) weigh nothing, and neither do range terms below
// e^kBilateralMinExponent (1e-13 of the centre tap's weight: no float sum of taps can see them).
// Every SIMD lane computes the exp, so its argument is clamped there (maxNonPositive, which holds
// in every lane): no lane then makes a denormal (spatial >= 2^-60, see gaussianTaps), on which
// Intel CPUs take a microcode assist per operation.
constexpr float kBilateralMinExponent = -30.0f;
SLAMPERF_HD float bilateralWeight(float sample, float centre, float spatial, float rangeScale) {
  const float exponent = sq(sample - centre) * rangeScale;
  const bool counts = (sample > 0) & (exponent >= kBilateralMinExponent);
  return (counts ? spatial : 0.0f) * expNonPositive(maxNonPositive(exponent, kBilateralMinExponent));
}
SLAMPERF_HD float bilateralRangeScale(float eDelta) { return -1.0f / (2 * eDelta * eDelta); }

// Bilateral filter of one pixel: taps weighted by bilateralWeight (spatial weight
// gaussian[i + r] * gaussian[j + r]), rows j outer, columns i inner; 0 where there is no depth.
SLAMPERF_HD float bilateralPixel(ImageView<const float> in, int x, int y, const float* gaussian, float eDelta,
                                 int r) {
  const float centre = in(x, y);
  const float rangeScale = bilateralRangeScale(eDelta);
  float sum = 0, weighted = 0;
  for (int j = -r; j <= r; ++j) {
    const int py = clampi(y + j, 0, int(in.size.y) - 1);
    for (int i = -r; i <= r; ++i) {
      const float sample = in(clampi(x + i, 0, int(in.size.x) - 1), py);
      const float factor = bilateralWeight(sample, centre, gaussian[i + r] * gaussian[j + r], rangeScale);
      weighted += factor * sample;
      sum += factor;
    }
  }
  return centre == 0 ? 0.0f : weighted / sum;
}

// One pixel of the half-size image: the mean of the (2r x 2r) block's samples that lie within
// eDelta of the block's first sample (so depth edges do not blur).
SLAMPERF_HD float halfSamplePixel(ImageView<const float> in, int x, int y, float eDelta, int r) {
  const int cx = 2 * x, cy = 2 * y;
  const float centre = in(cx, cy);
  float sum = 0, count = 0;
  for (int j = -r + 1; j <= r; ++j) {
    const int py = clampi(cy + j, 0, int(in.size.y) - 1);
    for (int i = -r + 1; i <= r; ++i) {
      const int px = clampi(cx + i, 0, int(in.size.x) - 1);
      const float sample = in(px, py);
      if (fabsf(sample - centre) < eDelta) {
        sum += sample;
        count += 1;
      }
    }
  }
  return sum / count;
}

SLAMPERF_HD float3 depth2vertexPixel(ImageView<const float> depth, unsigned x, unsigned y, const Mat4& invK) {
  const float d = depth(x, y);
  return d > 0 ? rotate(invK, make3(float(x), float(y), 1.0f)) * d : make3(0.0f);
}

// Normal from the cross product of the central differences; invalid next to a missing vertex.
SLAMPERF_HD float3 vertex2normalPixel(ImageView<const float3> vertex, int x, int y) {
  const int w = int(vertex.size.x), h = int(vertex.size.y);
  const float3 left = vertex(x > 0 ? x - 1 : 0, y);
  const float3 right = vertex(x < w - 1 ? x + 1 : w - 1, y);
  const float3 up = vertex(x, y > 0 ? y - 1 : 0);
  const float3 down = vertex(x, y < h - 1 ? y + 1 : h - 1);
  if (left.z == 0 || right.z == 0 || up.z == 0 || down.z == 0) return make3(kInvalidNormal, 0, 0);
  return normalize(cross(down - up, right - left));
}

// ---- tracking ----

// Point-to-plane ICP for one input point (vertex and normal in the input camera's frame) against
// the reference (raycast) images. Ttrack: input camera -> world (current estimate); view: world ->
// reference pixels (K * ref^-1). The result is the first test that fails, in this order: no input
// normal, projects outside the reference image, no reference normal, too far, normals disagree;
// rejected pixels carry error and J of 0. Written without early exits (every test is computed, the
// reference is read at a clamped, always valid pixel) and with element-wise loads instead of struct
// copies, so that CPU loops over a row vectorise; the values are those of the tests in turn.
SLAMPERF_HD TrackData trackPoint(const float3& vertex, const float3& normal, ImageView<const float3> refVertex,
                                 ImageView<const float3> refNormal, const Mat4& Ttrack, const Mat4& view,
                                 float distThreshold, float normalThreshold) {
  const float3 world = transformPoint(Ttrack, make3(vertex.x, vertex.y, vertex.z));
  const float3 projected = transformPoint(view, world);
  const float u = projected.x / projected.z + 0.5f, v = projected.y / projected.z + 0.5f;
  const float maxU = refVertex.size.x - 1.0f, maxV = refVertex.size.y - 1.0f;
  const bool inside = (u >= 0) & (u <= maxU) & (v >= 0) & (v <= maxV);
  // The pixel (u, v) falls in when inside; the clamp (which also maps NaN to 0) only keeps
  // the reads of rejected pixels in bounds. An int pixel, so that SIMD loops gather with 32-bit
  // indices.
  const int2 ref = {int(clampf(u, 0, maxU)), int(clampf(v, 0, maxV))};
  const float3& refN = refNormal(ref);
  const float3& refV = refVertex(ref);
  const float3 referenceNormal = make3(refN.x, refN.y, refN.z);
  const float3 diff = make3(refV.x, refV.y, refV.z) - world;
  const bool tooFar = length(diff) > distThreshold;
  const float3 inNormal = make3(normal.x, normal.y, normal.z);
  const bool badNormal = dot(rotate(Ttrack, inNormal), referenceNormal) < normalThreshold;
  const int result = normal.x == kInvalidNormal            ? kTrackNoInput
                     : !inside                             ? kTrackOutside
                     : referenceNormal.x == kInvalidNormal ? kTrackNoReference
                     : tooFar                              ? kTrackTooFar
                     : badNormal                           ? kTrackBadNormal
                                                           : kTrackInlier;
  const bool inlier = result == kTrackInlier;
  const float3 rot = cross(world, referenceNormal);
  TrackData row;
  row.result = result;
  row.error = inlier ? dot(referenceNormal, diff) : 0.0f;
  row.J[0] = inlier ? referenceNormal.x : 0.0f;
  row.J[1] = inlier ? referenceNormal.y : 0.0f;
  row.J[2] = inlier ? referenceNormal.z : 0.0f;
  row.J[3] = inlier ? rot.x : 0.0f;
  row.J[4] = inlier ? rot.y : 0.0f;
  row.J[5] = inlier ? rot.z : 0.0f;
  return row;
}

// trackPoint for input pixel (x, y).
SLAMPERF_HD TrackData trackPixel(ImageView<const float3> inVertex, ImageView<const float3> inNormal,
                                 ImageView<const float3> refVertex, ImageView<const float3> refNormal,
                                 unsigned x, unsigned y, const Mat4& Ttrack, const Mat4& view,
                                 float distThreshold, float normalThreshold) {
  return trackPoint(inVertex(x, y), inNormal(x, y), refVertex, refNormal, Ttrack, view, distThreshold,
                    normalThreshold);
}

// Adds one pixel's TrackData to a reduction (see Reduction in kernels.h). Acc is float or double.
// Selects instead of an early exit, so CPU loops over pixels vectorise.
template <class Acc>
SLAMPERF_HD void accumulateTrack(Acc* sums, const TrackData& row) {
  const bool inlier = row.result >= kTrackInlier;
  const float e = inlier ? row.error : 0.0f;
  float J[6];
  for (int i = 0; i < 6; ++i) J[i] = inlier ? row.J[i] : 0.0f;
  sums[0] += Acc(e) * e;
  for (int i = 0; i < 6; ++i) sums[1 + i] += Acc(e) * J[i];
  int k = 7;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) sums[k++] += Acc(J[i]) * J[j];
  sums[28] += inlier ? 1 : 0;
  sums[29] += row.result == kTrackTooFar ? 1 : 0;
  sums[30] += row.result == kTrackBadNormal ? 1 : 0;
  sums[31] += !inlier && row.result > kTrackTooFar ? 1 : 0;
}

// ---- the TSDF volume ----

struct VolumeView {
  short2* data;
  uint3 size;
  float3 dim;
  SLAMPERF_HD short2& at(unsigned x, unsigned y, unsigned z) const {
    return data[x + size.x * (y + size.y * size_t(z))];
  }
  SLAMPERF_HD float tsdf(int x, int y, int z) const { return at(x, y, z).x * kShortToTsdf; }
  // The stored TSDF (tsdf * 32766) of voxel i. On the host it is read as the voxel's 32-bit word
  // (tsdf in the low half): GCC can vectorise gathers of 32-bit words, not of 16-bit ones. Voxel
  // indices are int (a volume has at most 1024^3 = 2^30 voxels, params.cpp): with 64-bit ones,
  // AVX2 gathers take 4 voxels an instruction instead of 8 and the index arithmetic has no vector
  // multiply.
  SLAMPERF_HD short storedTsdf(int i) const {
#if defined(__CUDA_ARCH__)
    return data[i].x;
#else
    static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "short2's x is the low half of its word");
    int32_t word;
    std::memcpy(&word, data + i, sizeof word);
    return short(word);
#endif
  }
  SLAMPERF_HD float3 voxelSize() const { return make3(dim.x / size.x, dim.y / size.y, dim.z / size.z); }
};

// A world position (metres, volume frame) in voxel units, where voxel (i, j, k)'s centre is at
// (i, j, k). Ray marches convert once per ray and then sample without divisions.
SLAMPERF_HD float3 toVoxel(const VolumeView& v, float3 pos) {
  return make3(pos.x * v.size.x / v.dim.x - 0.5f, pos.y * v.size.y / v.dim.y - 0.5f,
               pos.z * v.size.z / v.dim.z - 0.5f);
}
SLAMPERF_HD float3 directionToVoxel(const VolumeView& v, float3 dir) {
  return make3(dir.x * v.size.x / v.dim.x, dir.y * v.size.y / v.dim.y, dir.z * v.size.z / v.dim.z);
}

// Trilinear interpolation of the TSDF at a position in voxel units. Samples outside the grid
// repeat the edge voxels.
SLAMPERF_HD float interpVoxel(const VolumeView& v, float3 g) {
  const int bx = int(floorf(g.x)), by = int(floorf(g.y)), bz = int(floorf(g.z));
  const float fx = g.x - bx, fy = g.y - by, fz = g.z - bz;
  const int sx = int(v.size.x), sy = int(v.size.y), sz = int(v.size.z);
  // Offsets of the +x, +y and +z neighbours; at the grid's edge they are 0 (clamped).
  const int x0 = clampi(bx, 0, sx - 1), y0 = clampi(by, 0, sy - 1), z0 = clampi(bz, 0, sz - 1);
  const int dx = (bx >= 0 && bx < sx - 1) ? 1 : 0;
  const int dy = (by >= 0 && by < sy - 1) ? sx : 0;
  const int dz = (bz >= 0 && bz < sz - 1) ? sx * sy : 0;
  const int i = x0 + sx * (y0 + sy * z0);
  auto value = [&](int offset) { return float(v.storedTsdf(i + offset)); };
  const float c00 = value(0) * (1 - fx) + value(dx) * fx;
  const float c10 = value(dy) * (1 - fx) + value(dy + dx) * fx;
  const float c01 = value(dz) * (1 - fx) + value(dz + dx) * fx;
  const float c11 = value(dz + dy) * (1 - fx) + value(dz + dy + dx) * fx;
  return ((c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz) * kShortToTsdf;
}

SLAMPERF_HD float interpTsdf(const VolumeView& v, float3 pos) { return interpVoxel(v, toVoxel(v, pos)); }

// The TSDF of the voxel nearest to a position in voxel units (edge voxels outside the grid).
SLAMPERF_HD float nearestVoxel(const VolumeView& v, float3 g) {
  const int sx = int(v.size.x), sy = int(v.size.y), sz = int(v.size.z);
  const int x = clampi(int(floorf(g.x + 0.5f)), 0, sx - 1);
  const int y = clampi(int(floorf(g.y + 0.5f)), 0, sy - 1);
  const int z = clampi(int(floorf(g.z + 0.5f)), 0, sz - 1);
  return v.storedTsdf(x + sx * (y + sy * z)) * kShortToTsdf;
}

// TSDF gradient (per metre, up to a factor of 2): central differences one voxel apart of the
// trilinear field, i.e. the trilinear interpolation of the grid's central differences at the 8
// corners of the cell. Shares the cell's indices and weights among the 32 voxels it reads.
SLAMPERF_HD float3 gradTsdf(const VolumeView& v, float3 pos) {
  const float3 g = toVoxel(v, pos);
  const int bx = int(floorf(g.x)), by = int(floorf(g.y)), bz = int(floorf(g.z));
  const float fx = g.x - bx, fy = g.y - by, fz = g.z - bz;
  const int sx = int(v.size.x), sy = int(v.size.y), sz = int(v.size.z);
  int xs[4], ys[4], zs[4];  // coordinates b - 1 .. b + 2, clamped to the grid
  for (int i = 0; i < 4; ++i) {
    xs[i] = clampi(bx - 1 + i, 0, sx - 1);
    ys[i] = clampi(by - 1 + i, 0, sy - 1);
    zs[i] = clampi(bz - 1 + i, 0, sz - 1);
  }
  auto value = [&](int i, int j, int k) { return float(v.storedTsdf(xs[i] + sx * (ys[j] + sy * zs[k]))); };
  auto trilinear = [&](auto corner) {  // corner(a, b, c) for the cell's corners a, b, c in {0, 1}
    const float c00 = corner(0, 0, 0) * (1 - fx) + corner(1, 0, 0) * fx;
    const float c10 = corner(0, 1, 0) * (1 - fx) + corner(1, 1, 0) * fx;
    const float c01 = corner(0, 0, 1) * (1 - fx) + corner(1, 0, 1) * fx;
    const float c11 = corner(0, 1, 1) * (1 - fx) + corner(1, 1, 1) * fx;
    return (c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz;
  };
  const float gx = trilinear([&](int a, int b, int c) { return value(a + 2, b + 1, c + 1) - value(a, b + 1, c + 1); });
  const float gy = trilinear([&](int a, int b, int c) { return value(a + 1, b + 2, c + 1) - value(a + 1, b, c + 1); });
  const float gz = trilinear([&](int a, int b, int c) { return value(a + 1, b + 1, c + 2) - value(a + 1, b + 1, c); });
  return make3(gx, gy, gz) * kShortToTsdf / v.voxelSize();
}

SLAMPERF_HD short2 emptyVoxel() { return {short(kTsdfToShort), 0}; }

// Camera-frame position of the centre of voxel (x, y, z) is rowBase(y, z) + x * xStep: the
// integrate loops walk rows along x, and every backend computes positions this same way.
struct VoxelRow {
  float3 base;   // camera-frame centre of voxel (0, y, z)
  float3 xStep;  // camera-frame offset of one voxel along x
};

SLAMPERF_HD VoxelRow voxelRow(const VolumeView& v, const Mat4& invTrack, unsigned y, unsigned z) {
  const float3 size = v.voxelSize();
  const float3 world = make3(0.5f * size.x, (y + 0.5f) * size.y, (z + 0.5f) * size.z);
  return {transformPoint(invTrack, world), rotate(invTrack, make3(size.x, 0, 0))};
}

// One voxel's TSDF update from the depth its centre projects onto (camera-frame position pos).
// Voxels behind the surface by more than mu, outside the image, or without depth keep their value.
// Written without early exits so that CPU loops over a row vectorise.
SLAMPERF_HD short2 tsdfUpdated(short2 voxel, float3 pos, ImageView<const float> depth, const Mat4& K, float mu,
                               float maxWeight) {
  const float3 cam = rotate(K, pos);
  // K's last row is (0, 0, 1), so cam.z is pos.z: one reciprocal serves the projection and the
  // ray's length, and mu's is the loop's (divisions bound the CPU loops: 2 a voxel, not 6).
  const float invZ = 1.0f / pos.z;
  const float u = cam.x * invZ + 0.5f, v = cam.y * invZ + 0.5f;
  const float maxU = depth.size.x - 1.0f, maxV = depth.size.y - 1.0f;
  const bool inside = (pos.z >= 0.0001f) & (u >= 0) & (u <= maxU) & (v >= 0) & (v <= maxV);
  // The clamped pixel is always safe to read; its sample only counts when inside.
  const float d = depth(int2{int(clampf(u, 0, maxU)), int(clampf(v, 0, maxV))});
  // Distance along the ray, not along z: scale the z difference by the ray's length per unit z.
  const float diff = (d - pos.z) * sqrtf(1 + sq(pos.x * invZ) + sq(pos.y * invZ));
  const float sdf = minf(1.0f, diff * (1.0f / mu));
  const float tsdf = voxel.x * kShortToTsdf, weight = voxel.y;
  const float fused = clampf((weight * tsdf + sdf) / (weight + 1), -1.0f, 1.0f);
  const bool update = inside & (d != 0) & (diff > -mu);
  const short fusedTsdf = short(fused * kTsdfToShort), fusedWeight = short(minf(weight + 1, maxWeight));
  return {update ? fusedTsdf : voxel.x, update ? fusedWeight : voxel.y};
}

// The x range [first, last) of a voxel row whose centres can project into the depth image and
// lie no deeper than maxZ (a voxel deeper than the deepest sample + mu is never updated). Each
// condition of tsdfUpdated's tests is linear in x, so this is exact up to rounding; one voxel of
// margin on each side keeps it conservative (tsdfUpdated still tests every voxel).
SLAMPERF_HD void rowInFrustum(const VoxelRow& row, const Mat4& K, uint2 depthSize, int resolution, int& first,
                              int& last, float maxZ = INFINITY) {
  float lo = 0, hi = float(resolution);
  // Keeps a * x + b >= 0 within [lo, hi].
  auto clip = [&](float a, float b) {
    if (a > 0) lo = fmaxf(lo, -b / a);
    else if (a < 0) hi = fminf(hi, -b / a);
    else if (b < 0) hi = lo - 1;
  };
  const float3 c = rotate(K, row.base), dc = rotate(K, row.xStep);  // cam(x) = c + x * dc
  clip(dc.z, c.z - 0.0001f);                                          // z >= 1e-4
  clip(-dc.z, maxZ - c.z);                                             // z <= maxZ
  clip(dc.x + 0.5f * dc.z, c.x + 0.5f * c.z);                          // u >= 0
  clip((depthSize.x - 1.5f) * dc.z - dc.x, (depthSize.x - 1.5f) * c.z - c.x);  // u <= w - 1
  clip(dc.y + 0.5f * dc.z, c.y + 0.5f * c.z);                          // v >= 0
  clip((depthSize.y - 1.5f) * dc.z - dc.y, (depthSize.y - 1.5f) * c.z - c.y);  // v <= h - 1
  if (!(hi >= lo)) {
    first = last = 0;
    return;
  }
  first = int(fmaxf(floorf(lo) - 1, 0.0f));
  last = int(fminf(ceilf(hi) + 2, float(resolution)));
}

// ---- raycasting ----

// fminf and fmaxf as selects, dropping a NaN as they do: GCC inlines and vectorises these, where
// it calls libm for fminf and fmaxf.
SLAMPERF_HD float fminSelect(float a, float b) { return (a < b) | (b != b) ? a : b; }
SLAMPERF_HD float fmaxSelect(float a, float b) { return (a > b) | (b != b) ? a : b; }

// A ray (origin + t * direction, t in camera depth units) marched through the volume to its zero
// crossing. Through empty space it takes large steps (0.75 mu) reading only the nearest voxel;
// where that voxel's TSDF falls below 0.8 (a surface within about 0.8 mu) it backs up one large
// step and walks one voxel at a time on the trilinear field, so the crossing is found as finely as
// SLAMBench's all-trilinear march finds it. raycastRay runs the phases one after another; the
// step functions take the state as scalars, so that CPU loops can run many rays in SIMD lanes.
// Those loops step every lane, ended rays too, and keep only the results of the lanes in the
// phase; so each step samples the volume before any early return (at marchPoint, finite for an
// ended ray). A sample taken only after a test makes GCC load the ray's state under that test's
// mask with AVX-512 merge-masking: the lanes that fail it then compute on a register's leftovers,
// integer bits among them, which are denormal operands (a microcode assist each on Intel CPUs).
struct RayMarch {
  enum Phase : int { kCoarse, kBackUp, kFine, kHit, kMiss };
  float3 o, d;        // origin and direction in voxel units
  float tNear, tFar;  // the part of the ray inside the volume and the planes
  float t;            // where the next sample is
  float lastStep;     // the coarse march's last step
  float fT, fTT;      // the fine march's last two samples
  float stepSize;     // the fine march's last step
  int phase;
};

// The point at t along a march (origin o, direction d, voxel units) where the sample counts, else
// the origin: a finite point for the discarded sample of an ended ray (whose t may be infinite
// after a miss).
SLAMPERF_HD float3 marchPoint(float3 o, float3 d, float t, bool counts) { return o + d * (counts ? t : 0.0f); }

// The march's start: kCoarse, or kMiss when the ray misses the volume or starts inside or behind a
// surface.
SLAMPERF_HD RayMarch rayStart(const VolumeView& v, float3 origin, float3 direction, const RaycastParams& p) {
  RayMarch r{};
  const float3 inv = make3(1.0f / direction.x, 1.0f / direction.y, 1.0f / direction.z);
  const float3 tBottom = -origin * inv, tTop = (v.dim - origin) * inv;
  const float3 tMin = make3(fminSelect(tTop.x, tBottom.x), fminSelect(tTop.y, tBottom.y),
                            fminSelect(tTop.z, tBottom.z));
  const float3 tMax = make3(fmaxSelect(tTop.x, tBottom.x), fmaxSelect(tTop.y, tBottom.y),
                            fmaxSelect(tTop.z, tBottom.z));
  r.tNear = fmaxSelect(fmaxSelect(fmaxSelect(tMin.x, tMin.y), tMin.z), p.nearPlane);
  r.tFar = fminSelect(fminSelect(fminSelect(tMax.x, tMax.y), tMax.z), p.farPlane);
  r.o = toVoxel(v, origin);
  r.d = directionToVoxel(v, direction);
  r.t = r.tNear;
  r.phase = RayMarch::kMiss;
  if (!(r.tNear < r.tFar)) return r;
  r.fT = interpVoxel(v, r.o + r.d * r.tNear);
  if (r.fT > 0) r.phase = RayMarch::kCoarse;
  return r;
}

// One step of the coarse march: samples the nearest voxel at t and moves t on. Returns the next
// phase: kCoarse, kBackUp (a surface is near) or kMiss (t is past tFar).
SLAMPERF_HD int coarseStep(const VolumeView& v, float3 o, float3 d, float tFar, float& t, float& lastStep,
                           const RaycastParams& p) {
  const float f = nearestVoxel(v, marchPoint(o, d, t, t < tFar));
  if (!(t < tFar)) return RayMarch::kMiss;
  if (!(f >= 0.8f)) return RayMarch::kBackUp;
  // A saturated voxel (TSDF 1) has no surface within mu: step mu there, 0.75 mu elsewhere.
  lastStep = f >= 1.0f ? p.mu : p.largeStep;
  t += lastStep;
  return RayMarch::kCoarse;
}

// From kBackUp to kFine: one large step back (none from the start) and the fine march's first step.
SLAMPERF_HD void backUp(const VolumeView& v, float3 o, float3 d, float tNear, float lastStep, float& t, float& fT,
                        float& fTT, float& stepSize, const RaycastParams& p) {
  // The step back is taken unless the march is at its start (t > tNear, so t is finite).
  const bool stepsBack = t > tNear;
  const float tBack = fmaxSelect(t - lastStep, tNear);
  const float fBack = interpVoxel(v, marchPoint(o, d, tBack, stepsBack));
  t = stepsBack ? tBack : t;
  fT = stepsBack ? fBack : fT;
  // Near a surface the TSDF says how far it is (about f * mu along the normal, no less along the
  // ray): step half that, but at least one voxel, so the last two samples bracket the crossing
  // at most one voxel apart.
  fTT = fT;
  stepSize = fmaxSelect(p.step, 0.5f * fT * p.mu);
  t += stepSize;
}

// One step of the fine march: samples the trilinear field at t. Returns the next phase: kFine,
// kHit (the last sample is behind the surface; also when t is past tFar right after a back-up
// onto a negative sample) or kMiss (t is past tFar).
SLAMPERF_HD int fineStep(const VolumeView& v, float3 o, float3 d, float tFar, float& t, float& fT, float& fTT,
                         float& stepSize, const RaycastParams& p) {
  const float f = interpVoxel(v, marchPoint(o, d, t, t < tFar));
  if (!(t < tFar)) return fTT < 0 ? RayMarch::kHit : RayMarch::kMiss;
  fTT = f;
  if (fTT < 0) return RayMarch::kHit;
  fT = fTT;
  stepSize = fmaxSelect(p.step, 0.5f * fT * p.mu);
  t += stepSize;
  return RayMarch::kFine;
}

// The zero crossing of a march that ended in kHit as (position, t), by linear interpolation
// between its last two samples; w = 0 for any other phase.
SLAMPERF_HD float4 rayHit(float3 origin, float3 direction, int phase, float t, float fT, float fTT, float stepSize) {
  if (phase != RayMarch::kHit) return make4(0, 0, 0, 0);
  t -= stepSize * fTT / (fTT - fT);
  const float3 hit = origin + direction * t;
  return make4(hit.x, hit.y, hit.z, t);
}

// The zero crossing along the ray as (position, t), or w = 0 when there is none.
SLAMPERF_HD float4 raycastRay(const VolumeView& v, float3 origin, float3 direction, const RaycastParams& p) {
  RayMarch r = rayStart(v, origin, direction, p);
  while (r.phase == RayMarch::kCoarse) r.phase = coarseStep(v, r.o, r.d, r.tFar, r.t, r.lastStep, p);
  if (r.phase == RayMarch::kBackUp) {
    backUp(v, r.o, r.d, r.tNear, r.lastStep, r.t, r.fT, r.fTT, r.stepSize, p);
    r.phase = RayMarch::kFine;
  }
  while (r.phase == RayMarch::kFine) r.phase = fineStep(v, r.o, r.d, r.tFar, r.t, r.fT, r.fTT, r.stepSize, p);
  return rayHit(origin, direction, r.phase, r.t, r.fT, r.fTT, r.stepSize);
}

// view: reference camera -> world composed with K^-1 (pixel (x, y, 1) -> world ray).
SLAMPERF_HD float4 raycastPixel(const VolumeView& v, unsigned x, unsigned y, const Mat4& view,
                                const RaycastParams& p) {
  return raycastRay(v, translation(view), rotate(view, make3(float(x), float(y), 1.0f)), p);
}

SLAMPERF_HD float3 surfaceNormal(const VolumeView& v, float3 hit) {
  const float3 g = gradTsdf(v, hit);
  const float n = length(g);
  return n > 0 ? g * (1.0f / n) : make3(kInvalidNormal, 0, 0);
}

// ---- rendering ----

SLAMPERF_HD uchar4 grey(unsigned char level) { return {level, level, level, 255}; }

// Depth as a colour ramp from near (red) through green to far (blue); no reading is black,
// out of range white.
SLAMPERF_HD uchar4 renderDepthPixel(float d, float nearPlane, float farPlane) {
  if (d <= 0) return {0, 0, 0, 255};
  if (d < nearPlane || d > farPlane) return grey(255);
  const float h = (d - nearPlane) / (farPlane - nearPlane) * 2.0f;  // 0..2
  const float r = clampf(1 - h, 0, 1), g = clampf(h < 1 ? h : 2 - h, 0, 1), b = clampf(h - 1, 0, 1);
  return {(unsigned char)(r * 255), (unsigned char)(g * 255), (unsigned char)(b * 255), 255};
}

SLAMPERF_HD uchar4 renderTrackPixel(const TrackData& t) {
  switch (t.result) {
    case kTrackInlier: return grey(128);
    case kTrackNoInput: return {0, 0, 0, 255};
    case kTrackOutside: return {255, 0, 0, 255};
    case kTrackNoReference: return {0, 255, 0, 255};
    case kTrackTooFar: return {0, 0, 255, 255};
    case kTrackBadNormal: return {255, 255, 0, 255};
    default: return grey(255);
  }
}

// Lambertian shading of the surface at a raycast hit with normal n (black where there is no hit,
// w <= 0, or no normal).
SLAMPERF_HD uchar4 shadeSurface(float4 hit, float3 n, float3 light, float3 ambient) {
  if (hit.w <= 0 || n.x == kInvalidNormal) return {0, 0, 0, 255};
  const float3 pos = xyz(hit);
  const float diffuse = fmaxSelect(dot(n, normalize(light - pos)), 0.0f);
  const float3 c = make3(clampf(diffuse + ambient.x, 0, 1), clampf(diffuse + ambient.y, 0, 1),
                         clampf(diffuse + ambient.z, 0, 1)) * 255.0f;
  return {(unsigned char)c.x, (unsigned char)c.y, (unsigned char)c.z, 255};
}

// Lambertian shading of the surface seen through a pixel.
SLAMPERF_HD uchar4 renderVolumePixel(const VolumeView& v, unsigned x, unsigned y, const Mat4& view,
                                     const RaycastParams& p, float3 light, float3 ambient) {
  const float4 hit = raycastPixel(v, x, y, view, p);
  const float3 n = hit.w > 0 ? surfaceNormal(v, xyz(hit)) : make3(kInvalidNormal, 0, 0);
  return shadeSurface(hit, n, light, ambient);
}

}  // namespace slamperf::kfusion
