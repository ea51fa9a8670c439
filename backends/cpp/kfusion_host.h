// KinectFusion on the CPU: the loops over kernels/kfusion/math.h, written once for every CPU
// backend. `Loop` says how a loop's outer iterations run: one after another (cpp) or spread over
// threads (openmp). Everything else about the CPU backends is the same, so it lives here.
#pragma once

#include <algorithm>
#include <array>
#include <climits>
#include <cstring>
#include <vector>

#include "cpp/host_device.h"
#include "kfusion/kernels.h"
#include "kfusion/math.h"

namespace slamperf::kfusion {

template <class T>
ImageView<T> hostView(DeviceImage<T>& image) {
  return {hostData(image), image.size()};
}
template <class T>
ImageView<const T> hostView(const DeviceImage<T>& image) {
  return {hostData(image), image.size()};
}
inline VolumeView hostView(const DeviceVolume& volume) {
  const VolumeGeometry& g = volume.geometry();
  return {static_cast<short2*>(static_cast<HostBuffer&>(volume.buffer()).data()), g.resolution, g.dimension};
}

// Loop must provide `template <class F> void forEach(int n, F&& f)` calling f(0..n-1), in any order
// and concurrently if it likes.
template <class Loop>
class HostKernels : public Kernels {
 public:
  HostKernels(std::unique_ptr<Device> device, Loop loop) : device_(std::move(device)), loop_(loop) {}
  Device& device() override { return *device_; }

 protected:
  void runAcquire(DeviceImage<uint16_t>& out, const uint16_t* hostDepthMm) override { out.upload(hostDepthMm); }

  void runMm2meters(DeviceImage<float>& out, const DeviceImage<uint16_t>& in, int ratio) override {
    auto o = hostView(out);
    auto i = hostView(in);
    loop_.forEach(o.size.y, [&](int y) {
      for (unsigned x = 0; x < o.size.x; ++x) o(x, y) = mm2metersPixel(i, x, y, ratio);
    });
  }

  // Taps outer, pixels inner, so the inner loop runs along a row and vectorises; each pixel still
  // adds its taps in bilateralPixel's order, so the result is the same to the bit. Away from the
  // row's ends a tap's samples are contiguous (plain vector loads); only the ends clamp (gathers).
  void runBilateralFilter(DeviceImage<float>& out, const DeviceImage<float>& in, const std::vector<float>& gaussian,
                          float eDelta, int radius) override {
    auto o = hostView(out);
    auto i = hostView(in);
    const int w = int(o.size.x), h = int(o.size.y);
    const int interiorFirst = std::min(radius, w), interiorLast = std::max(interiorFirst, w - radius);
    const float rangeScale = bilateralRangeScale(eDelta);
    loop_.forEach(h, [&](int y) {
      thread_local std::vector<float> weighted, sum;
      weighted.assign(w, 0.0f);
      sum.assign(w, 0.0f);
      const BilateralRow r{weighted.data(), sum.data(), &i(0, y), w, rangeScale};
      for (int dy = -radius; dy <= radius; ++dy) {
        const float* row = &i(0, clampi(y + dy, 0, h - 1));
        for (int dx = -radius; dx <= radius; ++dx) {
          const float spatial = gaussian[dx + radius] * gaussian[dy + radius];
          r.template addTaps<true>(row, dx, spatial, 0, interiorFirst);
          r.template addTaps<false>(row, dx, spatial, interiorFirst, interiorLast);
          r.template addTaps<true>(row, dx, spatial, interiorLast, w);
        }
      }
      for (int x = 0; x < w; ++x) o(x, y) = r.centre[x] == 0 ? 0.0f : weighted[x] / sum[x];
    });
  }

  void runHalfSample(DeviceImage<float>& out, const DeviceImage<float>& in, float eDelta, int radius) override {
    auto o = hostView(out);
    auto i = hostView(in);
    loop_.forEach(o.size.y, [&](int y) {
      for (unsigned x = 0; x < o.size.x; ++x) o(x, y) = halfSamplePixel(i, x, y, eDelta, radius);
    });
  }

  void runDepth2vertex(DeviceImage<float3>& vertex, const DeviceImage<float>& depth, const Mat4& invK) override {
    auto o = hostView(vertex);
    auto d = hostView(depth);
    loop_.forEach(o.size.y, [&](int y) {
      for (unsigned x = 0; x < o.size.x; ++x) o(x, y) = depth2vertexPixel(d, x, y, invK);
    });
  }

