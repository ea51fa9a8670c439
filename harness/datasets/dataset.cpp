#include "datasets/dataset.h"

#include <fmt/format.h>

#include <algorithm>

#include "common/error.h"
#include "datasets/laser.h"

namespace slamperf {

const std::vector<DatasetKind>& datasetKinds() {
  static const std::vector<DatasetKind> kinds = [] {
    return std::vector<DatasetKind>{
        {"rgbd",
         "RGB-D stream: depth (mm) and colour frames",
         {fmt::format("synthetic:<scene>[,frames=N,noise=none|kinect|tof,seed=S,width=W,height=H]  built in, exact "
                      "ground truth; scenes: {}",
                      fmt::join(syntheticSceneNames(), ", ")),
          "tum:<dir>[,undistort=yes|no,time=depth|colour]   TUM RGB-D layout (rgb.txt, depth.txt, groundtruth.txt), "
          "also ICL-NUIM's TUM release",
          "raw:<file>  SLAMBench .raw (no intrinsics: set camera=fx,fy,cx,cy)"}},
        {"laser",
         "2D laser scans with odometry poses",
         {"carmen:<file>[,odometry_noise=F,seed=S]  CARMEN log (FLASER or ROBOTLASER1 lines), plain or gzip; "
          "its corrected poses are the reference, odometry rebuilt from them with seeded noise",
          fmt::format("synthetic:<world>[,scans=N,seed=S,range_noise=M,odometry_noise=F]  built in, a closed loop, "
                      "181-beam laser, exact ground truth; worlds: {}",
                      fmt::join(syntheticLaserWorldNames(), ", "))}},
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
      fmt::format("valid: synthetic:<{}>[,key=value...], tum:<dir>[,key=value...], raw:<file>", scenes);
  if (scheme == "tum" || scheme == "raw") {
    if (rest.empty()) {
      throw Error(
          fmt::format("dataset '{}' names no {}; {}", spec, scheme == "tum" ? "directory" : "file", valid));
    }
    return scheme == "tum" ? openTumDataset(rest) : openRawDataset(rest);
  }
  throw Error(fmt::format("unknown dataset '{}'; {}", spec, valid));
}

std::vector<DatasetOption> splitTrailingOptions(const std::string& text, std::string& head) {
  std::vector<DatasetOption> options;
  size_t end = text.size();  // the head is text[0, end)
  while (end > 0) {
    const size_t comma = text.rfind(',', end - 1);
    if (comma == std::string::npos) break;
    const std::string part = text.substr(comma + 1, end - comma - 1);
    const size_t equals = part.find('=');
    if (equals == std::string::npos) break;
    options.insert(options.begin(), {part.substr(0, equals), part.substr(equals + 1)});
    end = comma;
  }
  head = text.substr(0, end);
  return options;
}

std::vector<std::string> datasetOptionKeys(const std::string& scheme) {
  if (scheme == "synthetic") {
    std::vector<std::string> keys = syntheticOptionKeys();
    for (const std::string& key : syntheticLaserOptionKeys()) {
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
    }
    return keys;
  }
  if (scheme == "tum") return tumOptionKeys();
  if (scheme == "carmen") return carmenOptionKeys();
  return {};
}

std::string withDefaultOptions(const std::string& spec, const std::vector<DatasetOption>& defaults) {
  const size_t colon = spec.find(':');
  const std::vector<std::string> takes = datasetOptionKeys(spec.substr(0, colon));
  std::string head;
  std::vector<std::string> set;  // the keys the spec sets, then those added
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  for (const DatasetOption& option : splitTrailingOptions(rest, head)) set.push_back(option.key);
  std::string out = colon == std::string::npos ? spec + ":" : spec;  // "synthetic" alone -> "synthetic:,..."
  bool added = false;
  for (const DatasetOption& option : defaults) {
    const bool taken = std::find(takes.begin(), takes.end(), option.key) != takes.end();
    if (!taken || std::find(set.begin(), set.end(), option.key) != set.end()) continue;
    out += fmt::format(",{}={}", option.key, option.value);
    set.push_back(option.key);
    added = true;
  }
  return added ? out : spec;
}

}  // namespace slamperf
