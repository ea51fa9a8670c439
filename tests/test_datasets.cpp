// RGB-D datasets (synthetic, TUM/ICL-NUIM, SLAMBench .raw) and the image I/O under them.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "common/error.h"
#include "dataset_test_files.h"
#include "datasets/dataset.h"
#include "image_io.h"
#include "testing/data.h"

namespace slamperf {
namespace {

std::vector<RgbdFrame> readAll(RgbdDataset& dataset) {
  std::vector<RgbdFrame> frames;
  RgbdFrame frame;
  while (dataset.next(frame)) frames.push_back(frame);
  return frames;
}

double rotationAngleDegrees(const Eigen::Matrix3d& r) {
  return Eigen::AngleAxisd(r).angle() * 180 / 3.14159265358979323846;
}

// ---- synthetic ---------------------------------------------------------------------------------

TEST(SyntheticDataset, SameSeedGivesSameFramesAndOtherSeedOtherNoise) {
  const std::string spec = "synthetic:room,width=160,height=120,frames=3";
  auto first = openRgbdDataset(spec), again = openRgbdDataset(spec);
  auto reseeded = openRgbdDataset(spec + ",seed=2");
  const std::vector<RgbdFrame> a = readAll(*first), b = readAll(*again), c = readAll(*reseeded);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  ASSERT_EQ(c.size(), 3u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].depthMm, b[i].depthMm) << "frame " << i;
    EXPECT_EQ(a[i].rgb, b[i].rgb) << "frame " << i;
    EXPECT_NE(a[i].depthMm, c[i].depthMm) << "frame " << i;
    EXPECT_EQ(a[i].rgb, c[i].rgb) << "colour has no noise";
    EXPECT_TRUE(a[i].groundTruth.isApprox(c[i].groundTruth));
  }
  EXPECT_NE(a[0].depthMm, a[1].depthMm) << "each frame draws its own noise";
}

// Independent of the renderer: the scene's numbers as dataset.h states them.
TEST(SyntheticDataset, NoNoiseDepthIsAnalyticDepth) {
  auto dataset = openRgbdDataset("synthetic:room,noise=none,frames=1");
  ASSERT_EQ(dataset->depthSize().x, 640u);
  ASSERT_EQ(dataset->depthSize().y, 480u);
  const Intrinsics k = *dataset->intrinsics();
  EXPECT_FLOAT_EQ(k.fx, 525);
  EXPECT_FLOAT_EQ(k.fy, 525);
  EXPECT_FLOAT_EQ(k.cx, 319.5f);
  EXPECT_FLOAT_EQ(k.cy, 239.5f);
  RgbdFrame frame;
  ASSERT_TRUE(dataset->next(frame));
  auto depthAt = [&](unsigned u, unsigned v) { return frame.depthMm[size_t(v) * 640 + u]; };

  // Centre pixel (320, 240): ray (0.5/525, 0.5/525, 1) meets the sphere of radius 0.2 centred at
  // (0.05, 0.10, 1.30): smallest t of |t d - c|^2 = r^2.
  const Eigen::Vector3d d(0.5 / 525, 0.5 / 525, 1), c(0.05, 0.10, 1.30);
  const double a = d.squaredNorm(), b = -2 * d.dot(c), cc = c.squaredNorm() - 0.04;
  const double t = (-b - std::sqrt(b * b - 4 * a * cc)) / (2 * a);
  EXPECT_EQ(depthAt(320, 240), std::lround(t * 1000));
  // (320, 60) looks over the sphere at the back wall, z = 1.95.
  EXPECT_EQ(depthAt(320, 60), 1950);
  // (40, 240) meets the left wall x = -0.95: z = -0.95 / ((40 - 319.5) / 525).
  EXPECT_EQ(depthAt(40, 240), std::lround(-0.95 / ((40 - 319.5) / 525) * 1000));
  EXPECT_EQ(std::count(frame.depthMm.begin(), frame.depthMm.end(), 0), 0) << "a closed room: every ray hits";
  ASSERT_EQ(frame.rgb.size(), 640u * 480 * 3);
  EXPECT_EQ(frame.rgbSize.x, 640u);
}