  void runVertex2normal(DeviceImage<float3>& normal, const DeviceImage<float3>& vertex) override {
    auto o = hostView(normal);
    auto v = hostView(vertex);
    loop_.forEach(o.size.y, [&](int y) {
      for (unsigned x = 0; x < o.size.x; ++x) o(x, y) = vertex2normalPixel(v, x, y);
    });
  }

  void runTrack(DeviceImage<TrackData>& out, const DeviceImage<float3>& inVertex, const DeviceImage<float3>& inNormal,
                const DeviceImage<float3>& refVertex, const DeviceImage<float3>& refNormal, const Mat4& Ttrack,
                const Mat4& view, float distThreshold, float normalThreshold) override {
    auto o = hostView(out);
    auto iv = hostView(inVertex), in = hostView(inNormal), rv = hostView(refVertex), rn = hostView(refNormal);
    const int w = int(o.size.x);
    loop_.forEach(o.size.y, [&](int y) {
      // Row pointers: unlike the views' 32-bit index arithmetic, they give GCC affine accesses.
      const float3 *vertex = &iv(0, y), *normal = &in(0, y);
      TrackData* row = &o(0, y);
      auto point = [&](int x) {
        return trackPoint(vertex[x], normal[x], rv, rn, Ttrack, view, distThreshold, normalThreshold);
      };
      // Blocks of 8 pixels: their TrackData by member (a store per member for the block), then
      // transposed into 8 rows. GCC would otherwise store each member of each pixel alone.
      int x0 = 0;
      for (; x0 + 8 <= w; x0 += 8) {
        Floats8 members[8];
#pragma omp simd
        for (int l = 0; l < 8; ++l) {
          const TrackData t = point(x0 + l);
          members[0][l] = bitsToFloat(t.result), members[1][l] = t.error;
          for (int k = 0; k < 6; ++k) members[2 + k][l] = t.J[k];
        }
        transpose8(members);
        std::memcpy(row + x0, members, sizeof members);
      }
      for (int x = x0; x < w; ++x) row[x] = point(x);
    });
  }

  // accumulateTrack's sums, laid out for SIMD: with w = (e, J0..J5) (zero unless inlier), [0..27]
  // are the upper triangle of sum w w^T, row-major. Per pixel, lane j of products[i] adds w_i times
  // lane j of the TrackData (0, e, J0..J5), with masked adds (lane 0 is unused, and zeroed: it
  // holds the result code's bits, a denormal or NaN as a float, and Intel CPUs take a microcode
  // assist on every multiply by a denormal, which made reduce 50x slower there): 7
  // broadcasts, multiplies and adds instead of 28 scalar ones. Each sum adds its pixels one after
  // another in float over chunks of kChunk pixels, the chunks in double per row, then the rows in
  // row order: the same bits as a plain loop over accumulateTrack<float> in such chunks, accurate
  // to about 1e-7 relative, and independent of how rows were spread over threads.
  Reduction runReduce(const DeviceImage<TrackData>& in, uint2 size) override {
    auto t = hostView(in);
    rowSums_.resize(size.y);
    loop_.forEach(size.y, [&](int y) { rowSums_[y] = reduceRow(&t(0, y), size.x); });
    std::array<double, kReductionSize> total{};
    for (const auto& row : rowSums_)
      for (int i = 0; i < kReductionSize; ++i) total[i] += row[i];
    Reduction result;
    for (int i = 0; i < kReductionSize; ++i) result[i] = float(total[i]);
    return result;
  }

  void runInitVolume(DeviceVolume& volume) override {
    VolumeView v = hostView(volume);
    loop_.forEach(v.size.z, [&](int z) {
      for (unsigned y = 0; y < v.size.y; ++y)
        for (unsigned x = 0; x < v.size.x; ++x) v.at(x, y, z) = emptyVoxel();
    });
  }

