// DNA-SLAM's time per frame on the CPU backends, printed (no assertion: timings depend on the
// machine and its load). Disabled, so that it costs the test suite nothing; run it with
//   slamperf_tests --gtest_also_run_disabled_tests --gtest_filter='*DnaSlamTiming*'
// It runs TUM fr1_rpy_250 (640x480) when the shared data is there, else the synthetic room.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <ctime>

#include "dnaslam_sequence.h"
#include "dnaslam_test_inputs.h"
#include "metrics.h"

namespace slamperf::dnaslam {
namespace {

using namespace slamperf::dnaslamtest;  // NOLINT: the runner is the tests' vocabulary

std::string sequenceSpec() {
  if (const char* spec = std::getenv("SLAMPERF_DNASLAM_DATASET")) return spec;
  const char* env = std::getenv("SLAMPERF_DATA");
  const std::string data = env && *env ? env : std::string(SLAMPERF_SOURCE_DIR) + "/../shared/data";
  const std::string fr1 = data + "/tum/fr1_rpy_250";
  if (std::filesystem::exists(fr1 + "/depth.txt")) return "tum:" + fr1;
  return "synthetic:room,noise=tof,frames=100";
}

// SLAMPERF_DNASLAM_PARAMS="key=value;key=value" adds parameters, SLAMPERF_DNASLAM_BACKEND picks one
// backend, SLAMPERF_DNASLAM_FRAMES limits the frames and SLAMPERF_DNASLAM_DATASET replaces the
// dataset (for trying settings by hand).
Overrides extraParams() {
  Overrides out;
  const char* text = std::getenv("SLAMPERF_DNASLAM_PARAMS");
  std::string rest = text ? text : "";
  while (!rest.empty()) {
    const size_t semicolon = rest.find(';');
    const std::string item = rest.substr(0, semicolon);
    const size_t eq = item.find('=');
    if (eq != std::string::npos) out.push_back({item.substr(0, eq), item.substr(eq + 1)});
    rest = semicolon == std::string::npos ? "" : rest.substr(semicolon + 1);
  }
  return out;
}

// SLAMPERF_DNASLAM_UNDISTORT=1: frames undistorted with TUM's freiburg1 RGB distortion (the reader
// ignores distortion): colour bilinear, depth nearest (TUM's depth is registered to the colour).
void undistortFr1(RgbdFrame& frame) {
  const double fx = 517.3, fy = 516.5, cx = 318.6, cy = 255.3;
  const double k1 = 0.2624, k2 = -0.9531, p1 = -0.0054, p2 = 0.0026, k3 = 1.1633;
  const int w = int(frame.depthSize.x), h = int(frame.depthSize.y);
  std::vector<uint16_t> depth(frame.depthMm.size(), 0);
  std::vector<uint8_t> rgb(frame.rgb.size(), 0);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double x = (u - cx) / fx, y = (v - cy) / fy, r2 = x * x + y * y;
      const double radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
      const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
      const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
      const double su = fx * xd + cx, sv = fy * yd + cy;
      const int nu = int(std::lround(su)), nv = int(std::lround(sv));
      if (nu >= 0 && nu < w && nv >= 0 && nv < h) depth[u + w * v] = frame.depthMm[nu + w * nv];
      const int x0 = int(std::floor(su)), y0 = int(std::floor(sv));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= w || y0 + 1 >= h) continue;
      const double ax = su - x0, ay = sv - y0;
      for (int c = 0; c < 3; ++c) {
        auto at = [&](int px, int py) { return double(frame.rgb[3 * (px + w * py) + c]); };
        const double value = (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) +
                             ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
        rgb[3 * (u + w * v) + c] = uint8_t(std::lround(value));
      }
    }
  frame.depthMm = std::move(depth);
  frame.rgb = std::move(rgb);
}

