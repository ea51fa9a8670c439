// The KinectFusion interface's argument checks (kfusion/kernels.cpp), on every backend: each kernel
// whose images' sizes must agree refuses a call where they do not, with the same message on every
// backend and before it writes anything; a call that just fits still runs. acquire, initVolume,
// integrate and renderVolume take no two images whose sizes must agree, so they have no such case.
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kfusion/kernels.h"
#include "registry.h"
#include "testing/checks_fixture.h"
#include "testing/kfusion_inputs.h"

namespace slamperf::kfusion {
namespace {

class KFusionChecksTest : public testkit::ChecksTest<Kernels> {
 protected:
  std::string kernelSet() const override { return "kfusion"; }
  ParamSet params() const override { return kfusiontest::defaultParams(); }
};

TEST_P(KFusionChecksTest, Mm2metersReadsOnlyInsideItsInput) {
  const DeviceImage<uint16_t> in = filled<uint16_t>({16, 16}, 0), odd = filled<uint16_t>({15, 15}, 0);
  DeviceImage<float> out = filled<float>({9, 9});
  expectRefused("kfusion mm2meters: output 9x9 at ratio 2 reads outside the input 16x16", out,
                [&] { kernels_->mm2meters(out, in, 2); });
  expectRefused("kfusion mm2meters: ratio 0 (must be at least 1)", out, [&] { kernels_->mm2meters(out, in, 0); });
  DeviceImage<float> half = filled<float>({8, 8});
  expectRuns("8x8 at ratio 2 of 15x15: the last pixel reads (14, 14)", [&] { kernels_->mm2meters(half, odd, 2); });
}

TEST_P(KFusionChecksTest, BilateralFilterTakesItsRadiusTapsAndAnInputOfItsSize) {
  const DeviceImage<float> in = filled<float>({16, 16}, 0), low = filled<float>({16, 8}, 0);
  DeviceImage<float> out = filled<float>({16, 16}), part = filled<float>({8, 16});
  expectRefused("kfusion bilateralFilter: output 16x16 and input 16x8 differ in size", out,
                [&] { kernels_->bilateralFilter(out, low, gaussianTaps(2, 4), 0.1f, 2); });
  expectRefused("kfusion bilateralFilter: output 8x16 and input 16x16 differ in size", part,
                [&] { kernels_->bilateralFilter(part, in, gaussianTaps(2, 4), 0.1f, 2); });
  expectRefused("kfusion bilateralFilter: 3 taps for radius 2 (need 5)", out,
                [&] { kernels_->bilateralFilter(out, in, gaussianTaps(1, 4), 0.1f, 2); });
  expectRefused("kfusion bilateralFilter: radius 9 (0 to 8)", out,
                [&] { kernels_->bilateralFilter(out, in, gaussianTaps(9, 4), 0.1f, 9); });
  expectRefused("kfusion bilateralFilter: radius -1 (0 to 8)", out,
                [&] { kernels_->bilateralFilter(out, in, {}, 0.1f, -1); });
  expectRuns("the largest radius", [&] { kernels_->bilateralFilter(out, in, gaussianTaps(8, 4), 0.1f, 8); });
}

TEST_P(KFusionChecksTest, HalfSampleOutputIsAtMostHalfItsInput) {
  const DeviceImage<float> in = filled<float>({16, 16}, 0), odd = filled<float>({15, 15}, 0);
  DeviceImage<float> out = filled<float>({9, 8});
  expectRefused("kfusion halfSample: output 9x8 is more than half the input 16x16", out,
                [&] { kernels_->halfSample(out, in, 0.3f, 1); });
  DeviceImage<float> half = filled<float>({8, 8});
  expectRuns("8x8 of 15x15: the last block starts at (14, 14)", [&] { kernels_->halfSample(half, odd, 0.3f, 1); });
}

TEST_P(KFusionChecksTest, Depth2vertexAndVertex2normalTakeAnInputOfTheOutputsSize) {
  const DeviceImage<float> depth = filled<float>({16, 16}, 0);
  DeviceImage<float3> tall = filled<float3>({16, 17}), part = filled<float3>({8, 16});
  expectRefused("kfusion depth2vertex: output 16x17 and depth image 16x16 differ in size", tall,
                [&] { kernels_->depth2vertex(tall, depth, identity4()); });
  expectRefused("kfusion depth2vertex: output 8x16 and depth image 16x16 differ in size", part,
                [&] { kernels_->depth2vertex(part, depth, identity4()); });
  const DeviceImage<float3> vertex = filled<float3>({16, 16}, 0);
  expectRefused("kfusion vertex2normal: output 8x16 and vertex image 16x16 differ in size", part,
                [&] { kernels_->vertex2normal(part, vertex); });
  DeviceImage<float3> out = filled<float3>({16, 16});
  expectRuns("depth2vertex", [&] { kernels_->depth2vertex(out, depth, identity4()); });
  expectRuns("vertex2normal", [&] { kernels_->vertex2normal(out, vertex); });
}

TEST_P(KFusionChecksTest, TrackTakesInputsOfTheOutputsSizeAndAWholeReference) {
  const DeviceImage<float3> vertex = filled<float3>({16, 16}, 0), normal = filled<float3>({16, 16}, 0);
  const DeviceImage<float3> lowNormal = filled<float3>({16, 8}, 0), small = filled<float3>({8, 8}, 0);
  DeviceImage<TrackData> out = filled<TrackData>({16, 16});
  const Mat4 identity = identity4();
  expectRefused("kfusion track: input vertices 8x8 and output 16x16 differ in size", out,
                [&] { kernels_->track(out, small, normal, vertex, normal, identity, identity, 0.1f, 0.8f); });
  expectRefused("kfusion track: input normals 16x8 and output 16x16 differ in size", out,
                [&] { kernels_->track(out, vertex, lowNormal, vertex, normal, identity, identity, 0.1f, 0.8f); });
  expectRefused("kfusion track: reference normals 8x8 and reference vertices 16x16 differ in size", out,
                [&] { kernels_->track(out, vertex, normal, vertex, small, identity, identity, 0.1f, 0.8f); });
  expectRuns("a reference of another size",
             [&] { kernels_->track(out, vertex, normal, small, small, identity, identity, 0.1f, 0.8f); });
}

TEST_P(KFusionChecksTest, ReduceTakesRowsInsideItsImage) {
  const DeviceImage<TrackData> rows = filled<TrackData>({8, 8}, 0);
  const DeviceImage<float> unchanged = filled<float>({1, 1});  // reduce writes no image
  expectRefused("kfusion reduce: 16x8 rows of the 8x8 image", unchanged, [&] { kernels_->reduce(rows, {16, 8}); });
  expectRefused("kfusion reduce: 8x9 rows of the 8x8 image", unchanged, [&] { kernels_->reduce(rows, {8, 9}); });
  expectRuns("the whole image", [&] { kernels_->reduce(rows, {8, 8}); });
  expectRuns("a part", [&] { kernels_->reduce(rows, {5, 3}); });
}

TEST_P(KFusionChecksTest, RaycastWritesVerticesAndNormalsOfOneSize) {
  DeviceVolume volume(kernels_->device(), {{8, 8, 8}, {1, 1, 1}});
  kernels_->initVolume(volume);
  DeviceImage<float3> vertex = filled<float3>({16, 16}), normal = filled<float3>({16, 8});
  const RaycastParams params{0.4f, 4.0f, 1.0f / 8, 0.075f, 0.1f};
  expectRefused("kfusion raycast: normal image 16x8 and vertex image 16x16 differ in size", vertex,
                [&] { kernels_->raycast(vertex, normal, volume, identity4(), params); });
  DeviceImage<float3> low = filled<float3>({16, 8});
  expectRuns("normals as large as the vertices",
             [&] { kernels_->raycast(low, normal, volume, identity4(), params); });
}

TEST_P(KFusionChecksTest, RenderDepthAndRenderTrackTakeAnInputOfTheOutputsSize) {
  const DeviceImage<float> depth = filled<float>({8, 16}, 0);
  DeviceImage<uchar4> out = filled<uchar4>({16, 16});
  expectRefused("kfusion renderDepth: output 16x16 and depth image 8x16 differ in size", out,
                [&] { kernels_->renderDepth(out, depth, 0.4f, 4.0f); });
  const DeviceImage<TrackData> rows = filled<TrackData>({16, 8}, 0);
  expectRefused("kfusion renderTrack: output 16x16 and track image 16x8 differ in size", out,
                [&] { kernels_->renderTrack(out, rows); });
  DeviceImage<uchar4> tall = filled<uchar4>({8, 16}), wide = filled<uchar4>({16, 8});
  expectRuns("renderDepth", [&] { kernels_->renderDepth(tall, depth, 0.4f, 4.0f); });
  expectRuns("renderTrack", [&] { kernels_->renderTrack(wide, rows); });
}

INSTANTIATE_TEST_SUITE_P(Backends, KFusionChecksTest, ::testing::ValuesIn(testkit::backendNames()),
                         testkit::backendName);

}  // namespace
}  // namespace slamperf::kfusion
