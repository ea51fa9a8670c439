// The input side of a set that reads an RGB-D stream: opens the dataset, settles the camera
// (a set's `camera` parameter over the dataset's intrinsics), says on the console which camera is
// in use and where it came from, and reads frames checked against the first frame's size. Every
// RGB-D set's SetRun (kernel_set.h) reads through one, so they report their input alike.
#pragma once

#include <iosfwd>
#include <memory>
#include <optional>
#include <string>

#include "datasets/dataset.h"
#include "kernel_set.h"

namespace slamperf {

class RgbdInput {
 public:
  // Fills the report's dataset, input-size and camera fields; throws Error when the dataset cannot
  // be opened or there is no camera (naming the `camera` parameter to set).
  RgbdInput(const std::string& spec, const std::optional<Intrinsics>& cameraParam, RunReport& report,
            std::ostream* console);

  uint2 size() const { return size_; }
  const Intrinsics& camera() const { return camera_; }
  // Reads the next frame; nullopt at the end. A frame of another size than the first is an Error.
  std::optional<InputFrame> read();
  const RgbdFrame& frame() const { return frame_; }
  const Trajectory& groundTruth() const { return dataset_->groundTruth(); }

 private:
  std::unique_ptr<RgbdDataset> dataset_;
  uint2 size_{0, 0};
  Intrinsics camera_{};
  RgbdFrame frame_;
};

}  // namespace slamperf
