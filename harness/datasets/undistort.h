// Lens distortion (OpenCV's Brown-Conrady model: radial k1 k2 k3, tangential p1 p2) and the remap
// that corrects it: each pixel of the corrected image is the pinhole camera's with the same
// intrinsics, and its value is read where the lens put that ray in the recorded image.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/types.h"

namespace slamperf {

struct LensDistortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;

  bool isZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
  // The forward model: where the normalised ray (x, y, 1) lands, in normalised coordinates, in the
  // recorded image. With r^2 = x^2 + y^2 and radial = 1 + k1 r^2 + k2 r^4 + k3 r^6:
  //   xd = x radial + 2 p1 x y + p2 (r^2 + 2 x^2),   yd = y radial + p1 (r^2 + 2 y^2) + 2 p2 x y.
  void distort(double x, double y, double& xd, double& yd) const;
  // "k1 0.2624 k2 -0.9531 p1 -0.0054 p2 0.0026 k3 1.1633"
  std::string text() const;
};

// Made once per dataset: for every pixel of the corrected image, its position in the recorded one.
class UndistortMap {
 public:
  UndistortMap(uint2 size, const Intrinsics& camera, const LensDistortion& distortion);

  uint2 size() const { return size_; }
  // Where pixel (u, v) of the corrected image lies in the recorded image (pixel centres at integer
  // coordinates).
  float2 source(unsigned u, unsigned v) const { return source_[size_t(v) * size_.x + u]; }

  // Both images are size() and the output is resized to it. A pixel whose source lies outside the
  // recorded image ([0, w-1] x [0, h-1]) is 0 (no depth, black).
  // Colour (interleaved RGB): bilinear between the four pixels around the source.
  void remapColour(const std::vector<uint8_t>& recorded, std::vector<uint8_t>& corrected) const;
  // Depth: the nearest pixel's value, never a blend, so that no depth between two surfaces is made
  // up across an edge and 0 (no reading) stays 0.
  void remapDepth(const std::vector<uint16_t>& recorded, std::vector<uint16_t>& corrected) const;

 private:
  bool inside(float2 p) const {
    return p.x >= 0 && p.y >= 0 && p.x <= float(size_.x - 1) && p.y <= float(size_.y - 1);
  }

  uint2 size_;
  std::vector<float2> source_;  // row-major, size_.x * size_.y
};

}  // namespace slamperf