TEST(SyntheticDataset, GroundTruthStartsAtIdentityAndMovesSmoothly) {
  auto dataset = openRgbdDataset("synthetic:room,frames=300,width=16,height=16");
  const Trajectory& truth = dataset->groundTruth();
  ASSERT_EQ(truth.size(), 300u);
  EXPECT_TRUE(truth[0].pose.isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  double maxTranslation = 0, maxRotation = 0;
  for (size_t i = 1; i < truth.size(); ++i) {
    EXPECT_NEAR(truth[i].time, i / 30.0, 1e-9);
    const Eigen::Isometry3d step = truth[i - 1].pose.inverse() * truth[i].pose;
    EXPECT_LT(step.translation().norm(), 0.01) << "frame " << i;
    EXPECT_LT(rotationAngleDegrees(step.rotation()), 0.5) << "frame " << i;
    maxTranslation = std::max(maxTranslation, truth[i].pose.translation().norm());
    maxRotation = std::max(maxRotation, rotationAngleDegrees(truth[i].pose.rotation()));
  }
  EXPECT_GT(maxTranslation, 0.05);
  EXPECT_LT(maxTranslation, 0.25);
  EXPECT_GT(maxRotation, 3);
  EXPECT_LT(maxRotation, 15);
  RgbdFrame frame;
  for (size_t i = 0; i < 3; ++i) {
    ASSERT_TRUE(dataset->next(frame));
    EXPECT_EQ(frame.index, i);
    EXPECT_TRUE(frame.hasGroundTruth);
    EXPECT_TRUE(frame.groundTruth.isApprox(truth[i].pose));
    EXPECT_DOUBLE_EQ(frame.timestamp, truth[i].time);
  }
}

TEST(SyntheticDataset, VisibleGeometryLiesInsideTheStatedBox) {
  for (const std::string scene : {"room", "office"}) {
    auto dataset = openRgbdDataset("synthetic:" + scene + ",noise=none,width=64,height=48,frames=300");
    const Intrinsics k = *dataset->intrinsics();
    const double tolerance = 0.003;  // mm rounding and float intrinsics
    RgbdFrame frame;
    while (dataset->next(frame)) {
      Eigen::AlignedBox3d bounds;
      for (unsigned v = 0; v < frame.depthSize.y; ++v) {
        for (unsigned u = 0; u < frame.depthSize.x; ++u) {
          const double z = frame.depthMm[size_t(v) * frame.depthSize.x + u] / 1000.0;
          ASSERT_GT(z, 0);
          bounds.extend(frame.groundTruth * Eigen::Vector3d((u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z));
        }
      }
      ASSERT_GE(bounds.min().x(), -0.95 - tolerance) << scene << " frame " << frame.index;
      ASSERT_GE(bounds.min().y(), -0.95 - tolerance) << scene << " frame " << frame.index;
      ASSERT_GE(bounds.min().z(), 0.3) << scene << " frame " << frame.index;
      ASSERT_LE(bounds.max().x(), 0.95 + tolerance) << scene << " frame " << frame.index;
      ASSERT_LE(bounds.max().y(), 0.95 + tolerance) << scene << " frame " << frame.index;
      ASSERT_LE(bounds.max().z(), 1.95 + tolerance) << scene << " frame " << frame.index;
    }
    EXPECT_EQ(frame.index, 299u);
  }
}

// Pixels of frame 0 whose clean depth is the back wall (1950 mm) throughout a window of the
// given radius, so lateral jitter cannot move them onto another surface.
std::vector<size_t> backWallPixels(const RgbdFrame& clean, int radius) {
  const int w = int(clean.depthSize.x), h = int(clean.depthSize.y);
  std::vector<size_t> pixels;
  for (int v = radius; v < h - radius; ++v) {
    for (int u = radius; u < w - radius; ++u) {
      bool wall = true;
      for (int dv = -radius; dv <= radius && wall; ++dv) {
        for (int du = -radius; du <= radius && wall; ++du) {
          wall = clean.depthMm[size_t(v + dv) * w + u + du] == 1950;
        }
      }
      if (wall) pixels.push_back(size_t(v) * w + u);
    }
  }
  return pixels;
}

void measureNoise(const RgbdFrame& clean, const RgbdFrame& noisy, const std::vector<size_t>& pixels,
                  double& mean, double& std) {
  double sum = 0, sumSquares = 0;
  size_t n = 0;
  for (size_t i : pixels) {
    if (noisy.depthMm[i] == 0) continue;
    const double error = double(noisy.depthMm[i]) - clean.depthMm[i];
    sum += error;
    sumSquares += error * error;
    ++n;
  }
  ASSERT_GT(n, 1000u);
  mean = sum / n;
  std = std::sqrt(sumSquares / n - mean * mean);
}

TEST(SyntheticDataset, KinectNoiseHasTheStatedAxialSigma) {
  RgbdFrame clean, noisy;
  ASSERT_TRUE(openRgbdDataset("synthetic:room,noise=none,frames=1,width=320,height=240")->next(clean));
  ASSERT_TRUE(openRgbdDataset("synthetic:room,noise=kinect,frames=1,width=320,height=240")->next(noisy));
  const std::vector<size_t> wall = backWallPixels(clean, 3);
  double mean = 0, std = 0;
  measureNoise(clean, noisy, wall, mean, std);
  const double expected = (0.0012 + 0.0019 * (1.95 - 0.4) * (1.95 - 0.4)) * 1000;  // Nguyen et al., mm
  EXPECT_NEAR(kinectDepthSigma(1.95) * 1000, expected, 1e-9);
  EXPECT_NEAR(std, expected, 0.2 * expected);
  EXPECT_LT(std::abs(mean), 0.5);
  // Missing readings at grazing silhouettes, but few.
  const auto missing = std::count(noisy.depthMm.begin(), noisy.depthMm.end(), 0);
  EXPECT_GT(missing, 0);
  EXPECT_LT(missing, long(noisy.depthMm.size() / 20));
}

TEST(SyntheticDataset, TofNoiseIsSmallerAndHasFlyingPixelsAtEdges) {
  RgbdFrame clean, noisy;
  ASSERT_TRUE(openRgbdDataset("synthetic:room,noise=none,frames=1,width=320,height=240")->next(clean));
  ASSERT_TRUE(openRgbdDataset("synthetic:room,noise=tof,frames=1,width=320,height=240")->next(noisy));
  double mean = 0, std = 0;
  measureNoise(clean, noisy, backWallPixels(clean, 1), mean, std);
  EXPECT_NEAR(std, tofDepthSigma(1.95) * 1000, 0.2 * tofDepthSigma(1.95) * 1000);
  EXPECT_LT(tofDepthSigma(1.95), kinectDepthSigma(1.95));

  // Pixels next to a jump of more than 5 cm: a quarter dropped as flying pixels (more counting
  // grazing silhouettes), most of the rest in mid-air.
  const int w = int(clean.depthSize.x), h = int(clean.depthSize.y);
  size_t edge = 0, dropped = 0, flying = 0;
  for (int v = 1; v < h - 1; ++v) {
    for (int u = 1; u < w - 1; ++u) {
      const size_t i = size_t(v) * w + u;
      const int z = clean.depthMm[i];
      int lo = z, hi = z;
      for (size_t n : {i - 1, i + 1, i - w, i + w}) {
        lo = std::min<int>(lo, clean.depthMm[n]), hi = std::max<int>(hi, clean.depthMm[n]);
      }
      if (hi - z <= 50 && z - lo <= 50) continue;
      ++edge;
      if (noisy.depthMm[i] == 0) {
        ++dropped;
      } else if (std::abs(int(noisy.depthMm[i]) - z) > 20 && noisy.depthMm[i] > lo - 10 &&
                 noisy.depthMm[i] < hi + 10) {
        ++flying;
      }
    }
  }
  ASSERT_GT(edge, 200u);
  EXPECT_GT(double(dropped) / edge, 0.2);
  EXPECT_LT(double(dropped) / edge, 0.45);
  EXPECT_GT(double(flying) / edge, 0.4);
}

TEST(SyntheticDataset, SizeOptionsScaleTheIntrinsics) {
  auto dataset = openRgbdDataset("synthetic:office,width=320,height=240,frames=2");
  const Intrinsics k = *dataset->intrinsics();
  EXPECT_FLOAT_EQ(k.fx, 262.5f);
  EXPECT_FLOAT_EQ(k.fy, 262.5f);
  EXPECT_FLOAT_EQ(k.cx, 159.5f);
  EXPECT_FLOAT_EQ(k.cy, 119.5f);
  EXPECT_EQ(*dataset->frameCount(), 2u);
  EXPECT_NE(dataset->description().find("office"), std::string::npos);
  RgbdFrame frame;
  ASSERT_TRUE(dataset->next(frame));
  EXPECT_EQ(frame.depthMm.size(), 320u * 240);
  ASSERT_TRUE(dataset->next(frame));
  EXPECT_FALSE(dataset->next(frame));
}

TEST(SyntheticDataset, BadSpecsNameTheValidChoices) {
  expectErrorContaining([] { openRgbdDataset("synthetic:castle"); }, {"castle", "room", "office"});
  expectErrorContaining([] { openRgbdDataset("synthetic:room,colour=blue"); },
                        {"colour", "frames", "noise", "seed"});
  expectErrorContaining([] { openRgbdDataset("synthetic:room,noise=loud"); },
                        {"loud", "none", "kinect", "tof"});
  expectErrorContaining([] { openRgbdDataset("synthetic:room,frames=0"); }, {"frames", "0"});
  expectErrorContaining([] { openRgbdDataset("synthetic:room,width=12x"); }, {"width", "12x"});
  expectErrorContaining([] { openRgbdDataset("synthetic:room,frames"); }, {"key=value"});
  expectErrorContaining([] { openRgbdDataset("kitti:/data"); }, {"kitti", "synthetic:", "tum:", "raw:"});
  expectErrorContaining([] { openRgbdDataset("tum:"); }, {"tum:", "names no directory", "raw:"});
}

// The noise variates dataset.h documents, computed here with <random>'s engine and libm: frame
// `frame`'s std::mt19937 seeded with seed_seq{seed, frame}, uniforms (raw + 0.5) / 2^32, normals
// by Box-Muller (cosine variate first, then the sine one).
class DocumentedNoise {
 public:
  DocumentedNoise(uint32_t seed, uint32_t frame) {
    std::seed_seq sequence{seed, frame};
    engine_.seed(sequence);
  }
  double uniform() { return (double(engine_()) + 0.5) / 4294967296.0; }
  double normal() {
    if (hasSpare_) {
      hasSpare_ = false;
      return spare_;
    }
    const double radius = std::sqrt(-2 * std::log(uniform())), angle = 2 * 3.14159265358979323846 * uniform();
    spare_ = radius * std::sin(angle);
    hasSpare_ = true;
    return radius * std::cos(angle);
  }

 private:
  std::mt19937 engine_;
  double spare_ = 0;
  bool hasSpare_ = false;
};

// Depth (mm) that `expected` gives back-wall pixel i; counts pixels that differ (at most 1 mm,
// rarely: the renderer's variates may differ from libm's in the last bits).
void expectDepths(const RgbdFrame& noisy, const std::vector<std::pair<size_t, double>>& expected) {
  size_t differing = 0;
  for (const auto& [i, metres] : expected) {
    const long mm = std::lround(metres * 1000);
    ASSERT_LE(std::abs(noisy.depthMm[i] - mm), 1) << "pixel " << i;
    differing += noisy.depthMm[i] != mm;
  }
  EXPECT_GT(expected.size(), 10000u);
  EXPECT_LE(differing, expected.size() / 10000) << "pixels off by 1 mm";
}

// Frame 0's camera is the identity, so the back wall is at exactly z = 1.95 there: each pixel's
// depth follows from its own variates alone, drawn in pixel order.
TEST(SyntheticDataset, KinectNoiseIsTheDocumentedStream) {
  RgbdFrame clean, noisy;
  const std::string size = ",frames=1,width=321,height=241";
  ASSERT_TRUE(openRgbdDataset("synthetic:room,noise=none" + size)->next(clean));
  ASSERT_TRUE(openRgbdDataset("synthetic:room,noise=kinect,seed=7" + size)->next(noisy));
  DocumentedNoise noise(7, 0);
  std::vector<double> du, dv, axial;
  for (size_t i = 0; i < clean.depthMm.size(); ++i) {
    du.push_back(noise.normal() * 0.8), dv.push_back(noise.normal() * 0.8), axial.push_back(noise.normal());
  }
  std::vector<std::pair<size_t, double>> expected;
  for (size_t i : backWallPixels(clean, 3)) {
    if (std::abs(du[i]) >= 3 || std::abs(dv[i]) >= 3) continue;  // jittered off the wall, maybe
    expected.emplace_back(i, 1.95 + axial[i] * kinectDepthSigma(1.95));
  }
  expectDepths(noisy, expected);
}

TEST(SyntheticDataset, TofNoiseIsTheDocumentedStream) {
  RgbdFrame clean, noisy;
  const std::string size = ",frames=1,width=321,height=241";  // odd: normal pairs split between rows
  ASSERT_TRUE(openRgbdDataset("synthetic:room,noise=none" + size)->next(clean));
  ASSERT_TRUE(openRgbdDataset("synthetic:room,noise=tof,seed=7" + size)->next(noisy));
  DocumentedNoise noise(7, 0);
  std::vector<double> axial;
  for (size_t i = 0; i < clean.depthMm.size(); ++i) {
    noise.uniform(), noise.uniform();  // drop, mix: no depth jump on the back wall
    axial.push_back(noise.normal());
  }
  std::vector<std::pair<size_t, double>> expected;
  for (size_t i : backWallPixels(clean, 1)) expected.emplace_back(i, 1.95 + axial[i] * tofDepthSigma(1.95));
  expectDepths(noisy, expected);
}

// Sizes that are no multiple of the renderer's tiles, with an odd number of pixels (a normal pair
// split between rows, and at the end): every pixel rendered, the same each time.
TEST(SyntheticDataset, OddSizesAreRenderedWhole) {
  for (const std::string noise : {"none", "kinect", "tof"}) {
    const std::string spec = "synthetic:office,frames=2,width=203,height=157,noise=" + noise;
    auto dataset = openRgbdDataset(spec), again = openRgbdDataset(spec);
    const std::vector<RgbdFrame> a = readAll(*dataset), b = readAll(*again);
    ASSERT_EQ(a.size(), 2u);
    ASSERT_EQ(b.size(), 2u);
    for (size_t i = 0; i < 2; ++i) {
      ASSERT_EQ(a[i].depthMm.size(), 203u * 157);
      EXPECT_EQ(a[i].depthMm, b[i].depthMm) << noise << " frame " << i;
      EXPECT_EQ(a[i].rgb, b[i].rgb) << noise << " frame " << i;
      const auto missing = std::count(a[i].depthMm.begin(), a[i].depthMm.end(), 0);
      if (noise == "none") {
        EXPECT_EQ(missing, 0) << "frame " << i;
      } else {
        EXPECT_LT(missing, long(a[i].depthMm.size() / 10)) << noise << " frame " << i;
      }
      // Colour everywhere: no pixel left black.
      for (size_t p = 0; p < a[i].depthMm.size(); ++p) {
        ASSERT_GT(a[i].rgb[3 * p] + a[i].rgb[3 * p + 1] + a[i].rgb[3 * p + 2], 0) << noise << " pixel " << p;
      }
    }
  }
}

// ---- image I/O ---------------------------------------------------------------------------------

TEST(ImageIo, PngRoundTripsAndConvertsToRgb) {
  TempDir dir("images");
  const uint2 size{5, 3};
  std::vector<uint8_t> rgb(5 * 3 * 3), grey(5 * 3), rgba(5 * 3 * 4);
  std::vector<uint16_t> depth(5 * 3);
  for (size_t i = 0; i < 15; ++i) {
    for (int c = 0; c < 3; ++c) rgb[3 * i + c] = uint8_t(10 * i + c);
    grey[i] = uint8_t(7 * i);
    for (int c = 0; c < 4; ++c) rgba[4 * i + c] = uint8_t(20 + 9 * i + c);
    depth[i] = uint16_t(1000 * i + 3);  // high and low bytes both matter
  }
  writePng(dir / "rgb.png", rgb.data(), size, 3);
  writePng(dir / "grey.png", grey.data(), size, 1);
  writePng(dir / "rgba.png", rgba.data(), size, 4);
  writeDepthPng(dir / "depth.png", depth.data(), size);

  const Image8 readRgb = readColourImage(dir / "rgb.png");
  EXPECT_EQ(readRgb.size.x, 5u);
  EXPECT_EQ(readRgb.size.y, 3u);
  EXPECT_EQ(readRgb.channels, 3);
  EXPECT_EQ(readRgb.data, rgb);
  const Image8 readGrey = readColourImage(dir / "grey.png");
  ASSERT_EQ(readGrey.data.size(), 45u);
  for (size_t i = 0; i < 15; ++i) {
    for (int c = 0; c < 3; ++c) EXPECT_EQ(readGrey.data[3 * i + c], grey[i]);
  }
  const Image8 readRgba = readColourImage(dir / "rgba.png");
  ASSERT_EQ(readRgba.data.size(), 45u);
  for (size_t i = 0; i < 15; ++i) {
    for (int c = 0; c < 3; ++c) EXPECT_EQ(readRgba.data[3 * i + c], rgba[4 * i + c]);
  }
  const Image16 readDepth = readDepthPng(dir / "depth.png");
  EXPECT_EQ(readDepth.size.x, 5u);
  EXPECT_EQ(readDepth.data, depth);

  // Atomic writes leave only the finished files behind.
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    EXPECT_EQ(entry.path().extension(), ".png") << entry.path();
    ++files;
  }
  EXPECT_EQ(files, 4u);
}

TEST(ImageIo, DepthReaderRejectsWhatIsNotSixteenBitGrey) {
  TempDir dir("images");
  std::vector<uint8_t> rgb(4 * 4 * 3, 100);
  writePng(dir / "colour.png", rgb.data(), {4, 4}, 3);
  expectErrorContaining([&] { readDepthPng(dir / "colour.png"); },
                        {"colour.png", "16-bit", "found 8-bit, 3 channels"});
  expectErrorContaining([&] { readDepthPng(dir / "absent.png"); }, {"absent.png", "does not exist"});
  writeText(dir / "garbage.png", "this is not an image");
  expectErrorContaining([&] { readColourImage(dir / "garbage.png"); }, {"garbage.png"});
  expectErrorContaining([&] { writePng(dir / "two.png", rgb.data(), {4, 4}, 2); }, {"two.png", "channels"});
#ifndef SLAMPERF_HAVE_OPENCV
  writeText(dir / "photo.jpg", "\xff\xd8\xff\xe0 not really a jpeg");
  expectErrorContaining([&] { readColourImage(dir / "photo.jpg"); }, {"photo.jpg", "PNG", "OpenCV"});
#endif
}

// ---- TUM RGB-D layout --------------------------------------------------------------------------

TEST(TumDataset, AssociatesDepthWithNearestRgbAndGroundTruth) {
  TempDir dir("tiny_tum");
  writeTinyTum(dir);
  auto dataset = openRgbdDataset("tum:" + dir.path().string());
  EXPECT_EQ(*dataset->frameCount(), 4u);
  EXPECT_EQ(dataset->depthSize().x, kTinySize.x);
  EXPECT_EQ(dataset->depthSize().y, kTinySize.y);
  const Intrinsics k = *dataset->intrinsics();
  EXPECT_FLOAT_EQ(k.fx, 525);
  EXPECT_FLOAT_EQ(k.cx, 319.5f);
  EXPECT_EQ(dataset->groundTruth().size(), 21u);
  EXPECT_NE(dataset->description().find("4 frames"), std::string::npos) << dataset->description();
  EXPECT_NE(dataset->description().find("1 depth frames without rgb skipped"), std::string::npos)
      << dataset->description();

  const std::vector<RgbdFrame> frames = readAll(*dataset);
  ASSERT_EQ(frames.size(), 4u);
  const int depthIndex[] = {0, 1, 3, 4};
  for (size_t f = 0; f < frames.size(); ++f) {
    const RgbdFrame& frame = frames[f];
    const int i = depthIndex[f];
    EXPECT_EQ(frame.index, f);
    EXPECT_NEAR(frame.timestamp, 100 + i / 30.0, 1e-6);
    ASSERT_EQ(frame.depthMm.size(), size_t(kTinySize.x) * kTinySize.y);
    EXPECT_EQ(frame.depthMm[0], 0);
    EXPECT_EQ(frame.depthMm[1], 1001);
    EXPECT_EQ(frame.depthMm[2], 13107);
    EXPECT_EQ(frame.depthMm[3], 1000 + 100 * i);
    ASSERT_EQ(frame.rgb.size(), size_t(kTinySize.x) * kTinySize.y * 3);
    EXPECT_EQ(frame.rgb[0], i) << "rgb image " << i << " is the nearest to depth " << i;
    EXPECT_EQ(frame.rgb[2], 3 * i);
    EXPECT_EQ(frame.hasGroundTruth, i != 4) << "depth " << i;
    if (frame.hasGroundTruth) {
      const double nearest = std::round((frame.timestamp - 100) * 100) / 100;
      EXPECT_NEAR(frame.groundTruth.translation().x(), nearest, 1e-9) << "depth " << i;
    }
  }
}

TEST(TumDataset, IntrinsicsFollowTheSequenceName) {
  const std::pair<const char*, float> cases[] = {{"rgbd_dataset_freiburg1_xyz", 517.3f},
                                                 {"fr2_desk", 520.9f},
                                                 {"rgbd_dataset_freiburg3_office", 535.4f}};
  for (const auto& [name, fx] : cases) {
    TempDir dir(name);
    writeTinyTum(dir);
    EXPECT_FLOAT_EQ(openRgbdDataset("tum:" + dir.path().string())->intrinsics()->fx, fx) << name;
    EXPECT_FLOAT_EQ(openRgbdDataset("tum:" + dir.path().string() + "/")->intrinsics()->fx, fx) << name << "/";
  }
}

// ICL-NUIM's TUM-compatible release: associations.txt and a frame-numbered *.gt.freiburg.
TEST(TumDataset, ReadsIclNuimAssociationsAndFrameNumberedGroundTruth) {
  for (bool depthFirst : {true, false}) {
    TempDir dir("living_room_tiny");
    fs::create_directories(dir.path() / "rgb");
    fs::create_directories(dir.path() / "depth");
    std::string associations, truth;
    for (int i = 0; i < 4; ++i) {
      const std::string d = "depth/" + std::to_string(i) + ".png", c = "rgb/" + std::to_string(i) + ".png";
      writeTinyDepth(dir / d, i);
      writeTinyRgb(dir / c, i);
      associations +=
          depthFirst ? fmt::format("{} {} {} {}\n", i, d, i, c) : fmt::format("{} {} {} {}\n", i, c, i, d);
      if (i > 0) {
        truth += fmt::format("{} {:.1f} 0 -2.25 0 0 0 1\n", i, 0.1 * i);  // ICL has no pose for frame 0
      }
    }
    writeText(dir / "associations.txt", associations);
    writeText(dir / "livingRoomTiny.gt.freiburg", truth);
    auto dataset = openRgbdDataset("tum:" + dir.path().string());
    const Intrinsics k = *dataset->intrinsics();
    EXPECT_FLOAT_EQ(k.fx, 481.2f);
    EXPECT_FLOAT_EQ(k.fy, 480.0f) << "positive in the y-down convention";
    EXPECT_FLOAT_EQ(k.cx, 319.5f);
    ASSERT_EQ(dataset->groundTruth().size(), 3u);
    EXPECT_DOUBLE_EQ(dataset->groundTruth()[0].time, 1);
    const std::vector<RgbdFrame> frames = readAll(*dataset);
    ASSERT_EQ(frames.size(), 4u);
    EXPECT_FALSE(frames[0].hasGroundTruth);
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(frames[i].depthMm[3], 1000 + 100 * i) << "depth first: " << depthFirst;
      EXPECT_EQ(frames[i].rgb[0], i) << "depth first: " << depthFirst;
      if (i > 0) {
        ASSERT_TRUE(frames[i].hasGroundTruth);
        EXPECT_NEAR(frames[i].groundTruth.translation().x(), 0.1 * i, 1e-12);
        EXPECT_NEAR(frames[i].groundTruth.translation().z(), -2.25, 1e-12);
      }
    }
  }
}

