// camera.txt: a dataset folder's intrinsics, one line `fx fy cx cy`.
#include <fmt/format.h>

#include <optional>

#include "datasets/dataset.h"
#include "datasets/list_file.h"

namespace slamperf {

Intrinsics readCameraFile(const std::string& path) {
  std::optional<Intrinsics> camera;
  size_t cameraLine = 0;
  forEachDataLine(path, [&](const std::vector<std::string_view>& fields, size_t line) {
    if (camera) {
      throw Error(
          fmt::format("{}:{}: a second camera line (line {} was the first); the file holds one line "
                      "'fx fy cx cy'",
                      path, line, cameraLine));
    }
    double k[4] = {};
    const bool numbers = fields.size() == 4 && parseNumber(fields[0], k[0]) && parseNumber(fields[1], k[1]) &&
                         parseNumber(fields[2], k[2]) && parseNumber(fields[3], k[3]);
    if (!numbers) throw malformedLine(path, line, "'fx fy cx cy'", fields);
    if (k[0] <= 0 || k[1] <= 0) {
      throw Error(
          fmt::format("{}:{}: focal lengths must be positive, found fx {} fy {}", path, line, k[0], k[1]));
    }
    camera = Intrinsics{float(k[0]), float(k[1]), float(k[2]), float(k[3])};
    cameraLine = line;
  });
  if (!camera) throw Error(fmt::format("{}: holds no camera line; expected one line 'fx fy cx cy'", path));
  return *camera;
}

}  // namespace slamperf