  // Rows along x, skipping the parts of each row that cannot project into the image or lie beyond
  // the deepest sample.
  void runIntegrate(DeviceVolume& volume, const DeviceImage<float>& depth, const Mat4& invTrack, const Mat4& K,
                    float mu, float maxWeight) override {
    VolumeView v = hostView(volume);
    auto d = hostView(depth);
    float deepest = 0;
    for (size_t i = 0; i < depth.count(); ++i) deepest = maxf(deepest, d.data[i]);
    const float maxZ = deepest + mu;
    loop_.forEach(v.size.z, [&](int z) {
      for (unsigned y = 0; y < v.size.y; ++y) {
        const VoxelRow row = voxelRow(v, invTrack, y, z);
        int first, last;
        rowInFrustum(row, K, d.size, int(v.size.x), first, last, maxZ);
        short2* voxels = &v.at(0, y, z);
#pragma omp simd
        for (int x = first; x < last; ++x)
          voxels[x] = tsdfUpdated(voxels[x], row.base + row.xStep * float(x), d, K, mu, maxWeight);
      }
    });
  }

  void runRaycast(DeviceImage<float3>& vertex, DeviceImage<float3>& normal, const DeviceVolume& volume,
                  const Mat4& view, const RaycastParams& params) override {
    auto ov = hostView(vertex);
    auto on = hostView(normal);
    const VolumeView v = hostView(volume);
    loop_.forEach(ov.size.y, [&](int y) {
      raycastRow(v, view, params, y, int(ov.size.x), [&](int x, float4 hit, float3 n) {
        ov(x, y) = hit.w > 0 ? xyz(hit) : make3(0.0f);
        on(x, y) = n;
      });
    });
  }

  void runRenderDepth(DeviceImage<uchar4>& out, const DeviceImage<float>& depth, float nearPlane,
                      float farPlane) override {
    auto o = hostView(out);
    auto d = hostView(depth);
    loop_.forEach(o.size.y, [&](int y) {
      for (unsigned x = 0; x < o.size.x; ++x) o(x, y) = renderDepthPixel(d(x, y), nearPlane, farPlane);
    });
  }

  void runRenderTrack(DeviceImage<uchar4>& out, const DeviceImage<TrackData>& data) override {
    auto o = hostView(out);
    auto t = hostView(data);
    loop_.forEach(o.size.y, [&](int y) {
      for (unsigned x = 0; x < o.size.x; ++x) o(x, y) = renderTrackPixel(t(x, y));
    });
  }

  void runRenderVolume(DeviceImage<uchar4>& out, const DeviceVolume& volume, const Mat4& view,
                       const RaycastParams& params, float3 light, float3 ambient) override {
    auto o = hostView(out);
    const VolumeView v = hostView(volume);
    loop_.forEach(o.size.y, [&](int y) {
      raycastRow(v, view, params, y, int(o.size.x),
                 [&](int x, float4 hit, float3 n) { o(x, y) = shadeSurface(hit, n, light, ambient); });
    });
  }

 private:
  std::unique_ptr<Device> device_;
  Loop loop_;
  std::vector<std::array<double, kReductionSize>> rowSums_;

  // One row of the bilateral filter's sums, and the loop that adds one tap (dx, spatial) to the
  // pixels [first, last): clamped reads at the row's ends, contiguous ones elsewhere.
  struct BilateralRow {
    float *weighted, *sum;
    const float* centre;
    int width;
    float rangeScale;
    template <bool kClamped>
    void addTaps(const float* row, int dx, float spatial, int first, int last) const {
#pragma omp simd
      for (int x = first; x < last; ++x) {
        const float sample = row[kClamped ? clampi(x + dx, 0, width - 1) : x + dx];
        const float factor = bilateralWeight(sample, centre[x], spatial, rangeScale);
        weighted[x] += factor * sample;
        sum[x] += factor;
      }
    }
  };

  // Raycasts row y of a w-pixel image with its rays marched in SIMD lanes, calling hit(x,
  // raycastPixel's result, surfaceNormal there or kInvalidNormal without a hit) per pixel. One ray
  // alone is a chain of dependent loads and branches that leaves the core mostly waiting; in lanes
  // the volume's loads become gathers of many rays. The lanes run raycastRay's step functions on
  // its state, so the results are its bits.
  // Two vectors of floats: 32 rays measured best with AVX-512, 16 with AVX2 (docs/PERFORMANCE.md).
#if defined(__AVX512F__)
  static constexpr int kRayLanes = 32;
#elif defined(__AVX__)
  static constexpr int kRayLanes = 16;
#else
  static constexpr int kRayLanes = 8;
#endif