// A copy without rgb.txt (e.g. only what a depth pipeline needs) reads every depth frame, uncoloured.
TEST(TumDataset, WithoutRgbListEveryDepthFrameIsReadWithoutColour) {
  TempDir dir("depth_only_tum");
  writeTinyTum(dir);
  fs::remove(dir / "rgb.txt");
  auto dataset = openRgbdDataset("tum:" + dir.path().string());
  EXPECT_EQ(*dataset->frameCount(), 5u);
  const std::vector<RgbdFrame> frames = readAll(*dataset);
  ASSERT_EQ(frames.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(frames[i].depthMm[3], 1000 + 100 * i);
    EXPECT_TRUE(frames[i].rgb.empty());
    EXPECT_EQ(frames[i].rgbSize.x, 0u);
  }
}

TEST(TumDataset, MissingDirectoryOrListIsAnError) {
  expectErrorContaining([] { openRgbdDataset("tum:/nonexistent/slamperf_sequence"); },
                        {"/nonexistent/slamperf_sequence", "does not exist"});
  TempDir dir("no_depth_list");
  writeText(dir / "rgb.txt", "1.0 rgb/1.png\n");
  expectErrorContaining([&] { openRgbdDataset("tum:" + dir.path().string()); },
                        {"depth.txt", "does not exist"});
}

