// What the profiler records per frame, the frames.csv it appends to, and the timing statistics
// computed from the records. Kernel sets describe themselves with a KernelSetLayout (part of
// their descriptor, kernel_set.h), so none of this code knows a set's kernels by name.
#pragma once

#include <cstddef>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "stats.h"

namespace slamperf {

// A set's own per-frame value, a column of frames.csv after the common ones. Flags are also
// counted in summary.json's "frames" (kfusion's integrated and rendered frames).
struct ColumnSpec {
  enum Kind { flag, count, real };
  std::string name;  // with its unit, as frames.csv's header shows it: "residual_m"
  Kind kind;
};

struct KernelSetLayout {
  std::string set;
  std::vector<std::string> kernels;
  std::vector<int> kernelStage;  // per kernel, an index into stages
  std::vector<std::string> stages;
  std::vector<bool> inComputation;  // per stage: counts towards computation time (rendering does not)
  std::vector<ColumnSpec> columns;
};

// A layout from a set's kernel and stage tables (name and stage per kernel, stage names); every
// stage counts towards the computation but `notComputed`.
template <class Kernels, class Stages>
KernelSetLayout makeLayout(const std::string& set, const Kernels& kernels, const Stages& stages,
                           std::vector<int> notComputed, std::vector<ColumnSpec> columns) {
  KernelSetLayout layout;
  layout.set = set;
  for (const auto& k : kernels) {
    layout.kernels.push_back(k.name);
    layout.kernelStage.push_back(int(k.stage));
  }
  for (const char* s : stages) layout.stages.push_back(s);
  layout.inComputation.assign(layout.stages.size(), true);
  for (int s : notComputed) layout.inComputation[size_t(s)] = false;
  layout.columns = std::move(columns);
  return layout;
}

struct FrameRecord {
  size_t frame = 0;
  double timestamp = 0;  // the dataset's, seconds
  bool warmup = false;
  std::vector<double> kernelMs;  // per kernel, summed over its calls in this frame
  std::vector<int> kernelCalls;
  double readMs = 0;      // reading (or rendering, for synthetic data) the input frame
  double hostWallMs = 0;  // processing the frame, including the wait for the device to finish
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // the sensor to the world (kfusion: the volume)
  bool tracked = false;
  bool trackingAttempted = false;  // not in frames.csv: it decides whether tracking failed overall
  std::vector<double> columns;     // the layout's columns
};

// Per stage: the summed time of its kernels in this frame, and whether any of them ran.
std::vector<double> stageMs(const KernelSetLayout& layout, const FrameRecord& record);
std::vector<bool> stageRan(const KernelSetLayout& layout, const FrameRecord& record);
double computationMs(const KernelSetLayout& layout, const FrameRecord& record);

// frames.csv: a header, then one row per frame, flushed as each is appended so that an interrupted
// run keeps every finished frame. Throws Error when the file cannot be written.
class FramesCsv {
 public:
  FramesCsv(const std::string& path, KernelSetLayout layout);
  void append(const FrameRecord& record);
  static std::string header(const KernelSetLayout& layout);
  static std::string row(const KernelSetLayout& layout, const FrameRecord& record);

 private:
  std::string path_;
  KernelSetLayout layout_;
  std::ofstream out_;
};

struct TimedItem {
  std::string name;
  long long calls = 0;
  SampleStats ms;  // over the frames in which it ran, per frame
};

struct TimingSummary {
  size_t frames = 0;
  std::vector<TimedItem> kernels, stages;
  SampleStats computation, hostWall, read;
};

// Statistics over the records whose warmup flag equals `warmup`.
TimingSummary summarizeTiming(const KernelSetLayout& layout, const std::vector<FrameRecord>& records,
                              bool warmup);

}  // namespace slamperf