  // One row's march states, one array per member, padded to whole blocks of kRayLanes.
  struct RayRow {
    std::vector<float> dirX, dirY, dirZ, oX, oY, oZ, dX, dY, dZ, tNear, tFar, t, lastStep, fT, fTT, stepSize;
    std::vector<int> phase;
    void resize(size_t n) {
      for (std::vector<float>* a :
           {&dirX, &dirY, &dirZ, &oX, &oY, &oZ, &dX, &dY, &dZ, &tNear, &tFar, &t, &lastStep, &fT, &fTT, &stepSize})
        a->resize(n);
      phase.resize(n);
    }
  };

  template <class Hit>
  static void raycastRow(const VolumeView& volume, const Mat4& view, const RaycastParams& params, int y, int w,
                         Hit&& hit) {
    // Local copies: GCC cannot vectorise the loads of their members inside the lanes' branches
    // from behind references (masked loads of one address).
    const VolumeView v = volume;
    const RaycastParams p = params;
    const float3 origin = translation(view);
    const int padded = (w + kRayLanes - 1) / kRayLanes * kRayLanes;
    thread_local RayRow row;
    row.resize(size_t(padded));
    float *dirX = row.dirX.data(), *dirY = row.dirY.data(), *dirZ = row.dirZ.data();
    float *oX = row.oX.data(), *oY = row.oY.data(), *oZ = row.oZ.data();
    float *dX = row.dX.data(), *dY = row.dY.data(), *dZ = row.dZ.data();
    float *tNear = row.tNear.data(), *tFar = row.tFar.data(), *t = row.t.data(), *lastStep = row.lastStep.data();
    float *fT = row.fT.data(), *fTT = row.fTT.data(), *stepSize = row.stepSize.data();
    int* phase = row.phase.data();

    // Start, coarse march and back-up, a block of neighbouring rays in lockstep: they take about
    // as many coarse steps. Lanes past w are kMiss.
    for (int x0 = 0; x0 < padded; x0 += kRayLanes) {
      for (int x = x0; x < x0 + kRayLanes; ++x) {
        const float3 direction = rotate(view, make3(float(x), float(y), 1.0f));
        RayMarch r{};
        r.phase = RayMarch::kMiss;
        if (x < w) r = rayStart(v, origin, direction, p);
        dirX[x] = direction.x, dirY[x] = direction.y, dirZ[x] = direction.z;
        oX[x] = r.o.x, oY[x] = r.o.y, oZ[x] = r.o.z, dX[x] = r.d.x, dY[x] = r.d.y, dZ[x] = r.d.z;
        tNear[x] = r.tNear, tFar[x] = r.tFar, t[x] = r.t, lastStep[x] = r.lastStep;
        fT[x] = r.fT, fTT[x] = r.fTT, stepSize[x] = r.stepSize, phase[x] = r.phase;
      }
      // Every lane steps from its own state and only the lanes in the phase keep the result: under
      // a branch, GCC loads the state with AVX-512 merge-masking, and the skipped lanes then compute
      // on a register's leftovers (integer bits among them: denormal operands).
      for (int marching = 1; marching;) {
        marching = 0;
#pragma omp simd reduction(+ : marching)
        for (int x = x0; x < x0 + kRayLanes; ++x) {
          float tx = t[x], lastStepx = lastStep[x];
          const int next =
              coarseStep(v, make3(oX[x], oY[x], oZ[x]), make3(dX[x], dY[x], dZ[x]), tFar[x], tx, lastStepx, p);
          const bool stepped = phase[x] == RayMarch::kCoarse;
          phase[x] = stepped ? next : phase[x];
          t[x] = stepped ? tx : t[x];
          lastStep[x] = stepped ? lastStepx : lastStep[x];
          marching += stepped & (next == RayMarch::kCoarse);
        }
      }
#pragma omp simd
      for (int x = x0; x < x0 + kRayLanes; ++x) {
        float tx = t[x], fTx = fT[x], fTTx, stepSizex;
        backUp(v, make3(oX[x], oY[x], oZ[x]), make3(dX[x], dY[x], dZ[x]), tNear[x], lastStep[x], tx, fTx, fTTx,
               stepSizex, p);
        const bool backedUp = phase[x] == RayMarch::kBackUp;
        t[x] = backedUp ? tx : t[x];
        fT[x] = backedUp ? fTx : fT[x];
        fTT[x] = backedUp ? fTTx : fTT[x];
        stepSize[x] = backedUp ? stepSizex : stepSize[x];
        phase[x] = backedUp ? int(RayMarch::kFine) : phase[x];
      }
    }

    // The fine march takes from one to a dozen steps, so a block in lockstep would leave most
    // lanes waiting: instead a lane whose ray ends takes the row's next ray in kFine.
    // Zeroed, and every lane steps (only kFine lanes keep the result), as in the lockstep march:
    // a lane without a ray holds zeros, never stack garbage or a masked load's leftovers (a
    // denormal operand costs a microcode assist on Intel CPUs).
    float laneOX[kRayLanes] = {}, laneOY[kRayLanes] = {}, laneOZ[kRayLanes] = {}, laneDX[kRayLanes] = {},
          laneDY[kRayLanes] = {}, laneDZ[kRayLanes] = {}, laneTFar[kRayLanes] = {}, laneT[kRayLanes] = {},
          laneFT[kRayLanes] = {}, laneFTT[kRayLanes] = {}, laneStepSize[kRayLanes] = {};
    int lanePhase[kRayLanes], laneRay[kRayLanes];
    int next = 0, occupied = 0;
    auto take = [&](int l) {  // the next ray in kFine into lane l, if any
      while (next < w && phase[next] != RayMarch::kFine) ++next;
      if (next == w) {
        laneRay[l] = -1, lanePhase[l] = RayMarch::kMiss;
        return false;
      }
      const int x = next++;
      laneOX[l] = oX[x], laneOY[l] = oY[x], laneOZ[l] = oZ[x], laneDX[l] = dX[x], laneDY[l] = dY[x], laneDZ[l] = dZ[x];
      laneTFar[l] = tFar[x], laneT[l] = t[x], laneFT[l] = fT[x], laneFTT[l] = fTT[x], laneStepSize[l] = stepSize[x];
      lanePhase[l] = RayMarch::kFine, laneRay[l] = x;
      return true;
    };
    for (int l = 0; l < kRayLanes; ++l) occupied += take(l);
    while (occupied > 0) {
#pragma omp simd
      for (int l = 0; l < kRayLanes; ++l) {
        float tl = laneT[l], fTl = laneFT[l], fTTl = laneFTT[l], stepSizel = laneStepSize[l];
        const int after = fineStep(v, make3(laneOX[l], laneOY[l], laneOZ[l]), make3(laneDX[l], laneDY[l], laneDZ[l]),
                                   laneTFar[l], tl, fTl, fTTl, stepSizel, p);
        const bool stepped = lanePhase[l] == RayMarch::kFine;
        lanePhase[l] = stepped ? after : lanePhase[l];
        laneT[l] = stepped ? tl : laneT[l];
        laneFT[l] = stepped ? fTl : laneFT[l];
        laneFTT[l] = stepped ? fTTl : laneFTT[l];
        laneStepSize[l] = stepped ? stepSizel : laneStepSize[l];
      }
      for (int l = 0; l < kRayLanes; ++l) {
        if (laneRay[l] < 0 || lanePhase[l] == RayMarch::kFine) continue;
        const int x = laneRay[l];
        t[x] = laneT[l], fT[x] = laneFT[l], fTT[x] = laneFTT[l], stepSize[x] = laneStepSize[l];
        phase[x] = lanePhase[l];
        if (!take(l)) --occupied;
      }
    }

    // The hits, and their surface normals (kInvalidNormal without a hit). The normals are
    // computed in every lane of a block with a hit and kept where there is one: GCC does not
    // vectorise the loop with the call under a condition.
    for (int x0 = 0; x0 < w; x0 += kRayLanes) {
      float hitX[kRayLanes], hitY[kRayLanes], hitZ[kRayLanes], hitT[kRayLanes];
      float nX[kRayLanes], nY[kRayLanes], nZ[kRayLanes];
      int hits = 0;
#pragma omp simd reduction(+ : hits)
      for (int l = 0; l < kRayLanes; ++l) {
        const int x = x0 + l;
        const float4 h = rayHit(origin, make3(dirX[x], dirY[x], dirZ[x]), phase[x], t[x], fT[x], fTT[x], stepSize[x]);
        hitX[l] = h.x, hitY[l] = h.y, hitZ[l] = h.z, hitT[l] = h.w;
        hits += h.w > 0;
      }
      if (hits == 0) {
        std::fill(nX, nX + kRayLanes, kInvalidNormal);
        std::fill(nY, nY + kRayLanes, 0.0f);
        std::fill(nZ, nZ + kRayLanes, 0.0f);
      } else {
#pragma omp simd
        for (int l = 0; l < kRayLanes; ++l) {
          const float3 normal = surfaceNormal(v, make3(hitX[l], hitY[l], hitZ[l]));
          const bool found = hitT[l] > 0;
          nX[l] = found ? normal.x : kInvalidNormal, nY[l] = found ? normal.y : 0, nZ[l] = found ? normal.z : 0;
        }
      }
      for (int l = 0; l < std::min(kRayLanes, w - x0); ++l)
        hit(x0 + l, make4(hitX[l], hitY[l], hitZ[l], hitT[l]), make3(nX[l], nY[l], nZ[l]));
    }
  }

