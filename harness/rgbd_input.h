// The input side of a set that reads an RGB-D stream: opens the dataset, settles the camera
// (a set's `camera` parameter over the dataset's intrinsics), says on the console which camera is
// in use, where it came from and whether the images' lens distortion was corrected, and reads
// frames checked against the first frame's size. Every RGB-D set's SetRun (kernel_set.h) reads
// through one, so they report their input alike.
#pragma once

#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "datasets/dataset.h"
#include "kernel_set.h"

namespace slamperf {

// The dataset defaults of the sets that track on colour (dnaslam, and its peer opencv_rgbd):
// frames corrected for lens distortion and stamped at their colour images' times, so that these
// sets read the same frames.
const std::vector<DatasetOption>& colourTrackingDatasetDefaults();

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
