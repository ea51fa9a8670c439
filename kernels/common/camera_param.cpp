#include "common/camera_param.h"

namespace slamperf {
namespace {

// A zero or negative focal length projects every point onto one pixel or mirrors the image: the
// run would go ahead and report an accuracy that means nothing.
std::string positiveFocalLengths(const std::vector<double>& camera) {
  if (camera.size() == 4 && !(camera[0] > 0 && camera[1] > 0))
    return "the focal lengths fx and fy (the first two numbers) must be above 0";
  return "";
}

}  // namespace

ParamSpec cameraParamSpec() {
  return {"camera", ParamType::reals, "", -100000, 100000,
          "fx,fy,cx,cy of the input image; empty: from the dataset", {}, {0, 4}, positiveFocalLengths};
}

std::optional<Intrinsics> cameraParam(const ParamSet& params) {
  const std::vector<double> c = params.reals("camera");
  if (c.size() != 4) return std::nullopt;
  return Intrinsics{float(c[0]), float(c[1]), float(c[2]), float(c[3])};
}

}  // namespace slamperf