  using Floats8 = float __attribute__((vector_size(32)));
  using Ints8 = int __attribute__((vector_size(32)));
  static constexpr unsigned kChunk = 64;

  // m[i][j] <-> m[j][i]: pairs of lanes, then pairs of pairs, then halves (unpack, shuffle, permute).
  static void transpose8(Floats8 (&m)[8]) {
    Floats8 a[8], b[8];
    for (int i = 0; i < 8; i += 2) {
      a[i] = __builtin_shuffle(m[i], m[i + 1], Ints8{0, 8, 1, 9, 4, 12, 5, 13});
      a[i + 1] = __builtin_shuffle(m[i], m[i + 1], Ints8{2, 10, 3, 11, 6, 14, 7, 15});
    }
    for (int i = 0; i < 8; i += 4)
      for (int j = 0; j < 2; ++j) {
        b[i + 2 * j] = __builtin_shuffle(a[i + j], a[i + j + 2], Ints8{0, 1, 8, 9, 4, 5, 12, 13});
        b[i + 2 * j + 1] = __builtin_shuffle(a[i + j], a[i + j + 2], Ints8{2, 3, 10, 11, 6, 7, 14, 15});
      }
    for (int i = 0; i < 4; ++i) {
      m[i] = __builtin_shuffle(b[i], b[i + 4], Ints8{0, 1, 2, 3, 8, 9, 10, 11});
      m[i + 4] = __builtin_shuffle(b[i], b[i + 4], Ints8{4, 5, 6, 7, 12, 13, 14, 15});
    }
  }

