// camera.txt: a dataset folder's camera, one line `fx fy cx cy [k1 k2 p1 p2 k3]`.
#include <fmt/format.h>

#include <optional>

#include "datasets/dataset.h"
#include "datasets/list_file.h"

namespace slamperf {

CameraFile readCameraFile(const std::string& path) {
  const char* expected = "'fx fy cx cy [k1 k2 p1 p2 k3]'";
  std::optional<CameraFile> camera;
  size_t cameraLine = 0;
  forEachDataLine(path, [&](const std::vector<std::string_view>& fields, size_t line) {
    if (camera) {
      throw Error(fmt::format("{}:{}: a second camera line (line {} was the first); the file holds one line {}",
                              path, line, cameraLine, expected));
    }
    double k[9] = {};
    bool numbers = fields.size() == 4 || fields.size() == 9;
    for (size_t i = 0; numbers && i < fields.size(); ++i) numbers = parseNumber(fields[i], k[i]);
    if (!numbers) throw malformedLine(path, line, expected, fields);
    if (k[0] <= 0 || k[1] <= 0) {
      throw Error(
          fmt::format("{}:{}: focal lengths must be positive, found fx {} fy {}", path, line, k[0], k[1]));
    }
    camera = CameraFile{{float(k[0]), float(k[1]), float(k[2]), float(k[3])}, {k[4], k[5], k[6], k[7], k[8]}};
    cameraLine = line;
  });
  if (!camera) throw Error(fmt::format("{}: holds no camera line; expected one line {}", path, expected));
  return *camera;
}

}  // namespace slamperf
