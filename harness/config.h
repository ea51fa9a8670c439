// Run configuration from YAML files and --param arguments. A config may name the run's set,
// backend, dataset, frame count and warm-up, and holds `params:`, a map whose nested maps flatten
// to dotted keys ({volume: {resolution: 128}} is volume.resolution) and whose sequences become
// comma lists ([10, 5, 4] is "10,5,4"). Parameters are only collected here, with where they came
// from; they are validated when applied to the set's ParamSet, so their errors name the file and
// line too.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "common/params.h"

namespace slamperf {

// One key=value, and where it was written ("configs/a.yaml:12", "--param").
struct ParamAssignment {
  std::string key;
  std::string value;
  std::string where;
};

struct ConfigFile {
  std::string path;
  std::optional<std::string> set, backend, dataset;
  std::optional<size_t> frames, warmup;
  std::vector<ParamAssignment> params;  // in file order
};

// Reads and checks a config's structure. Any unknown top-level key, a value of the wrong kind, or a
// YAML syntax error throws slamperf::Error naming "file:line" (1-based); a file that cannot be read
// (missing, a directory, unreadable) throws naming it with the system's reason.
ConfigFile loadConfigFile(const std::string& path);
// The same from text (`path` only names it in errors).
ConfigFile parseConfigText(const std::string& text, const std::string& path);

// "key=value" as given to --param; throws Error if there is no '=' or no key.
ParamAssignment parseParamArgument(const std::string& argument);

// A whole number >= min written as text (a frame count); `what` names it in the error.
size_t parseCount(const std::string& text, const std::string& what, size_t min);

// Sets each assignment in order; the first bad one throws Error naming its origin and key.
void applyParams(ParamSet& params, const std::vector<ParamAssignment>& assignments);

}  // namespace slamperf