  static std::array<double, kReductionSize> reduceRow(const TrackData* rows, unsigned n) {
    static_assert(sizeof(TrackData) == sizeof(Floats8), "a TrackData is 8 lanes: result, error, J[6]");
    // Counts in lanes 0..3 ([28..31]): the result codes in [low, high] of each lane.
    const Ints8 countLow = {kTrackInlier, kTrackTooFar, kTrackBadNormal, kTrackTooFar + 1, 1, 1, 1, 1};
    const Ints8 countHigh = {INT_MAX, kTrackTooFar, kTrackBadNormal, kTrackInlier - 1, 0, 0, 0, 0};
    double products[7][8] = {};
    Ints8 counts = {};
    auto add = [&](Floats8* sums, const TrackData& row) {
      Floats8 lanes;
      std::memcpy(&lanes, &row, sizeof lanes);
      lanes[0] = 0;
      const Ints8 result = Ints8{} + row.result;
      const Ints8 inlier = result >= int(kTrackInlier);
      sums[0] = inlier ? sums[0] + row.error * lanes : sums[0];
      for (int i = 0; i < 6; ++i) sums[1 + i] = inlier ? sums[1 + i] + row.J[i] * lanes : sums[1 + i];
      counts -= (result >= countLow) & (result <= countHigh);  // true is -1
    };
    for (unsigned x0 = 0; x0 < n; x0 += kChunk) {
      Floats8 chunk[7] = {};
      const TrackData* const end = rows + std::min(n, x0 + kChunk);
      for (const TrackData* row = rows + x0; row < end; ++row) add(chunk, *row);
      for (int i = 0; i < 7; ++i)
        for (int j = 0; j < 8; ++j) products[i][j] += double(chunk[i][j]);
    }
    std::array<double, kReductionSize> sums;
    int k = 0;
    for (int i = 0; i < 7; ++i)
      for (int j = i; j < 7; ++j) sums[k++] = products[i][1 + j];  // w_i w_j sits in lane 1 + j
    for (int i = 0; i < 4; ++i) sums[28 + i] = double(counts[i]);
    return sums;
  }
};

}  // namespace slamperf::kfusion