TEST(TumDataset, MalformedLineNamesFileAndLine) {
  TempDir dir("malformed");
  writeTinyTum(dir);
  writeText(dir / "rgb.txt", std::string(kListHeader) + "100.010000 rgb/0.png\nhundred rgb/1.png\n");
  expectErrorContaining([&] { openRgbdDataset("tum:" + dir.path().string()); },
                        {"rgb.txt:5", "timestamp filename", "hundred"});
  writeText(dir / "associations.txt", "0 depth/0.png 0\n");
  expectErrorContaining([&] { openRgbdDataset("tum:" + dir.path().string()); }, {"associations.txt:1"});
}

TEST(TumDataset, ListedImageThatDoesNotExistNamesListAndLine) {
  TempDir dir("missing_image");
  writeTinyTum(dir);
  fs::remove(dir / "depth/1.png");
  auto dataset = openRgbdDataset("tum:" + dir.path().string());
  RgbdFrame frame;
  ASSERT_TRUE(dataset->next(frame));
  expectErrorContaining([&] { dataset->next(frame); }, {"depth.txt:5", "depth/1.png", "does not exist"});
}

TEST(TumDataset, EightBitDepthNamesTheFile) {
  TempDir dir("eight_bit");
  writeTinyTum(dir);
  std::vector<uint8_t> grey(size_t(kTinySize.x) * kTinySize.y, 42);
  writePng(dir / "depth/1.png", grey.data(), kTinySize, 1);
  auto dataset = openRgbdDataset("tum:" + dir.path().string());
  RgbdFrame frame;
  ASSERT_TRUE(dataset->next(frame));
  expectErrorContaining([&] { dataset->next(frame); },
                        {"depth.txt:5", "depth/1.png", "16-bit", "found 8-bit"});
  // The first frame is read when the dataset opens.
  writePng(dir / "depth/0.png", grey.data(), kTinySize, 1);
  expectErrorContaining([&] { openRgbdDataset("tum:" + dir.path().string()); },
                        {"depth.txt:4", "depth/0.png"});
}

