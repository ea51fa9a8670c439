// The `camera` parameter every set that reads images takes: fx,fy,cx,cy of the input image,
// overriding the dataset's intrinsics; empty for the dataset's. One spec, so every set says and
// checks it alike (focal lengths above zero).
#pragma once

#include <optional>

#include "common/params.h"
#include "common/types.h"

namespace slamperf {

ParamSpec cameraParamSpec();
// The override, or nothing when the parameter is empty.
std::optional<Intrinsics> cameraParam(const ParamSet& params);

}  // namespace slamperf
