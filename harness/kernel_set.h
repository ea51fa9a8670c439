// A kernel set as the harness sees it: the descriptor every set declares once (sets/<set>.cpp),
// from which the run driver, frames.csv and summary.json, `report`, `list` and the progress line
// work without knowing any set by name.
//
// A descriptor gives
//   - its name, a one-line description and its layout: kernels in pipeline order with their
//     stages, which stages count towards the computation time, and the set's own per-frame
//     columns (flags such as kfusion's `integrated` are counted in summary.json);
//   - its parameters (ParamSpecs, checked before anything runs; conditions across several of them
//     in checkParams, also before), the dataset kind it reads (datasets/dataset.h's kinds:
//     "rgbd", ...) and the dataset options it reads by default (a spec's own options win);
//   - `start`, which opens the dataset, makes the backend's kernels through the backend registry
//     (backends/registry.h) and builds the pipeline: a SetRun that the driver then asks, frame by
//     frame, to read and to process.
// Adding a set is a new sets/<set>.cpp and one line in sets/sets.cpp; no harness file changes.
#pragma once

#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/device.h"
#include "common/params.h"
#include "datasets/dataset.h"
#include "metrics.h"
#include "profile.h"
#include "trajectory.h"

namespace slamperf {

struct RunReport;

// The frame a SetRun has read, as the driver records it.
struct InputFrame {
  double timestamp = 0;  // the dataset's, seconds
  std::optional<Eigen::Isometry3d> groundTruth;
};

// What a set's pipeline says of one frame. `columns` follow the layout's columns.
struct FrameOutcome {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // the sensor's estimate, sensor to world
  bool tracked = false;            // the estimate was accepted (the first frame: by definition)
  bool trackingAttempted = false;  // tracking ran on this frame (after the first; at the set's rate)
  bool rendered = false;           // render images are new (written with --renders)
  std::vector<double> columns;
};

// A render image of the last rendered frame, for --renders (RGBA, 8 bits a channel).
struct RenderImage {
  std::string name;
  const DeviceImage<uchar4>* image;
};

// One run of a set: its dataset, its backend's kernels and its pipeline, made by the descriptor's
// start. The driver times read() as the frame's read time, and process() as its host wall time.
class SetRun {
 public:
  virtual ~SetRun() = default;
  // Reads the next input frame; nullopt at the end. Throws Error on bad data.
  virtual std::optional<InputFrame> read() = 0;
  // Runs the pipeline on the frame read last; every kernel is timed into timer().
  virtual FrameOutcome process() = 0;
  virtual KernelTimer& timer() = 0;
  // The dataset's whole ground truth (empty when it has none).
  virtual const Trajectory& groundTruth() const = 0;
  virtual std::vector<RenderImage> renders() const { return {}; }
  // Writes the set's own results into the run folder `dir` at the end of the run, after the last
  // frame (pfslam: its map); nothing by default. Throws Error naming the file that failed.
  virtual void writeResults(const std::string& dir) const { (void)dir; }
};

// What start() is given. It fills the report's dataset, input, camera and device fields as it
// learns them, so that a run failing half-way through set-up still says how far it got.
struct SetRunContext {
  const ParamSet& params;  // the set's and the backends' parameters, checked
  std::string backend, dataset;
  TimingMode timing;
  RunReport& report;
  std::ostream* console;  // null when quiet
};

struct KernelSetDescriptor {
  std::string name, description;
  KernelSetLayout layout;
  std::function<std::vector<ParamSpec>()> params;
  // Optional: conditions across the set's parameters that no single ParamSpec can state (one list
  // as long as another); throws Error naming them, before the run folder is touched.
  std::function<void(const ParamSet&)> checkParams;
  std::string datasetKind;  // the kind of dataset it reads (datasets/dataset.h)
  std::string defaultDataset = "synthetic:room";  // what a run without --dataset (or a config's) reads
  // How the accuracy aligns the estimate onto ground truth: planar for a set whose poses move in a
  // plane (metrics.h).
  TrajectoryAlignment trajectoryAlignment = TrajectoryAlignment::rigid;
  // Options added to every dataset spec of its runs that does not set them itself, where the
  // spec's scheme takes them (withDefaultOptions), e.g. undistort=yes for tum: but not for raw:.
  std::vector<DatasetOption> datasetDefaults;
  std::function<std::unique_ptr<SetRun>(const SetRunContext&)> start;
  // Empty for slamperf's sets, which run on the registry's backends. A peer's set (a program in
  // bench/ wrapping another library, added with addKernelSet) names the one backend it runs on,
  // e.g. "opencv", and takes no backend parameters.
  std::string ownBackend;
};

// Every set of this build (sets/sets.cpp), in the order `list` shows them, then those added.
const std::vector<KernelSetDescriptor>& kernelSets();
// Adds a set to this program's, before its first command (a peer program's own set).
void addKernelSet(KernelSetDescriptor set);
// The set named `name`; throws Error listing the known sets.
const KernelSetDescriptor& kernelSet(const std::string& name);

}  // namespace slamperf