TEST(TumDataset, DepthOfAnotherSizeNamesTheFile) {
  TempDir dir("wrong_size");
  writeTinyTum(dir);
  writeTinyDepth(dir / "depth/1.png", 1, {10, 6});
  auto dataset = openRgbdDataset("tum:" + dir.path().string());
  RgbdFrame frame;
  ASSERT_TRUE(dataset->next(frame));
  expectErrorContaining([&] { dataset->next(frame); }, {"depth.txt:5", "depth/1.png", "10x6", "8x6"});
}

// ---- TUM options: undistort, time; camera.txt's distortion -------------------------------------

TEST(DatasetOptions, TheTrailingKeyValuePartsAreTheOptions) {
  std::string head;
  std::vector<DatasetOption> options = splitTrailingOptions("room,frames=3,noise=none", head);
  EXPECT_EQ(head, "room");
  ASSERT_EQ(options.size(), 2u);
  EXPECT_EQ(options[0].key, "frames");
  EXPECT_EQ(options[0].value, "3");
  EXPECT_EQ(options[1].key, "noise");
  EXPECT_EQ(options[1].value, "none");
  options = splitTrailingOptions("/data/a,b/seq,time=colour", head);  // a folder name may hold commas
  EXPECT_EQ(head, "/data/a,b/seq");
  ASSERT_EQ(options.size(), 1u);
  EXPECT_EQ(options[0].key, "time");
  EXPECT_TRUE(splitTrailingOptions("/data/a,b", head).empty());
  EXPECT_EQ(head, "/data/a,b");
  EXPECT_TRUE(splitTrailingOptions("", head).empty());
  EXPECT_EQ(head, "");
}

TEST(DatasetOptions, DefaultsFillWhatTheSpecLeavesWhereItsSchemeTakesThem) {
  const std::vector<DatasetOption> defaults = {{"undistort", "yes"}, {"time", "colour"}};
  EXPECT_EQ(withDefaultOptions("tum:/d", defaults), "tum:/d,undistort=yes,time=colour");
  EXPECT_EQ(withDefaultOptions("tum:/d,time=depth", defaults), "tum:/d,time=depth,undistort=yes");
  EXPECT_EQ(withDefaultOptions("tum:/d,undistort=no,time=depth", defaults), "tum:/d,undistort=no,time=depth");
  EXPECT_EQ(withDefaultOptions("tum:/a,b", defaults), "tum:/a,b,undistort=yes,time=colour");
  // Kinds that do not take them: left as they are, so the defaults never break them.
  EXPECT_EQ(withDefaultOptions("synthetic:room,frames=3", defaults), "synthetic:room,frames=3");
  EXPECT_EQ(withDefaultOptions("raw:/d/seq.raw", defaults), "raw:/d/seq.raw");
  EXPECT_EQ(withDefaultOptions("kitti:/d", defaults), "kitti:/d");
  EXPECT_EQ(withDefaultOptions("tum:/d", {}), "tum:/d");
  // A default synthetic: takes, on the bare scheme.
  const std::string noisy = withDefaultOptions("synthetic", {{"noise", "tof"}, {"undistort", "yes"}});
  EXPECT_EQ(noisy, "synthetic:,noise=tof");
  EXPECT_NE(openRgbdDataset(noisy + ",frames=1")->description().find("room (1 frames, 640x480, noise tof"),
            std::string::npos);
  EXPECT_EQ(datasetOptionKeys("tum"), (std::vector<std::string>{"undistort", "time"}));
  EXPECT_TRUE(datasetOptionKeys("raw").empty());
  // Every key a scheme says it takes opens.
  TempDir dir("keys_fr3");
  writeTinyTum(dir);
  const std::string tum = "tum:" + dir.path().string();
  EXPECT_NO_THROW(openRgbdDataset(tum + ",undistort=yes,time=colour"));
  EXPECT_NO_THROW(openRgbdDataset("synthetic:room,frames=1,noise=none,seed=2,width=16,height=16"));
  EXPECT_EQ(syntheticOptionKeys(), (std::vector<std::string>{"frames", "noise", "seed", "width", "height"}));
}

TEST(TumDataset, BadOptionsNameTheValidChoices) {
  TempDir dir("options_fr1");
  writeTinyTum(dir);
  const std::string tum = "tum:" + dir.path().string();
  expectErrorContaining([&] { openRgbdDataset(tum + ",undistort=maybe"); },
                        {tum + ",undistort=maybe: unknown undistort 'maybe'; valid: yes, no"});
  expectErrorContaining([&] { openRgbdDataset(tum + ",time=rgb"); },
                        {tum + ",time=rgb: unknown time 'rgb'; valid: depth, colour"});
  expectErrorContaining([&] { openRgbdDataset(tum + ",colour=yes,time=depth"); },
                        {"unknown option 'colour'; valid keys: undistort (yes|no), time (depth|colour)"});
  // An option without a value reads as part of the folder's name; the message says how options go.
  expectErrorContaining([&] { openRgbdDataset(tum + ",undistort"); },
                        {tum + ",undistort: directory does not exist", "key=value", "undistort (yes|no)"});
  expectErrorContaining([] { openRgbdDataset("tum:,time=colour"); }, {"tum:,time=colour", "names no directory"});
  // A user's own option that the kind does not take stays an error.
  expectErrorContaining([] { openRgbdDataset("synthetic:room,undistort=yes"); }, {"unknown option 'undistort'"});
}

TEST(TumDataset, FolderNameWithCommasOpensWithAndWithoutOptions) {
  TempDir dir("a,b_fr3");
  writeTinyTum(dir);
  const std::string tum = "tum:" + dir.path().string();
  EXPECT_EQ(*openRgbdDataset(tum)->frameCount(), 4u);
  EXPECT_EQ(*openRgbdDataset(tum + ",time=colour")->frameCount(), 4u);
  EXPECT_EQ(*openRgbdDataset(withDefaultOptions(tum, {{"undistort", "yes"}}))->frameCount(), 4u);
}

