#include "datasets/undistort.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace slamperf {

void LensDistortion::distort(double x, double y, double& xd, double& yd) const {
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
}

std::string LensDistortion::text() const {
  return fmt::format("k1 {} k2 {} p1 {} p2 {} k3 {}", k1, k2, p1, p2, k3);
}

UndistortMap::UndistortMap(uint2 size, const Intrinsics& camera, const LensDistortion& distortion)
    : size_(size), source_(size_t(size.x) * size.y) {
  for (unsigned v = 0; v < size.y; ++v) {
    for (unsigned u = 0; u < size.x; ++u) {
      double xd = 0, yd = 0;
      distortion.distort((u - camera.cx) / double(camera.fx), (v - camera.cy) / double(camera.fy), xd, yd);
      source_[size_t(v) * size.x + u] = {float(camera.fx * xd + camera.cx), float(camera.fy * yd + camera.cy)};
    }
  }
}

void UndistortMap::remapColour(const std::vector<uint8_t>& recorded, std::vector<uint8_t>& corrected) const {
  corrected.assign(source_.size() * 3, 0);
  for (size_t i = 0; i < source_.size(); ++i) {
    const float2 p = source_[i];
    if (!inside(p)) continue;
    // The right and lower neighbours stay in the image on its last column and row (weight 0 there).
    const unsigned u0 = unsigned(p.x), v0 = unsigned(p.y);
    const unsigned u1 = std::min(u0 + 1, size_.x - 1), v1 = std::min(v0 + 1, size_.y - 1);
    const float a = p.x - float(u0), b = p.y - float(v0);
    const size_t p00 = (size_t(v0) * size_.x + u0) * 3, p10 = (size_t(v0) * size_.x + u1) * 3,
                 p01 = (size_t(v1) * size_.x + u0) * 3, p11 = (size_t(v1) * size_.x + u1) * 3;
    for (size_t c = 0; c < 3; ++c) {
      const float top = (1 - a) * recorded[p00 + c] + a * recorded[p10 + c];
      const float bottom = (1 - a) * recorded[p01 + c] + a * recorded[p11 + c];
      corrected[i * 3 + c] = uint8_t(std::lround(std::min((1 - b) * top + b * bottom, 255.0f)));
    }
  }
}

void UndistortMap::remapDepth(const std::vector<uint16_t>& recorded, std::vector<uint16_t>& corrected) const {
  corrected.assign(source_.size(), 0);
  for (size_t i = 0; i < source_.size(); ++i) {
    const float2 p = source_[i];
    if (inside(p)) corrected[i] = recorded[size_t(std::lround(p.y)) * size_.x + size_t(std::lround(p.x))];
  }
}

}  // namespace slamperf