TEST(DnaSlamTiming, DISABLED_MillisecondsPerFrame) {
  const std::string spec = sequenceSpec();
  std::vector<std::string> backends = {"cpp"};
  if (haveOpenMP()) backends.push_back("openmp");
  if (const char* only = std::getenv("SLAMPERF_DNASLAM_BACKEND")) backends = {only};
  for (const std::string& backend : backends) {
    const char* frames = std::getenv("SLAMPERF_DNASLAM_FRAMES");
    const SequenceRun run = runSequence(backend, spec, extraParams(), frames ? std::strtoul(frames, nullptr, 10) : 0,
                                        std::getenv("SLAMPERF_DNASLAM_UNDISTORT") ? undistortFr1 : nullptr);
    const double timed = double(run.status.size() - 1);
    double iterations = 0;
    for (const FrameStatus& s : run.status) iterations += s.iterations;
    std::printf("[ dnaslam ] %s on %s: %.2f ms/frame (CPU %.2f ms/frame) over %zu frames, %.1f iterations/frame, "
                "%zu tracked\n",
                backend.c_str(), spec.c_str(), run.msPerFrame, run.cpuMsPerFrame, run.status.size(), iterations / timed,
                run.tracked());
    if (std::getenv("SLAMPERF_DNASLAM_TRACE"))  // every frame's status and position
      for (size_t i = 0; i < run.status.size(); ++i) {
        const FrameStatus& f = run.status[i];
        const Eigen::Vector3d t = run.estimate[i].pose.translation();
        std::printf("[ dnaslam ]   frame %3zu: tracked %d keyframe %d, %2d iterations, valid %.2f, residual %.4f, at %.3f %.3f %.3f\n",
                    i, f.tracked, f.keyframe, f.iterations, f.validFraction, f.residual, t.x(), t.y(), t.z());
      }
    for (int k = 0; k < kKernelCount; ++k)
      std::printf("[ dnaslam ]   %-16s %7.3f ms/frame %6.1f calls/frame\n", kKernels[k].name, run.kernelMs[k] / timed,
                  double(run.kernelCalls[k]) / timed);
    if (!run.groundTruth.empty()) {
      const RpeResult r = relativePoseError(run.groundTruth, run.estimate, 1.0);
      std::printf("[ dnaslam ]   RPE %.4f m/s, %.3f deg/s\n", r.translation.rmse, r.rotation.rmse);
      // SLAMPERF_DNASLAM_SHIFTS=1: the RPE against the full ground truth with the estimate's times
      // shifted (a time offset between camera and ground truth shows as a minimum away from 0).
      if (std::getenv("SLAMPERF_DNASLAM_SHIFTS") && spec.rfind("tum:", 0) == 0) {
        const Trajectory gt = readTumTrajectory(spec.substr(4) + "/groundtruth.txt");
        for (double shift : {-0.03, -0.02, -0.01, -0.005, 0.0, 0.005, 0.01, 0.02, 0.03}) {
          Trajectory shifted = run.estimate;
          for (StampedPose& p : shifted) p.time += shift;
          const RpeResult s = relativePoseError(gt, shifted, 1.0, 0.006);
          std::printf("[ dnaslam ]   shift %+.3f s: RPE %.4f m/s, %.3f deg/s\n", shift, s.translation.rmse,
                      s.rotation.rmse);
        }
      }
      // SLAMPERF_DNASLAM_WORST=N: the N frames whose motion from the previous frame is furthest off.
      if (const char* worst = std::getenv("SLAMPERF_DNASLAM_WORST"); worst && run.groundTruth.size() == run.estimate.size()) {
        std::vector<std::pair<double, size_t>> errors;
        const auto motion = frameMotionErrors(run);
        for (size_t i = 0; i < motion.size(); ++i) errors.push_back({motion[i].second, i + 1});
        std::sort(errors.rbegin(), errors.rend());
        for (size_t k = 0; k < errors.size() && k < std::strtoul(worst, nullptr, 10); ++k) {
          const size_t i = errors[k].second;
          std::printf("[ dnaslam ]   frame %3zu: %.2f mm %.3f deg, %d iterations, valid %.2f, residual %.4f\n", i,
                      1000 * motion[i - 1].first, motion[i - 1].second, run.status[i].iterations,
                      run.status[i].validFraction, run.status[i].residual);
        }
      }
    }
  }
}

double threadSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// Each tracking kernel of the serial backend on a random 640x480 frame pair: CPU time per pixel
// (this thread's, so that other processes on the machine do not count).
TEST(DnaSlamTiming, DISABLED_NanosecondsPerPixel) {
  Rng rng(1);
  const uint2 size{640, 480};
  const RandomFrame ref = randomFrame(rng, size), cur = randomFrame(rng, size);
  std::unique_ptr<Kernels> k = makeCpuKernels("cpp");
  auto up = [&](const std::vector<float>& host, uint2 imageSize) {
    DeviceImage<float> image(k->device(), imageSize);
    image.upload(host.data());
    return image;
  };
  const DeviceImage<float> ri = up(ref.intensity, size), rz = up(ref.depth, size);
  const DeviceImage<float> ci = up(cur.intensity, size), cz = up(cur.depth, size);
  DeviceImage<float> rg = up(ref.gradient, gradientSize(size)), cg = up(cur.gradient, gradientSize(size));
  DeviceImage<float4> residual(k->device(), size);
  DeviceImage<float> jacobian(k->device(), jacobianSize(size));
  DeviceImage<float> weight(k->device(), size);
  const DnaWarp warp = toWarp(randomMotion(rng, 0.02, 0.01));
  const DnaWhitening m = whiteningOf({1e-3, 0, 1}, 5);
  auto measure = [&](const char* name, auto&& f) {
    f();
    const int repeats = 20;
    const double start = threadSeconds();
    for (int i = 0; i < repeats; ++i) f();
    std::printf("[ dnaslam ] %-16s %6.2f ns/pixel\n", name, 1e9 * (threadSeconds() - start) / repeats / (640.0 * 480));
  };
  measure("gradients", [&] { k->gradients(cg, ci, cz); });
  measure("residuals", [&] {
    k->residuals(residual, jacobian, {ri, rz, rg}, {ci, cz, cg}, cameraFor(size), warp, {0.0005f, 0.001f, 0, 1, 1});
  });
  measure("weights", [&] { k->weights(weight, residual, m); });
  measure("scale", [&] { k->scale(residual, m); });
  measure("normalEquations", [&] { k->normalEquations(residual, jacobian, weight, m); });
}

}  // namespace
}  // namespace slamperf::dnaslam
