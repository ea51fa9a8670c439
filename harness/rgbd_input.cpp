#include "rgbd_input.h"

#include <ostream>

#include <fmt/format.h>

#include "report.h"

namespace slamperf {

const std::vector<DatasetOption>& colourTrackingDatasetDefaults() {
  static const std::vector<DatasetOption> defaults = {{"undistort", "yes"}, {"time", "colour"}};
  return defaults;
}

RgbdInput::RgbdInput(const std::string& spec, const std::optional<Intrinsics>& cameraParam, RunReport& report,
                     std::ostream* console)
    : dataset_(openRgbdDataset(spec)) {
  report.datasetDescription = dataset_->description();
  report.datasetFrames = dataset_->frameCount();
  size_ = dataset_->depthSize();
  report.inputSize = size_;
  const std::optional<Intrinsics> camera = cameraParam ? cameraParam : dataset_->intrinsics();
  if (!camera)
    throw Error(fmt::format(
        "dataset '{}' has no camera intrinsics: set camera=fx,fy,cx,cy (with --param or in a config's params)",
        spec));
  camera_ = *camera;
  report.camera = camera;
  report.cameraSource = cameraParam ? "parameter camera" : dataset_->intrinsicsSource();
  if (const std::string corrected = dataset_->distortionCorrection(); !corrected.empty())
    report.cameraSource += "; " + corrected;
  if (console)
    *console << fmt::format("camera: fx {} fy {} cx {} cy {} ({})\n", camera_.fx, camera_.fy, camera_.cx,
                            camera_.cy, report.cameraSource)
             << std::flush;
}

std::optional<InputFrame> RgbdInput::read() {
  if (!dataset_->next(frame_)) return std::nullopt;
  const size_t expected = size_t(size_.x) * size_.y;
  if (frame_.depthSize.x != size_.x || frame_.depthSize.y != size_.y || frame_.depthMm.size() != expected)
    throw Error(fmt::format("frame {} (t = {:.6f}): depth image is {}x{}, expected {}x{} as the dataset's first",
                            frame_.index, frame_.timestamp, frame_.depthSize.x, frame_.depthSize.y, size_.x,
                            size_.y));
  InputFrame input;
  input.timestamp = frame_.timestamp;
  if (frame_.hasGroundTruth) input.groundTruth = frame_.groundTruth;
  return input;
}

}  // namespace slamperf
