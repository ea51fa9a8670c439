#include "kfusion/params.h"

#include <cmath>

#include "common/camera_param.h"
#include "kfusion/kernels.h"

namespace slamperf::kfusion {

std::vector<ParamSpec> paramSpecs() {
  using T = ParamType;
  return {
      {"compute_size_ratio", T::integer, "1", 1, 8, "downsampling of the input depth before all kernels"},
      {"volume.resolution", T::integers, "256,256,256", 8, 1024, "TSDF voxels along x,y,z", {}, {3}},
      {"volume.size", T::reals, "2,2,2", 0.1, 50, "TSDF volume extent along x,y,z (m)", {}, {3}},
      {"initial_position", T::reals, "0.5,0.5,0", -10, 10,
       "initial camera position as a fraction of the volume size", {}, {3}},
      {"mu", T::real, "0.1", 0.001, 1, "TSDF truncation distance (m)"},
      {"max_weight", T::real, "100", 1, 10000, "cap on a voxel's fused weight"},
      {"icp.threshold", T::real, "1e-5", 0, 1, "a level's ICP stops when the pose update's norm is below this"},
      {"icp.iterations", T::integers, "10,5,4", 0, 100, "ICP iterations per pyramid level, finest first"},
      {"icp.dist_threshold", T::real, "0.1", 0, 10, "correspondences further apart are rejected (m)"},
      {"icp.normal_threshold", T::real, "0.8", -1, 1, "correspondences whose normals' dot is below are rejected"},
      {"track.max_residual", T::real, "2e-2", 0, 10, "a pose is accepted when the RMS ICP residual is below (m)"},
      {"track.min_inliers", T::real, "0.15", 0, 1, "... and the inlier fraction of the image is above this"},
      {"tracking_rate", T::integer, "1", 1, 1000, "track every N-th frame"},
      {"integration_rate", T::integer, "2", 1, 1000, "integrate every N-th frame"},
      {"rendering_rate", T::integer, "4", 1, 1000, "render every N-th frame"},
      {"bilateral.radius", T::integer, "2", 0, kMaxBilateralRadius, "bilateral filter radius (pixels)"},
      {"bilateral.sigma_pixels", T::real, "4", 0.01, 100, "bilateral filter spatial sigma (pixels)"},
      {"bilateral.sigma_range", T::real, "0.1", 0.0001, 10, "bilateral filter range sigma (m)"},
      {"near_plane", T::real, "0.4", 0, 100, "raycast and render near plane (m)"},
      {"far_plane", T::real, "4", 0, 100, "raycast and render far plane (m)"},
      cameraParamSpec(),
  };
}

Params fromParams(const ParamSet& p) {
  Params k;
  k.computeSizeRatio = p.integer("compute_size_ratio");
  const auto res = p.integers("volume.resolution");
  k.volumeResolution = {unsigned(res[0]), unsigned(res[1]), unsigned(res[2])};
  const auto size = p.reals("volume.size");
  k.volumeSize = make3(float(size[0]), float(size[1]), float(size[2]));
  const auto init = p.reals("initial_position");
  k.initialPositionFactor = make3(float(init[0]), float(init[1]), float(init[2]));
  k.mu = float(p.real("mu"));
  k.maxWeight = float(p.real("max_weight"));
  k.icpThreshold = float(p.real("icp.threshold"));
  k.pyramidIterations = p.integers("icp.iterations");
  k.distThreshold = float(p.real("icp.dist_threshold"));
  k.normalThreshold = float(p.real("icp.normal_threshold"));
  k.trackMaxResidual = float(p.real("track.max_residual"));
  k.trackMinInlierFraction = float(p.real("track.min_inliers"));
  k.trackingRate = p.integer("tracking_rate");
  k.integrationRate = p.integer("integration_rate");
  k.renderingRate = p.integer("rendering_rate");
  k.bilateralRadius = p.integer("bilateral.radius");
  k.bilateralSigmaPixels = float(p.real("bilateral.sigma_pixels"));
  k.bilateralSigmaRange = float(p.real("bilateral.sigma_range"));
  k.nearPlane = float(p.real("near_plane"));
  k.farPlane = float(p.real("far_plane"));
  k.camera = cameraParam(p);
  return k;
}

MemoryNeeds memoryNeeds(const Params& params, uint2 inputSize) {
  const uint3 r = params.volumeResolution;
  MemoryNeeds needs;
  needs.volumeBytes = sizeof(short2) * size_t(r.x) * r.y * r.z;
  const size_t input = size_t(inputSize.x) * inputSize.y;
  const size_t compute = input / (size_t(params.computeSizeRatio) * params.computeSizeRatio);
  // As Pipeline allocates them: the raw input, the metric depth, per pyramid level a depth, vertex,
  // normal and track image, the reference vertices and normals, and three renders.
  size_t pyramid = 0;
  for (size_t l = 0; l < params.pyramidIterations.size(); ++l)
    pyramid += (compute >> (2 * l)) * (sizeof(float) + 2 * sizeof(float3) + sizeof(TrackData));
  const size_t perComputePixel = sizeof(float) + 2 * sizeof(float3) + 3 * sizeof(uchar4);
  needs.imageBytes = input * sizeof(uint16_t) + compute * perComputePixel + pyramid;
  return needs;
}

std::vector<float> gaussianTaps(int radius, float sigmaPixels) {
  std::vector<float> taps(2 * radius + 1);
  for (int i = 0; i < int(taps.size()); ++i) {
    const float x = float(i - radius);
    const float tap = std::exp(-(x * x) / (2 * sigmaPixels * sigmaPixels));
    taps[i] = tap >= kMinGaussianTap ? tap : 0.0f;
  }
  return taps;
}

}  // namespace slamperf::kfusion
