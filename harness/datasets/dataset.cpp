#include "datasets/dataset.h"

#include <fmt/format.h>

#include "common/error.h"

namespace slamperf {

const std::vector<DatasetKind>& datasetKinds() {
  static const std::vector<DatasetKind> kinds = [] {
    return std::vector<DatasetKind>{
        {"rgbd",
         "RGB-D stream: depth (mm) and colour frames",
         {fmt::format("synthetic:<scene>[,frames=N,noise=none|kinect|tof,seed=S,width=W,height=H]  built in, exact "
                      "ground truth; scenes: {}",
                      fmt::join(syntheticSceneNames(), ", ")),
          "tum:<dir>   TUM RGB-D layout (rgb.txt, depth.txt, groundtruth.txt), also ICL-NUIM's TUM release",
          "raw:<file>  SLAMBench .raw (no intrinsics: set camera=fx,fy,cx,cy)"}},
    };
  }();
  return kinds;
}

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
