// DNA-SLAM's time per frame on the CPU backends, printed (no assertion: timings depend on the
// machine and its load). Disabled, so that it costs the test suite nothing; run it with
//   slamperf_tests --gtest_also_run_disabled_tests --gtest_filter='*DnaSlamTiming*'
// It runs TUM fr1_rpy_250 (640x480) when the shared data is there, else the synthetic room.
#include <gtest/gtest.h>

#include <algorithm>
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

TEST(DnaSlamTiming, DISABLED_MillisecondsPerFrame) {
  const std::string spec = sequenceSpec();
  std::vector<std::string> backends = {"cpp"};
  if (haveOpenMP()) backends.push_back("openmp");
  if (const char* only = std::getenv("SLAMPERF_DNASLAM_BACKEND")) backends = {only};
  for (const std::string& backend : backends) {
    const char* frames = std::getenv("SLAMPERF_DNASLAM_FRAMES");
    const SequenceRun run = runSequence(backend, spec, extraParams(), frames ? std::strtoul(frames, nullptr, 10) : 0);
    const double timed = double(run.status.size() - 1);
    double iterations = 0;
    for (const FrameStatus& s : run.status) iterations += s.iterations;
    std::printf("[ dnaslam ] %s on %s: %.2f ms/frame over %zu frames, %.1f iterations/frame, %zu tracked\n",
                backend.c_str(), spec.c_str(), run.msPerFrame, run.status.size(), iterations / timed, run.tracked());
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
