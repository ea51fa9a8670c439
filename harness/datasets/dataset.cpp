#include "datasets/dataset.h"

#include <fmt/format.h>

#include "common/error.h"

namespace slamperf {

std::unique_ptr<RgbdDataset> openRgbdDataset(const std::string& spec) {
  const size_t colon = spec.find(':');
  const std::string scheme = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (scheme == "synthetic") return openSyntheticDataset(rest);  // bare "synthetic" is the room
  std::string scenes;
  for (const std::string& name : syntheticSceneNames()) scenes += (scenes.empty() ? "" : "|") + name;
  const std::string valid =
      fmt::format("valid: synthetic:<{}>[,key=value...], tum:<dir>, raw:<file>", scenes);
  if (scheme == "tum" || scheme == "raw") {
    if (rest.empty()) {
      throw Error(
          fmt::format("dataset '{}' names no {}; {}", spec, scheme == "tum" ? "directory" : "file", valid));
    }
    return scheme == "tum" ? openTumDataset(rest) : openRawDataset(rest);
  }
  throw Error(fmt::format("unknown dataset '{}'; {}", spec, valid));
}

}  // namespace slamperf
