// The DNA-SLAM kernel set: dense noise-aware RGB-D odometry (DVO's photometric and geometric
// residuals, coarse to fine, iteratively re-weighted least squares; DNA-SLAM's per-pixel depth
// uncertainty), as one interface every backend implements. The per-pixel math is in math.h; the
// method and its formulas are described at its top.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "common/device.h"
#include "common/types.h"
#include "dnaslam/math.h"

namespace slamperf::dnaslam {

enum Kernel : int {
  kPreprocess,
  kPyramid,
  kGradients,
  kResiduals,
  kWeights,
  kScale,
  kNormalEquations,
  kSolve,
  kKernelCount
};

// Pipeline stages, for stage totals in reports.
enum Stage : int { kPreprocessing, kTracking, kStageCount };

struct KernelInfo {
  const char* name;
  Stage stage;
};

inline constexpr std::array<KernelInfo, kKernelCount> kKernels = {{
    {"preprocess", kPreprocessing},
    {"pyramid", kPreprocessing},
    {"gradients", kPreprocessing},
    {"residuals", kTracking},
    {"weights", kTracking},
    {"scale", kTracking},
    {"normalEquations", kTracking},
    {"solve", kTracking},
}};
inline constexpr std::array<const char*, kStageCount> kStages = {{"preprocessing", "tracking"}};

// Image types (all cross host/device as they are: floats, float4 and float arrays only).
//   intensity, depth: float (depth in metres, 0 = no reading)
//   gradient: float, w x 3 h: the planes of math.h's DNA_GRADIENT_PLANES (gradientSize)
//   residual: float4 (r_I, r_Z, s, valid) per reference pixel (math.h)
//   Jacobian: float, w x 12 h: the 12 planes of math.h's DNA_JACOBIAN_PLANES (jacobianSize)
//   weight: float per reference pixel
static_assert(sizeof(float4) == 16, "image types lay out the same on every backend");
inline uint2 gradientSize(uint2 size) { return {size.x, DNA_GRADIENT_PLANES * size.y}; }
inline uint2 jacobianSize(uint2 size) { return {size.x, DNA_JACOBIAN_PLANES * size.y}; }

// One pyramid level of a frame, as the residuals kernel reads it.
struct LevelImages {
  const DeviceImage<float>& intensity;
  const DeviceImage<float>& depth;
  const DeviceImage<float>& gradient;
};

// Sums over an image: the scale kernel's (w r_I^2, w r_I r~_Z, w r~_Z^2, valid pixels) and the
// normal equations' (DNA_NORMAL_TERMS, laid out as math.h says). In double on the CPU backends:
// each row in double, then the rows in order, so every CPU backend gets the same bits.
using ScaleSums = std::array<double, 4>;
using NormalEquations = std::array<double, DNA_NORMAL_TERMS>;

// ---- a frame's whole Gauss-Newton inside the backend (optional) ----

// The tracking loop's rules, from Params (Pipeline makes them once; its host loop and every Tracker
// follow them). Per level, up to its iteration limit: residuals at the pose; the scale estimate
// (the sample covariance when freshCovariance(i), then, with robust weights, up to scaleIterations
// re-weighted steps until Sigma changes by less than scaleTolerance); weights; normal equations;
// solve and pose update; the level stops once the update's norm is below convergence.
struct TrackRules {
  float convergence;
  float nu;  // 0: no robust weights (weighting=none)
  int scaleIterations;
  float scaleTolerance;
  DnaUncertainty uncertainty;
  // Iteration i of a level starts its scale estimate from the sample covariance.
  bool freshCovariance(int iteration) const { return iteration == 0 || nu <= 0; }
  // The scale estimate iterates (Student-t weights) after the sample covariance.
  bool reweighted() const { return nu > 0; }
};

// One pyramid level of a frame pair, with the images the iterations write.
struct TrackLevel {
  LevelImages reference, current;
  DeviceImage<float4>* residual;
  DeviceImage<float>* jacobian;
  DeviceImage<float>* weight;
  DnaCamera camera;
  int iterations;  // the level's limit (iterationsAt)
};

struct TrackOutcome {
  std::array<double, 16> pose{};  // reference -> current camera, row-major
  int iterations = 0;             // over all levels
  int lastLevel = -1;             // the level of the last iteration that ran (-1: none ran)
  std::array<double, DNA_NORMAL_TERMS> last{};  // that iteration's normal equations
};

// Runs the pipeline's coarse-to-fine loop (TrackRules) in the backend, so that a frame's tracking
// crosses to the host once, not once per reduction.
class Tracker {
 public:
  virtual ~Tracker() = default;
  // levels[0] is the finest; runs from the coarsest. From `pose`; waits for the result. Times its
  // kernels into `timer` as the pipeline would.
  virtual TrackOutcome track(const std::vector<TrackLevel>& levels, const std::array<double, 16>& pose,
                             KernelTimer& timer) = 0;
};

// The kernels. Images live in the backend's memory; only scale() and normalEquations() cross to
// the host (4 and 30 numbers), where the pipeline estimates Sigma and solves the 6x6 system. Each
// public call checks its arguments first (kernels.cpp: images that are not allocated or empty,
// sizes that would make a kernel reach outside an image or on which backends would disagree,
// parameters no kernel can use) and throws slamperf::Error naming the kernel, the same message on
// every backend; then it runs the backend's run<Kernel> (non-virtual interface), which may rely on
// those checks.
class Kernels : public SetKernels {
 public:
  virtual ~Kernels() = default;
  Device& device() override = 0;