// writeTinyTum's rgb images are 10 ms after their depth images.
TEST(TumDataset, ColourTimeStampsFramesAndLooksUpGroundTruthThere) {
  TempDir dir("colour_time");
  writeTinyTum(dir);
  auto dataset = openRgbdDataset("tum:" + dir.path().string() + ",time=colour");
  EXPECT_NE(dataset->description().find("colour times"), std::string::npos) << dataset->description();
  const std::vector<RgbdFrame> frames = readAll(*dataset);
  ASSERT_EQ(frames.size(), 4u);
  const int depthIndex[] = {0, 1, 3, 4};
  for (size_t f = 0; f < frames.size(); ++f) {
    const int i = depthIndex[f];
    EXPECT_NEAR(frames[f].timestamp, 100 + i / 30.0 + 0.01, 1e-6) << "rgb.txt's time of rgb " << i;
    EXPECT_EQ(frames[f].depthMm[3], 1000 + 100 * i);
    EXPECT_EQ(frames[f].rgb[0], i);
    EXPECT_EQ(frames[f].hasGroundTruth, i != 4) << "depth " << i;
    if (frames[f].hasGroundTruth) {
      // Depth 0 (t = 100) gets the pose of 100.01, not 100.00's as with time=depth; the poses end
      // at 100.10.
      const double nearest = std::min(std::round((frames[f].timestamp - 100) * 100) / 100, 0.1);
      EXPECT_NEAR(frames[f].groundTruth.translation().x(), nearest, 1e-9) << "depth " << i;
    }
  }
  EXPECT_NEAR(frames[0].groundTruth.translation().x(), 0.01, 1e-9);

  // associations.txt: its rgb column's times, in either column order.
  TempDir icl("icl_colour_time");
  fs::create_directories(icl.path() / "rgb");
  fs::create_directories(icl.path() / "depth");
  for (int i = 0; i < 2; ++i) {
    writeTinyDepth(icl / ("depth/" + std::to_string(i) + ".png"), i);
    writeTinyRgb(icl / ("rgb/" + std::to_string(i) + ".png"), i);
  }
  writeText(icl / "associations.txt", "1.0 depth/0.png 0.99 rgb/0.png\n1.98 rgb/1.png 2.0 depth/1.png\n");
  const std::vector<RgbdFrame> associated = readAll(*openRgbdDataset("tum:" + icl.path().string() + ",time=colour"));
  ASSERT_EQ(associated.size(), 2u);
  EXPECT_DOUBLE_EQ(associated[0].timestamp, 0.99);
  EXPECT_DOUBLE_EQ(associated[1].timestamp, 1.98);
  EXPECT_DOUBLE_EQ(readAll(*openRgbdDataset("tum:" + icl.path().string()))[1].timestamp, 2.0);
}

// Two depth frames nearest to one rgb frame would share its time: the nearer pair is kept.
TEST(TumDataset, ColourTimeKeepsTheNearerOfTwoFramesSharingAnRgbImage) {
  TempDir dir("shared_rgb");
  fs::create_directories(dir.path() / "rgb");
  fs::create_directories(dir.path() / "depth");
  for (int i = 0; i < 3; ++i) writeTinyDepth(dir / ("depth/" + std::to_string(i) + ".png"), i);
  for (int i = 0; i < 2; ++i) writeTinyRgb(dir / ("rgb/" + std::to_string(i) + ".png"), i);
  // Depth 1 (10.033) and depth 2 (10.066) are both nearest to rgb 1 (10.050); depth 2 is nearer.
  writeText(dir / "depth.txt", "10.000 depth/0.png\n10.033 depth/1.png\n10.066 depth/2.png\n");
  writeText(dir / "rgb.txt", "10.010 rgb/0.png\n10.050 rgb/1.png\n");
  const std::string tum = "tum:" + dir.path().string();
  EXPECT_EQ(readAll(*openRgbdDataset(tum)).size(), 3u) << "time=depth: an rgb frame may serve two";
  auto dataset = openRgbdDataset(tum + ",time=colour");
  EXPECT_EQ(*dataset->frameCount(), 2u);
  EXPECT_NE(dataset->description().find("1 depth frames sharing an rgb image with a nearer one skipped"),
            std::string::npos)
      << dataset->description();
  const std::vector<RgbdFrame> frames = readAll(*dataset);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_DOUBLE_EQ(frames[0].timestamp, 10.010);
  EXPECT_DOUBLE_EQ(frames[1].timestamp, 10.050);
  EXPECT_EQ(frames[1].depthMm[3], 1200) << "depth 2's image";
  EXPECT_EQ(frames[1].rgb[0], 1);
}

TEST(TumDataset, CameraFileHoldsFourOrNineNumbers) {
  TempDir dir("fr1_camera_file");
  writeTinyTum(dir);
  const std::string file = dir / "camera.txt";
  writeText(file, "500 501 300 200\n");
  CameraFile camera = readCameraFile(file);
  EXPECT_FLOAT_EQ(camera.intrinsics.fx, 500);
  EXPECT_FLOAT_EQ(camera.intrinsics.cy, 200);
  EXPECT_TRUE(camera.distortion.isZero());
  // The file's camera replaces the folder name's, distortion included: none to correct here.
  const std::string tum = "tum:" + dir.path().string() + ",undistort=yes";
  EXPECT_EQ(openRgbdDataset(tum)->distortionCorrection(), "");

  writeText(file, "# fx fy cx cy k1 k2 p1 p2 k3\n500 501 300 200 0.1 -0.2 0.003 -0.004 0.5\n");
  camera = readCameraFile(file);
  EXPECT_FLOAT_EQ(camera.intrinsics.fy, 501);
  EXPECT_DOUBLE_EQ(camera.distortion.k1, 0.1);
  EXPECT_DOUBLE_EQ(camera.distortion.k2, -0.2);
  EXPECT_DOUBLE_EQ(camera.distortion.p1, 0.003);
  EXPECT_DOUBLE_EQ(camera.distortion.p2, -0.004);
  EXPECT_DOUBLE_EQ(camera.distortion.k3, 0.5);
  EXPECT_EQ(openRgbdDataset(tum)->distortionCorrection(),
            "lens distortion corrected: k1 0.1 k2 -0.2 p1 0.003 p2 -0.004 k3 0.5");
}

// A 640x480 frame of depth blocks and a colour gradient; depth in TUM's units (5 per mm).
void writePatternTum(const TempDir& dir) {
  const uint2 size{640, 480};
  fs::create_directories(dir.path() / "rgb");
  fs::create_directories(dir.path() / "depth");
  std::vector<uint16_t> depth(size_t(size.x) * size.y);
  std::vector<uint8_t> rgb(depth.size() * 3);
  for (unsigned v = 0; v < size.y; ++v)
    for (unsigned u = 0; u < size.x; ++u) {
      const size_t i = size_t(v) * size.x + u;
      depth[i] = uint16_t(5 * (((u / 16 + v / 16) % 3) * 700));  // 0, 700, 1400 mm
      rgb[3 * i] = uint8_t(u * 255 / 639), rgb[3 * i + 1] = uint8_t(v * 255 / 479), rgb[3 * i + 2] = 90;
    }
  writeDepthPng(dir / "depth/0.png", depth.data(), size);
  writePng(dir / "rgb/0.png", rgb.data(), size, 3);
  writeText(dir / "depth.txt", "1.0 depth/0.png\n");
  writeText(dir / "rgb.txt", "1.0 rgb/0.png\n");
}

