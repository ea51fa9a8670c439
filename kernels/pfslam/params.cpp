#include "pfslam/params.h"

#include <fmt/format.h>

#include <string>

#include "common/error.h"

namespace slamperf::pfslam {

std::vector<ParamSpec> paramSpecs() {
  using T = ParamType;
  return {
      {"particles", T::integer, "1000", 1, 1e6, "particles of the filter"},
      {"seed", T::integer, "1", 0, 2147483647, "the key of the filter's random draws (Philox)"},
      {"beams", T::integer, "180", 0, 100000,
       "beams of each scan used, evenly subsampled (0, or more than a scan has: all of them)"},
      {"motion.translation", T::real, "0.05", 0, 10,
       "translation noise (sigma, m) per metre of the odometry increment"},
      {"motion.translation_min", T::real, "0.005", 0, 10, "translation noise floor (sigma, m) every cycle"},
      {"motion.rotation", T::real, "0.05", 0, 10, "rotation noise (sigma, rad) per radian of the odometry turn"},
      {"motion.rotation_per_m", T::real, "0.05", 0, 10,
       "rotation noise (sigma, rad) per metre of the odometry increment"},
      {"motion.rotation_min", T::real, "0.002", 0, 10, "rotation noise floor (sigma, rad) every cycle"},
      {"score", T::choice, "likelihood", 0, 0,
       "scan score: count (occupied cells hit by endpoints, as the paper) or likelihood (a likelihood field)",
       {"count", "likelihood"}},
      {"score.gain", T::real, "1", 1e-6, 1e6, "factor of every beam's score (count: the score of a hit)"},
      {"likelihood.sigma", T::real, "0.1", 1e-4, 10, "likelihood field: the endpoint's noise (m)"},
      {"likelihood.z_hit", T::real, "0.9", 0, 1, "likelihood field: weight of the Gaussian about the nearest wall"},
      {"likelihood.z_rand", T::real, "0.1", 1e-6, 1, "likelihood field: weight of a random reading (above 0)"},
      {"likelihood.max_distance", T::real, "0.5", 0, 10,
       "likelihood field: distances to the nearest occupied cell are capped here (m)"},
      {"map.log_odds_occupied", T::real, "0.85", 0, 100, "log odds added to a cell a beam ends in"},
      {"map.log_odds_free", T::real, "-0.4", -100, 0, "log odds added to a cell a beam passes through"},
      {"map.log_odds_min", T::real, "-5", -1000, 0, "log odds are clamped to at least this"},
      {"map.log_odds_max", T::real, "5", 0, 1000, "log odds are clamped to at most this"},
      {"map.occupied_threshold", T::real, "0.5", -1000, 1000, "a cell is occupied when its log odds exceed this"},
      {"resample.threshold", T::real, "0.5", 0, 1,
       "resample when the effective sample size is below this fraction of the particles (1: whenever the weights differ)"},
      {"map.resolution", T::real, "0.05", 0.005, 10, "grid cell side (m)"},
      {"map.size", T::real, "80", 1, 10000, "the square grid's side (m); the first pose is at its centre"},
      {"map.upload", T::choice, "region", 0, 0,
       "what of the score map goes to the backend each cycle: region (the changed box) or whole (all of it)",
       {"region", "whole"}},
      {"range.min", T::real, "0.05", 0, 1000, "shorter readings are dropped (m)"},
      {"range.max", T::real, "0", 0, 1000,
       "readings at or beyond this are no hit (m; 0: the laser's maximum; the smaller of the two applies)"},
      {"range.free", T::real, "10", 0, 1000, "a beam without a hit marks cells free up to this range (m)"},
  };
}

Params fromParams(const ParamSet& p) {
  Params d;
  d.particles = p.integer("particles");
  d.seed = uint32_t(p.integer("seed"));
  d.beams = p.integer("beams");
  d.translationNoise = float(p.real("motion.translation"));
  d.translationFloor = float(p.real("motion.translation_min"));
  d.rotationNoise = float(p.real("motion.rotation"));
  d.rotationPerMetre = float(p.real("motion.rotation_per_m"));
  d.rotationFloor = float(p.real("motion.rotation_min"));
  d.resampleThreshold = float(p.real("resample.threshold"));
  d.resolution = float(p.real("map.resolution"));
  d.mapSize = float(p.real("map.size"));
  d.upload = p.choice("map.upload") == "whole" ? MapUpload::whole : MapUpload::region;
  d.rangeMin = float(p.real("range.min"));
  d.rangeMax = float(p.real("range.max"));
  PfMapModel& m = d.model;
  m.logOddsOccupied = float(p.real("map.log_odds_occupied"));
  m.logOddsFree = float(p.real("map.log_odds_free"));
  m.logOddsMin = float(p.real("map.log_odds_min"));
  m.logOddsMax = float(p.real("map.log_odds_max"));
  m.occupiedThreshold = float(p.real("map.occupied_threshold"));
  m.freeRange = float(p.real("range.free"));
  m.score = p.choice("score") == "count" ? PfScoreModel::count : PfScoreModel::likelihood;
  m.gain = float(p.real("score.gain"));
  m.sigma = float(p.real("likelihood.sigma"));
  m.zHit = float(p.real("likelihood.z_hit"));
  m.zRand = float(p.real("likelihood.z_rand"));
  m.maxDistance = float(p.real("likelihood.max_distance"));
  return d;
}

void checkParams(const ParamSet& p) {
  const double rangeMin = p.real("range.min"), rangeMax = p.real("range.max");
  if (rangeMax > 0 && !(rangeMax > rangeMin))
    throw Error(fmt::format("parameters 'range.max' = {} and 'range.min' = {}: range.max (when not 0) must be above "
                            "range.min, or no reading is kept",
                            rangeMax, rangeMin));
  const double low = p.real("map.log_odds_min"), high = p.real("map.log_odds_max"),
               threshold = p.real("map.occupied_threshold");
  if (!(low < threshold && threshold < high))
    throw Error(fmt::format("parameters 'map.occupied_threshold' = {}, 'map.log_odds_min' = {} and "
                            "'map.log_odds_max' = {}: the threshold must lie between the two bounds, or the map's "
                            "cells could never change between free and occupied",
                            threshold, low, high));
}

}  // namespace slamperf::pfslam