  // Intensity in [0, 1] from 8-bit RGB (interleaved, rgb's size is 3 * width x height) and depth in
  // metres from millimetres, 0 outside [minDepth, maxDepth]; rgb and depthMm hold the frame as
  // uploaded.
  void preprocess(DeviceImage<float>& intensity, DeviceImage<float>& depth, const DeviceImage<uint8_t>& rgb,
                  const DeviceImage<uint16_t>& depthMm, float minDepth, float maxDepth);
  // The next coarser level: 2x2 means of intensity, of valid depths (out images are half size).
  void pyramid(DeviceImage<float>& intensityOut, DeviceImage<float>& depthOut, const DeviceImage<float>& intensityIn,
               const DeviceImage<float>& depthIn);
  // The intensity gradient and the depth break of every pixel (dna_gradientPixel and
  // dna_depthBreakPixel).
  void gradients(DeviceImage<float>& gradient, const DeviceImage<float>& intensity, const DeviceImage<float>& depth);
  // Residual and Jacobian of every reference pixel under warp (reference -> current camera).
  void residuals(DeviceImage<float4>& residual, DeviceImage<float>& jacobian, const LevelImages& reference,
                 const LevelImages& current, const DnaCamera& camera, const DnaWarp& warp,
                 const DnaUncertainty& uncertainty);
  // Each pixel's robust weight under the whitening (dna_weightPixel).
  void weights(DeviceImage<float>& weight, const DeviceImage<float4>& residual, const DnaWhitening& whitening);
  // One step of the scale estimate: the sums of dna_scaleTerms over the image.
  ScaleSums scale(const DeviceImage<float4>& residual, const DnaWhitening& whitening);
  // The sums of dna_normalTerms over the image.
  NormalEquations normalEquations(const DeviceImage<float4>& residual, const DeviceImage<float>& jacobian,
                                  const DeviceImage<float>& weight, const DnaWhitening& whitening);

  // A tracker following `rules`, or null: the pipeline then runs the loop itself, with the scale
  // estimate and the solve on the host.
  virtual std::unique_ptr<Tracker> makeTracker(const TrackRules& rules) {
    (void)rules;
    return nullptr;
  }

 protected:
  // The backend's kernels, called with arguments the public calls have checked.
  virtual void runPreprocess(DeviceImage<float>& intensity, DeviceImage<float>& depth,
                             const DeviceImage<uint8_t>& rgb, const DeviceImage<uint16_t>& depthMm, float minDepth,
                             float maxDepth) = 0;
  virtual void runPyramid(DeviceImage<float>& intensityOut, DeviceImage<float>& depthOut,
                          const DeviceImage<float>& intensityIn, const DeviceImage<float>& depthIn) = 0;
  virtual void runGradients(DeviceImage<float>& gradient, const DeviceImage<float>& intensity,
                            const DeviceImage<float>& depth) = 0;
  virtual void runResiduals(DeviceImage<float4>& residual, DeviceImage<float>& jacobian,
                            const LevelImages& reference, const LevelImages& current, const DnaCamera& camera,
                            const DnaWarp& warp, const DnaUncertainty& uncertainty) = 0;
  virtual void runWeights(DeviceImage<float>& weight, const DeviceImage<float4>& residual,
                          const DnaWhitening& whitening) = 0;
  virtual ScaleSums runScale(const DeviceImage<float4>& residual, const DnaWhitening& whitening) = 0;
  virtual NormalEquations runNormalEquations(const DeviceImage<float4>& residual, const DeviceImage<float>& jacobian,
                                             const DeviceImage<float>& weight, const DnaWhitening& whitening) = 0;
};

}  // namespace slamperf::dnaslam
