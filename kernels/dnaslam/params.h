// DNA-SLAM's parameters: declared once (paramSpecs) and read into a plain struct (fromParams).
// Defaults: DVO's (Kerl et al. 2013: four levels, Student-t with nu = 5) with DNA-SLAM's weighting.
#pragma once

#include <optional>
#include <vector>

#include "common/params.h"
#include "common/types.h"

namespace slamperf::dnaslam {

enum class Weighting { none, tdist, dna };
enum class Tracking { frame, keyframe };

struct Params {
  int pyramidLevels;
  std::vector<int> iterations;  // Gauss-Newton iterations per level, finest first (one value: every level)
  float convergence;            // a level stops when the update's norm is below this
  Weighting weighting;
  float nu;                     // Student-t degrees of freedom (tdist, dna)
  int scaleIterations;          // the scale estimate's iterations per Gauss-Newton iteration, at most
  float scaleTolerance;         // ... it stops when Sigma changes by less than this, relatively
  float sigma0, sigma1, sigma2, edge;  // dna's geometric uncertainty (kernels/dnaslam/math.h)
  Tracking tracking;
  float keyframeTranslation;    // m: keyframe tracking takes a new keyframe beyond this motion ...
  float keyframeRotationDeg;    // ... or this rotation from the keyframe
  float minValidFraction;       // a frame is tracked when at least this fraction of pixels has a residual
  float minDepth, maxDepth;     // m: depth outside is no reading
  std::optional<Intrinsics> camera;  // of the input image; overrides the dataset's when set
};

std::vector<ParamSpec> paramSpecs();
Params fromParams(const ParamSet& params);

// The iteration limit of pyramid level `level` (0 = finest).
int iterationsAt(const Params& params, int level);

}  // namespace slamperf::dnaslam