TEST(TumDataset, UndistortRemapsColourAndDepthWithTheCamerasDistortion) {
  TempDir fr1("fr1_pattern");
  writePatternTum(fr1);
  const std::string tum = "tum:" + fr1.path().string();
  RgbdFrame recorded, corrected;
  ASSERT_TRUE(openRgbdDataset(tum)->next(recorded));
  auto dataset = openRgbdDataset(tum + ",undistort=yes");
  ASSERT_TRUE(dataset->next(corrected));
  EXPECT_EQ(dataset->distortionCorrection(),
            "lens distortion corrected: k1 0.2624 k2 -0.9531 p1 -0.0054 p2 0.0026 k3 1.1633");
  EXPECT_NE(dataset->description().find("lens distortion corrected"), std::string::npos);
  EXPECT_EQ(openRgbdDataset(tum + ",undistort=no")->distortionCorrection(), "");
  EXPECT_NE(openRgbdDataset(tum)->description().find("lens distortion not corrected"), std::string::npos);
  // TUM's published freiburg1 calibration, as dataset.h states it.
  const UndistortMap map({640, 480}, {517.3f, 516.5f, 318.6f, 255.3f}, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633});
  std::vector<uint16_t> depth;
  std::vector<uint8_t> rgb;
  map.remapDepth(recorded.depthMm, depth);
  map.remapColour(recorded.rgb, rgb);
  EXPECT_EQ(corrected.depthMm, depth);
  EXPECT_EQ(corrected.rgb, rgb);
  EXPECT_NE(corrected.depthMm, recorded.depthMm);
  EXPECT_EQ(corrected.depthSize.x, 640u);
  EXPECT_EQ(corrected.rgbSize.y, 480u);

  TempDir fr2("rgbd_dataset_freiburg2_xyz"), fr3("rgbd_dataset_freiburg3_office");
  writeTinyTum(fr2);
  writeTinyTum(fr3);
  EXPECT_EQ(openRgbdDataset("tum:" + fr2.path().string() + ",undistort=yes")->distortionCorrection(),
            "lens distortion corrected: k1 0.2312 k2 -0.7849 p1 -0.0033 p2 -0.0001 k3 0.9172");
  // freiburg3's images are undistorted already: read as recorded.
  auto undistorted = openRgbdDataset("tum:" + fr3.path().string() + ",undistort=yes");
  EXPECT_EQ(undistorted->distortionCorrection(), "");
  const std::vector<RgbdFrame> a = readAll(*undistorted), b = readAll(*openRgbdDataset("tum:" + fr3.path().string()));
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].depthMm, b[i].depthMm);
    EXPECT_EQ(a[i].rgb, b[i].rgb);
  }
}

// ---- lens distortion ---------------------------------------------------------------------------

// Each term of the OpenCV model on its own, by hand.
TEST(LensDistortion, ForwardModelTermByTerm) {
  auto distorted = [](LensDistortion d, double x, double y) {
    double xd = 0, yd = 0;
    d.distort(x, y, xd, yd);
    return std::pair<double, double>(xd, yd);
  };
  LensDistortion d;
  EXPECT_EQ(distorted(d, 0.3, -0.2), std::make_pair(0.3, -0.2));
  d = {};
  d.k1 = 0.1;  // r^2 = 0.25: x (1 + 0.025)
  EXPECT_NEAR(distorted(d, 0.5, 0).first, 0.5125, 1e-15);
  d = {};
  d.k2 = 0.1;  // r^4 = 0.0625
  EXPECT_NEAR(distorted(d, 0.5, 0).first, 0.503125, 1e-15);
  d = {};
  d.k3 = 0.1;  // r^6 = 0.015625
  EXPECT_NEAR(distorted(d, 0.5, 0).first, 0.50078125, 1e-15);
  d = {};
  d.p1 = 0.01;  // x + 2 p1 x y, y + p1 (r^2 + 2 y^2), at (0.2, 0.1): r^2 = 0.05
  EXPECT_NEAR(distorted(d, 0.2, 0.1).first, 0.2004, 1e-15);
  EXPECT_NEAR(distorted(d, 0.2, 0.1).second, 0.1007, 1e-15);
  d = {};
  d.p2 = 0.01;  // x + p2 (r^2 + 2 x^2), y + 2 p2 x y
  EXPECT_NEAR(distorted(d, 0.2, 0.1).first, 0.2013, 1e-15);
  EXPECT_NEAR(distorted(d, 0.2, 0.1).second, 0.1004, 1e-15);
}

const Intrinsics kFr1Camera{517.3f, 516.5f, 318.6f, 255.3f};
const LensDistortion kFr1Distortion{0.2624, -0.9531, -0.0054, 0.0026, 1.1633};

// The map holds the forward model of each pixel's ray; undistorting that position back (by
// iteration, as OpenCV's undistortPoints) gives the pixel again.
TEST(UndistortMap, EachPixelsSourceIsItsDistortedRayAndUndistortsBackToIt) {
  const UndistortMap map({640, 480}, kFr1Camera, kFr1Distortion);
  const Intrinsics& k = kFr1Camera;
  double worstForward = 0, worstBack = 0;
  for (unsigned v = 0; v < 480; v += 20) {
    for (unsigned u = 0; u < 640; u += 20) {
      double xd = 0, yd = 0;
      kFr1Distortion.distort((u - k.cx) / k.fx, (v - k.cy) / k.fy, xd, yd);
      const float2 s = map.source(u, v);
      worstForward = std::max({worstForward, std::abs(s.x - (k.fx * xd + k.cx)), std::abs(s.y - (k.fy * yd + k.cy))});
      // Back: the ray (x, y) whose distortion lands on s.
      const double tx = (s.x - k.cx) / k.fx, ty = (s.y - k.cy) / k.fy;
      double x = tx, y = ty;
      for (int i = 0; i < 100; ++i) {
        double dx = 0, dy = 0;
        kFr1Distortion.distort(x, y, dx, dy);
        x += tx - dx;
        y += ty - dy;
      }
      worstBack = std::max({worstBack, std::abs(k.fx * x + k.cx - u), std::abs(k.fy * y + k.cy - v)});
    }
  }
  EXPECT_LT(worstForward, 0.01);
  EXPECT_LT(worstBack, 0.01);
  // Near the corners the distorted ray falls outside the recorded image.
  EXPECT_LT(map.source(0, 0).x, 0);
}

// Bright spots recorded where the lens puts a grid of pixels' rays come out on those pixels.
TEST(UndistortMap, ColourFeaturesLandWhereThePinholeCameraSeesThem) {
  const uint2 size{640, 480};
  const Intrinsics& k = kFr1Camera;
  std::vector<uint8_t> recorded(size_t(size.x) * size.y * 3, 0);
  for (size_t i = 2; i < recorded.size(); i += 3) recorded[i] = 200;  // a constant channel
  const unsigned us[] = {60, 200, 320, 450, 580}, vs[] = {50, 240, 430};
  const double sigma = 1.5;
  for (unsigned v : vs)
    for (unsigned u : us) {
      double xd = 0, yd = 0;
      kFr1Distortion.distort((u - k.cx) / k.fx, (v - k.cy) / k.fy, xd, yd);
      const double su = k.fx * xd + k.cx, sv = k.fy * yd + k.cy;
      for (int y = int(sv) - 6; y <= int(sv) + 6; ++y)
        for (int x = int(su) - 6; x <= int(su) + 6; ++x) {
          const double r2 = (x - su) * (x - su) + (y - sv) * (y - sv);
          const double value = 250 * std::exp(-r2 / (2 * sigma * sigma));
          recorded[(size_t(y) * size.x + size_t(x)) * 3] = uint8_t(std::lround(value));
        }
    }
  const UndistortMap map(size, k, kFr1Distortion);
  std::vector<uint8_t> corrected;
  map.remapColour(recorded, corrected);
  ASSERT_EQ(corrected.size(), recorded.size());
  auto at = [&](unsigned u, unsigned v, int c) { return corrected[(size_t(v) * size.x + u) * 3 + c]; };
  for (unsigned v : vs)
    for (unsigned u : us) {
      double sum = 0, su = 0, sv = 0;
      unsigned brightest = 0, bu = 0, bv = 0;
      for (unsigned y = v - 4; y <= v + 4; ++y)
        for (unsigned x = u - 4; x <= u + 4; ++x) {
          const unsigned value = at(x, y, 0);
          if (value > brightest) brightest = value, bu = x, bv = y;
          sum += value, su += value * double(x), sv += value * double(y);
        }
      EXPECT_EQ(bu, u) << "spot at (" << u << ", " << v << ")";
      EXPECT_EQ(bv, v) << "spot at (" << u << ", " << v << ")";
      EXPECT_NEAR(su / sum, u, 0.05) << "spot at (" << u << ", " << v << ")";
      EXPECT_NEAR(sv / sum, v, 0.05) << "spot at (" << u << ", " << v << ")";
      EXPECT_EQ(at(u, v, 1), 0);
      EXPECT_EQ(at(u, v, 2), 200) << "a constant stays constant";
    }
  EXPECT_EQ(at(0, 0, 2), 0) << "the corner's ray falls outside the recorded image: black";
}

