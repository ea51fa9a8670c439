// The particle filter's parameters: declared once (paramSpecs) and read into a plain struct
// (fromParams). Defaults: 1000 particles and 180 beams as the CUDA particle-filter paper's runs,
// motion noise for odometry good to about 5%, a likelihood field on a 5 cm grid.
#pragma once

#include <cstdint>
#include <vector>

#include "common/params.h"
#include "pfslam/map.h"

namespace slamperf::pfslam {

enum class MapUpload { region, whole };

struct Params {
  int particles;
  uint32_t seed;           // Philox's key (its low word; the high word is 0)
  int beams;               // beams of a scan used, evenly subsampled (0 or more than the scan has: all)
  // Motion noise: sigmaXY = translationNoise |d| + translationFloor,
  // sigmaYaw = rotationNoise |dyaw| + rotationPerMetre |d| + rotationFloor (d: the increment, m).
  float translationNoise, translationFloor;  // fraction of the distance, m
  float rotationNoise, rotationPerMetre, rotationFloor;  // fraction of the turn, rad per m, rad
  float resampleThreshold;  // resample when the effective sample size is below this fraction of N
  float resolution;         // m per cell
  float mapSize;            // m: the square grid's side, the first pose at its centre
  MapUpload upload;
  float rangeMin;           // m: shorter readings are dropped
  float rangeMax;           // m: readings at or beyond it (or the laser's maximum) are no hit (0: the laser's)
  PfMapModel model;         // log odds, score model; freeRange is range.free
};

std::vector<ParamSpec> paramSpecs();
Params fromParams(const ParamSet& params);
// The conditions across parameters (the descriptor's checkParams): range.max, when set, above
// range.min; map.occupied_threshold between map.log_odds_min and map.log_odds_max, else no cell
// could ever be occupied (or every one would be). Throws Error naming the parameters.
void checkParams(const ParamSet& params);

}  // namespace slamperf::pfslam
