#include "dnaslam/params.h"

#include <string>

#include "common/camera_param.h"

namespace slamperf::dnaslam {

std::vector<ParamSpec> paramSpecs() {
  using T = ParamType;
  return {
      {"pyramid.levels", T::integer, "4", 1, 8, "pyramid levels; each halves the image and the intrinsics"},
      {"iterations", T::integers, "0,10,10,10", 0, 100,
       "Gauss-Newton iterations per pyramid level, finest first (one number: every level; 0 skips a level: by "
       "default the finest, whose iterations cost 4 times a half-size level's for little accuracy)"},
      {"convergence", T::real, "1e-5", 0, 1, "a level stops when the pose update's norm is below this"},
      {"weighting", T::choice, "dna", 0, 0,
       "residual weights: none (Gaussian), tdist (Student-t, as DVO), dna (tdist with per-pixel depth uncertainty)",
       {"none", "tdist", "dna"}},
      {"tdist.nu", T::real, "5", 0.01, 1000, "Student-t degrees of freedom (tdist, dna)"},
      {"tdist.scale_iterations", T::integer, "5", 1, 100,
       "at most this many iterations of the Student-t scale estimate per Gauss-Newton iteration"},
      {"tdist.scale_tolerance", T::real, "1e-2", 0, 1,
       "the scale estimate stops when its covariance changes by less than this, relatively"},
      {"dna.sigma0", T::real, "0.0005", 1e-6, 1, "dna: depth noise at zero depth (m)"},
      {"dna.sigma1", T::real, "0.001", 0, 1, "dna: depth noise growth with depth (m per m)"},
      {"dna.sigma2", T::real, "0", 0, 1,
       "dna: depth noise growth with the square of depth (m per m^2; structured light: about 0.002)"},
      {"dna.edge", T::real, "1", 0, 100,
       "dna: factor of the depth break (a depth's distance off the line through its neighbours) in its noise"},
      {"tracking", T::choice, "frame", 0, 0,
       "frame: against the previous frame; keyframe: against a keyframe, renewed on a motion threshold",
       {"frame", "keyframe"}},
      {"keyframe.translation", T::real, "0.05", 0, 10, "keyframe tracking: a new keyframe beyond this motion (m)"},
      {"keyframe.rotation_deg", T::real, "5", 0, 180, "keyframe tracking: ... or this rotation (deg)"},
      {"track.min_valid", T::real, "0.05", 0, 1, "a frame is tracked when this fraction of pixels has a residual"},
      {"depth.min", T::real, "0.1", 0, 100, "nearer depth is no reading (m)"},
      {"depth.max", T::real, "8", 0, 100, "farther depth is no reading (m)"},
      cameraParamSpec(),
  };
}

Params fromParams(const ParamSet& p) {
  Params d;
  d.pyramidLevels = p.integer("pyramid.levels");
  d.iterations = p.integers("iterations");
  d.convergence = float(p.real("convergence"));
  const std::string& weighting = p.choice("weighting");
  d.weighting = weighting == "none" ? Weighting::none : weighting == "tdist" ? Weighting::tdist : Weighting::dna;
  d.nu = float(p.real("tdist.nu"));
  d.scaleIterations = p.integer("tdist.scale_iterations");
  d.scaleTolerance = float(p.real("tdist.scale_tolerance"));
  d.sigma0 = float(p.real("dna.sigma0"));
  d.sigma1 = float(p.real("dna.sigma1"));
  d.sigma2 = float(p.real("dna.sigma2"));
  d.edge = float(p.real("dna.edge"));
  d.tracking = p.choice("tracking") == "keyframe" ? Tracking::keyframe : Tracking::frame;
  d.keyframeTranslation = float(p.real("keyframe.translation"));
  d.keyframeRotationDeg = float(p.real("keyframe.rotation_deg"));
  d.minValidFraction = float(p.real("track.min_valid"));
  d.minDepth = float(p.real("depth.min"));
  d.maxDepth = float(p.real("depth.max"));
  d.camera = cameraParam(p);
  return d;
}

int iterationsAt(const Params& params, int level) {
  return params.iterations.size() == 1 ? params.iterations[0] : params.iterations.at(size_t(level));
}

}  // namespace slamperf::dnaslam