// Depth is the nearest recorded pixel's, never a blend: only recorded values appear, 0 included.
TEST(UndistortMap, DepthIsTheNearestRecordedValue) {
  const uint2 size{640, 480};
  const uint16_t values[] = {0, 700, 1234, 4321};
  std::mt19937 random(5);
  std::vector<uint16_t> recorded(size_t(size.x) * size.y);
  std::vector<uint16_t> blocks(size_t(size.x / 8) * (size.y / 8));
  for (uint16_t& b : blocks) b = values[random() % 4];
  for (unsigned v = 0; v < size.y; ++v)
    for (unsigned u = 0; u < size.x; ++u)
      recorded[size_t(v) * size.x + u] = blocks[size_t(v / 8) * (size.x / 8) + u / 8];
  const UndistortMap map(size, kFr1Camera, kFr1Distortion);
  std::vector<uint16_t> corrected;
  map.remapDepth(recorded, corrected);
  ASSERT_EQ(corrected.size(), recorded.size());
  size_t count[4] = {};
  for (unsigned v = 0; v < size.y; ++v)
    for (unsigned u = 0; u < size.x; ++u) {
      const uint16_t d = corrected[size_t(v) * size.x + u];
      const auto found = std::find(std::begin(values), std::end(values), d);
      ASSERT_NE(found, std::end(values)) << d << " at (" << u << ", " << v << ") was not recorded";
      ++count[found - std::begin(values)];
      const float2 s = map.source(u, v);
      const bool inside = s.x >= 0 && s.y >= 0 && s.x <= size.x - 1 && s.y <= size.y - 1;
      const uint16_t nearest =
          inside ? recorded[size_t(std::lround(s.y)) * size.x + size_t(std::lround(s.x))] : uint16_t(0);
      ASSERT_EQ(d, nearest) << "at (" << u << ", " << v << ")";
    }
  for (size_t i = 0; i < 4; ++i) EXPECT_GT(count[i], 10000u) << values[i];
  EXPECT_EQ(corrected[0], 0) << "outside the recorded image: no reading";
}

// ---- SLAMBench .raw ----------------------------------------------------------------------------

TEST(RawDataset, RoundTripsThreeFrames) {
  TempDir dir("raw");
  const uint2 size{7, 5};
  writeRaw(dir / "seq.raw", 3, size);
  auto dataset = openRgbdDataset("raw:" + (dir / "seq.raw"));
  EXPECT_EQ(dataset->frameCount(), std::optional<size_t>(3));
  EXPECT_FALSE(dataset->intrinsics().has_value());
  EXPECT_TRUE(dataset->groundTruth().empty());
  EXPECT_EQ(dataset->depthSize().x, 7u);
  EXPECT_NE(dataset->description().find("3 frames"), std::string::npos);
  const std::vector<RgbdFrame> frames = readAll(*dataset);
  ASSERT_EQ(frames.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const RgbdFrame expected = rawTestFrame(i, size);
    EXPECT_EQ(frames[i].index, i);
    EXPECT_EQ(frames[i].depthMm, expected.depthMm);
    EXPECT_EQ(frames[i].rgb, expected.rgb);
    EXPECT_EQ(frames[i].rgbSize.x, 7u);
    EXPECT_FALSE(frames[i].hasGroundTruth);
    EXPECT_DOUBLE_EQ(frames[i].timestamp, i / 30.0);
  }
}

TEST(RawDataset, MissingFileIsAnError) {
  expectErrorContaining([] { openRgbdDataset("raw:/nonexistent/seq.raw"); },
                        {"/nonexistent/seq.raw", "does not exist"});
}

TEST(RawDataset, TruncatedFileNamesFrameAndOffset) {
  TempDir dir("raw");
  const uint2 size{7, 5};
  writeRaw(dir / "seq.raw", 2, size);
  const uint64_t frameBytes = 16 + 7 * 5 * 5;
  fs::resize_file(dir / "seq.raw", 2 * frameBytes - 10);
  auto dataset = openRgbdDataset("raw:" + (dir / "seq.raw"));
  EXPECT_FALSE(dataset->frameCount().has_value());
  RgbdFrame frame;
  ASSERT_TRUE(dataset->next(frame));
  // Frame 1's colour starts at byte frameBytes + 8 + 70 + 8.
  expectErrorContaining([&] { dataset->next(frame); },
                        {dir / "seq.raw", "frame 1", "truncated", "byte " + std::to_string(frameBytes + 86)});
}

TEST(RawDataset, AbsurdSizesAreAnError) {
  TempDir dir("raw");
  for (const auto& [w, h] : {std::pair<uint32_t, uint32_t>{0, 480}, {100000, 480}, {640, 9000}}) {
    {
      std::ofstream out(dir / "bad.raw", std::ios::binary);
      const uint32_t header[2] = {w, h};  // the test host is little-endian, as .raw files are
      out.write(reinterpret_cast<const char*>(header), sizeof header);
      out << std::string(64, '\0');
    }
    expectErrorContaining([&] { openRgbdDataset("raw:" + (dir / "bad.raw")); },
                          {dir / "bad.raw", "frame 0", "not plausible"});
  }
}

// ---- real data ---------------------------------------------------------------------------------

TEST(RealData, TumFr1RpyFirstFrames) {
  const std::string directory = testkit::dataFolder() + "/tum/fr1_rpy_250";
  if (!fs::exists(directory + "/depth.txt")) {
    GTEST_SKIP()
        << "real data absent: " << directory
        << " (set SLAMPERF_DATA to the folder holding tum/fr1_rpy_250, see ../shared/data/README.md)";
  }
  // The GPU machine gets a depth-only copy of the first frames (scripts/gpu/run.sh --pack-data).
  const bool fullCopy = fs::exists(directory + "/rgb.txt");
  auto dataset = openRgbdDataset("tum:" + directory);
  const Intrinsics k = *dataset->intrinsics();
  EXPECT_FLOAT_EQ(k.fx, 517.3f);
  EXPECT_FLOAT_EQ(k.cy, 255.3f);
  EXPECT_GE(*dataset->frameCount(), fullCopy ? 240u : 5u);
  EXPECT_LE(*dataset->frameCount(), 250u);
  EXPECT_FALSE(dataset->groundTruth().empty());
  RgbdFrame frame;
  for (size_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(dataset->next(frame));
    EXPECT_EQ(frame.depthSize.x, 640u);
    EXPECT_EQ(frame.depthSize.y, 480u);
    EXPECT_EQ(frame.rgbSize.x, fullCopy ? 640u : 0u);
    EXPECT_EQ(frame.rgb.size(), fullCopy ? 640u * 480 * 3 : 0u);
    EXPECT_TRUE(frame.hasGroundTruth);
    EXPECT_GT(frame.timestamp, 1.3e9);
    size_t valid = 0, plausible = 0;
    for (uint16_t mm : frame.depthMm) {
      if (mm == 0) continue;
      ++valid;
      if (mm >= 300 && mm <= 8000) ++plausible;
    }
    EXPECT_GT(valid, frame.depthMm.size() / 2) << "frame " << i;
    EXPECT_GT(plausible, valid * 99 / 100) << "frame " << i;
  }
}

}  // namespace
}  // namespace slamperf
