#include "run.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <ostream>

#include <fmt/format.h>

#include "config.h"
#include "datasets/dataset.h"
#include "host_memory.h"
#include "memory_fit.h"
#include "image_io.h"
#include "interrupt.h"
#include "kfusion/pipeline.h"
#include "machine.h"
#include "profile.h"
#include "registry.h"
#include "report.h"
#include "run_folder.h"

namespace slamperf {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

template <class T, class F>
T lastSetting(const std::string& given, const std::vector<ConfigFile>& configs, F field, T fallback) {
  if (!given.empty()) return given;
  for (auto c = configs.rbegin(); c != configs.rend(); ++c)
    if ((*c).*field) return *((*c).*field);
  return fallback;
}

template <class F>
std::optional<size_t> lastCount(const std::optional<size_t>& given, const std::vector<ConfigFile>& configs,
                                F field) {
  if (given) return given;
  for (auto c = configs.rbegin(); c != configs.rend(); ++c)
    if ((*c).*field) return (*c).*field;
  return std::nullopt;
}

void checkBackend(const std::string& name) {
  std::vector<std::string> names;
  for (const auto& b : listBackends()) {
    if (b.name != name) {
      names.push_back(b.name);
      continue;
    }
    if (!b.available) throw Error(fmt::format("backend '{}' is unavailable: {}", name, b.detail));
    return;
  }
  throw Error(fmt::format("unknown backend '{}' (known: {})", name, fmt::join(names, ", ")));
}

}  // namespace

std::vector<std::string> knownSets() { return {"kfusion"}; }

ParamSet setParams(const std::string& set) {
  if (set != "kfusion")
    throw Error(fmt::format("unknown kernel set '{}' (known: {})", set, fmt::join(knownSets(), ", ")));
  std::vector<ParamSpec> specs = kfusion::paramSpecs();
  for (auto& spec : backendParamSpecs()) specs.push_back(std::move(spec));
  return ParamSet(std::move(specs));
}

ResolvedRun resolveRun(const RunOptions& options) {
  std::vector<ConfigFile> configs;
  for (const auto& path : options.configs) configs.push_back(loadConfigFile(path));
  const std::string set = lastSetting(options.set, configs, &ConfigFile::set, std::string("kfusion"));
  // A config written for another set would fail on its first parameter; say what is wrong instead.
  for (const auto& c : configs)
    if (c.set && *c.set != set)
      throw Error(
          fmt::format("{}: the config is for set '{}', but the run is of set '{}'", c.path, *c.set, set));
  ParamSet params = setParams(set);
  for (const auto& c : configs) applyParams(params, c.params);
  for (const auto& p : options.params) applyParams(params, {parseParamArgument(p)});
  const std::string backend = lastSetting(options.backend, configs, &ConfigFile::backend, std::string());
  const std::string chosenBackend = backend.empty() ? bestBackend() : backend;
  checkBackend(chosenBackend);
  const std::string dataset =
      lastSetting(options.dataset, configs, &ConfigFile::dataset, std::string("synthetic:room"));
  const std::optional<size_t> frames = lastCount(options.frames, configs, &ConfigFile::frames);
  if (frames && *frames == 0) throw Error("--frames: at least one frame is needed");
  const size_t warmup = lastCount(options.warmup, configs, &ConfigFile::warmup).value_or(0);
  return ResolvedRun{set, chosenBackend, dataset, frames, warmup, options.configs, std::move(params)};
}

namespace {

std::string defaultOutDir(const std::string& set, const std::string& backend) {
  const std::string base = fmt::format("results/{}-{}-{}", set, backend, utcNow("%Y%m%d-%H%M%S"));
  std::string dir = base;
  for (int n = 2; fs::exists(dir); ++n) dir = fmt::format("{}-{}", base, n);  // two runs in one second
  return dir;
}

bool runsOnGpu(const std::string& backend) {
  for (const auto& b : listBackends())
    if (b.name == backend) return b.gpu;
  return false;
}

// ---- progress ---------------------------------------------------------------------------------------

// One line on stderr, rewritten in place; only on a terminal.
class ProgressLine {
 public:
  explicit ProgressLine(bool enabled) : enabled_(enabled) {}
  ~ProgressLine() { clear(); }
  void update(size_t done, std::optional<size_t> total, double meanWallMs, const Eigen::Vector3d& position) {
    if (!enabled_ || (shown_ && msSince(last_) < 100 && (!total || done < *total))) return;
    last_ = Clock::now();
    shown_ = true;
    const std::string of = total ? fmt::format("/{}", *total) : "";
    const double fps = meanWallMs > 0 ? 1000.0 / meanWallMs : 0;
    std::fprintf(stderr, "\r\033[Kframe %zu%s  %.1f fps  position %.3f %.3f %.3f m", done, of.c_str(), fps,
                 position.x(), position.y(), position.z());
    std::fflush(stderr);
  }
  void clear() {
    if (!shown_) return;
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
    shown_ = false;
  }

 private:
  bool enabled_;
  bool shown_ = false;
  Clock::time_point last_;
};

// ---- one run ----------------------------------------------------------------------------------------

// Fewer tracked frames than this share of those tracking ran on (after the first) mark the run's
// trajectory and accuracy as describing a lost camera.
constexpr double kMinTrackedShare = 0.5;
// Ground truth is written for the processed frames' time span, widened by the association window.
constexpr double kGroundTruthMargin = 0.02;

class RunSession {
 public:
  RunSession(ResolvedRun run, const RunOptions& options, RunFolder& folder, std::ostream& console)
      : run_(std::move(run)),
        options_(options),
        folder_(folder),
        console_(console),
        progress_(!options.quiet && isatty(STDERR_FILENO)) {
    report_.set = run_.set;
    report_.backend = run_.backend;
    report_.outDir = folder_.dir();
    report_.machine = machineInfo();
    report_.build = buildInfo();
    report_.startedUtc = utcNow();
    report_.configs = run_.configs;
    report_.datasetSpec = run_.dataset;
    report_.frameLimit = run_.frames;
    report_.params = run_.params;
    report_.timing = options.sync ? TimingMode::sync : TimingMode::events;
    report_.warmupFrames = run_.warmup;
    report_.layout = kfusionLayout();
  }

  // Runs to the end, the first error or an interrupt; either way the folder is complete afterwards,
  // unless it still holds the previous run (--force and a failure before this run had results).
  void execute() {
    const Clock::time_point start = Clock::now();
    try {
      if (!folder_.holdsPreviousRun()) startWriting();  // a fresh folder records even a failed set-up
      setUp();
      stopIfInterrupted();
      if (!csv_) startWriting();  // --force: the previous run makes way only now that this one is set up
      processFrames();
      report_.status = "complete";
    } catch (const std::exception& e) {
      report_.status = "failed";
      report_.error = e.what();
      progress_.clear();
      report_.elapsedS = msSince(start) / 1000;
      if (csv_) finishQuietly();
      throw;
    }
    report_.elapsedS = msSince(start) / 1000;
    finish();
  }

  const RunReport& report() const { return report_; }

 private:
  std::string path(const std::string& name) const { return folder_.path(name); }

  // From here on the folder is this run's: the previous run's files (with --force) make way.
  void startWriting() {
    folder_.removePreviousRun();
    csv_ = std::make_unique<FramesCsv>(path("frames.csv"), report_.layout);
    if (options_.renders) {
      std::error_code ec;
      fs::create_directories(path("renders"), ec);
      if (ec) throw Error(fmt::format("{}: cannot create folder: {}", path("renders"), ec.message()));
    }
  }

  void setUp() {
    dataset_ = openRgbdDataset(run_.dataset);
    report_.datasetDescription = dataset_->description();
    report_.datasetFrames = dataset_->frameCount();
    inputSize_ = dataset_->depthSize();
    report_.inputSize = inputSize_;
    const kfusion::Params params = kfusion::fromParams(run_.params);
    const std::optional<Intrinsics> camera = params.camera ? params.camera : dataset_->intrinsics();
    if (!camera)
      throw Error(
          fmt::format("dataset '{}' has no camera intrinsics: set camera=fx,fy,cx,cy (with --param or in a "
                      "config's params)",
                      run_.dataset));
    report_.camera = camera;
    report_.cameraSource = params.camera ? "parameter camera" : dataset_->intrinsicsSource();
    if (!options_.quiet)
      console_ << fmt::format("camera: fx {} fy {} cx {} cy {} ({})\n", camera->fx, camera->fy, camera->cx,
                              camera->cy, report_.cameraSource)
               << std::flush;
    if (!runsOnGpu(run_.backend)) checkHostMemory(params);
    kernels_ = makeKFusionKernels(run_.backend, run_.params);
    report_.device = kernels_->device().info();
    if (const std::optional<DeviceMemory> device = kernels_->device().memory())
      checkFitsDevice(volumeSetting(), kfusion::memoryNeeds(params, inputSize_), *device, report_.device->name);
    timer_ = kernels_->device().makeTimer(kfusion::kKernelCount, report_.timing);
    pipeline_ = std::make_unique<kfusion::Pipeline>(*kernels_, params, inputSize_, *camera, *timer_);
  }

  // A CPU backend's buffers are host memory (OpenCL on a CPU device too); a device that reports its
  // memory is checked against it as well, once it is open.
  void checkHostMemory(const kfusion::Params& params) const {
    if (const std::optional<HostMemory> host = availableHostMemory())
      checkFitsHost(volumeSetting(), kfusion::memoryNeeds(params, inputSize_), *host);
  }

  std::string volumeSetting() const {
    const std::vector<int> resolution = run_.params.integers("volume.resolution");
    const bool cube = resolution[0] == resolution[1] && resolution[1] == resolution[2];
    return "volume.resolution=" + (cube ? std::to_string(resolution[0]) : run_.params.text("volume.resolution"));
  }

  std::optional<size_t> expectedFrames() const {
    const std::optional<size_t> available = dataset_->frameCount();
    if (run_.frames && available) return std::min(*run_.frames, *available);
    return run_.frames ? run_.frames : available;
  }

  void processFrames() {
    const std::optional<size_t> total = expectedFrames();
    RgbdFrame frame;
    double wallTotal = 0;
    while (!run_.frames || report_.frames.size() < *run_.frames) {
      stopIfInterrupted();
      const Clock::time_point readStart = Clock::now();
      if (!dataset_->next(frame)) break;
      const double readMs = msSince(readStart);
      FrameRecord& record = processFrame(frame);
      record.readMs = readMs;
      csv_->append(record);
      wallTotal += record.hostWallMs;
      progress_.update(report_.frames.size(), total, wallTotal / double(report_.frames.size()),
                       record.pose.translation());
    }
    progress_.clear();
  }

  FrameRecord& processFrame(const RgbdFrame& frame) {
    const size_t expected = size_t(inputSize_.x) * inputSize_.y;
    if (frame.depthSize.x != inputSize_.x || frame.depthSize.y != inputSize_.y ||
        frame.depthMm.size() != expected)
      throw Error(fmt::format(
          "frame {} (t = {:.6f}): depth image is {}x{}, expected {}x{} as the dataset's first", frame.index,
          frame.timestamp, frame.depthSize.x, frame.depthSize.y, inputSize_.x, inputSize_.y));
    FrameRecord record;
    record.frame = report_.frames.size();
    record.timestamp = frame.timestamp;
    record.warmup = record.frame < run_.warmup;
    const Clock::time_point start = Clock::now();
    const kfusion::FrameStatus status = pipeline_->processFrame(frame.depthMm.data());
    timer_->collect(record.kernelMs, record.kernelCalls);
    record.hostWallMs = msSince(start);
    record.pose = pipeline_->pose();
    record.tracked = status.tracked;
    record.integrated = status.integrated;
    record.rendered = status.rendered;
    record.icpIterations = status.icpIterations;
    record.residualM = status.residual;
    record.inlierFraction = status.inlierFraction;
    estimate_.push_back({frame.timestamp, record.pose});
    if (frame.hasGroundTruth) frameGroundTruth_.push_back({frame.timestamp, frame.groundTruth});
    report_.frames.push_back(std::move(record));
    if (options_.renders && status.rendered) writeRenders(report_.frames.back().frame);
    return report_.frames.back();
  }

  void writeRenders(size_t frame) {
    const std::pair<const char*, const DeviceImage<uchar4>*> images[] = {
        {"depth", &pipeline_->depthRender()},
        {"track", &pipeline_->trackRender()},
        {"volume", &pipeline_->volumeRender()}};
    for (const auto& [name, image] : images) {
      const std::vector<uchar4> pixels = image->download();
      writePng(path(fmt::format("renders/{:06d}_{}.png", frame, name)),
               reinterpret_cast<const uint8_t*>(pixels.data()), image->size(), 4);
    }
  }

  // Ground truth as the accuracy uses it: the dataset's, else what its frames carried.
  const Trajectory& groundTruth() const {
    if (dataset_ && !dataset_->groundTruth().empty()) return dataset_->groundTruth();
    return frameGroundTruth_;
  }

  // The ground-truth poses over the processed frames, so that other tools (TUM's, evo) can
  // evaluate trajectory.txt against a run folder alone, synthetic runs included.
  Trajectory groundTruthOfRun() const {
    Trajectory span;
    if (estimate_.empty()) return span;
    const auto earlier = [](const StampedPose& a, const StampedPose& b) { return a.time < b.time; };
    const auto [first, last] = std::minmax_element(estimate_.begin(), estimate_.end(), earlier);
    for (const StampedPose& pose : groundTruth())
      if (pose.time >= first->time - kGroundTruthMargin && pose.time <= last->time + kGroundTruthMargin)
        span.push_back(pose);
    return span;
  }

  void evaluate() {
    if (!dataset_) {
      report_.accuracy.ateUnavailable = report_.accuracy.rpeUnavailable =
          "not evaluated: the run stopped before its dataset and ground truth were read (see error)";
    } else {
      report_.accuracy = evaluateAccuracy(groundTruth(), estimate_);
    }
    checkTracking();
  }

  // Frame 0 is tracked by definition; of the later frames tracking ran on (every tracking_rate-th),
  // most must be tracked for the trajectory to say anything about the algorithm.
  void checkTracking() {
    const size_t rate = size_t(run_.params.integer("tracking_rate"));
    size_t attempted = 0, tracked = 0;
    for (const FrameRecord& f : report_.frames)
      if (f.frame > 0 && f.frame % rate == 0) {
        ++attempted;
        tracked += f.tracked;
      }
    if (attempted == 0 || double(tracked) >= kMinTrackedShare * double(attempted)) return;
    report_.trackingFailed = true;
    report_.warnings.push_back(fmt::format(
        "tracking failed on most frames: {} of the {} frames after the first that tracking ran on were "
        "tracked; the trajectory and its accuracy show a lost camera, not the algorithm (check the camera, "
        "icp.* and volume.* parameters)",
        tracked, attempted));
  }

  // Every file is attempted, so that one that cannot be written costs only itself; the first error
  // is thrown after.
  void finish() {
    evaluate();
    std::optional<Error> firstError;
    auto attempt = [&](const auto& write) {
      try {
        write();
      } catch (const Error& e) {
        if (!firstError) firstError = e;
      }
    };
    attempt([&] { writeTumTrajectory(path("trajectory.txt"), estimate_); });
    const Trajectory truth = groundTruthOfRun();
    if (!truth.empty()) attempt([&] { writeTumTrajectory(path("groundtruth.txt"), truth); });
    attempt([&] { writeSummary(path("summary.json"), report_); });
    if (firstError) throw *firstError;
  }

  // After a failure: write what there is; a second error must not hide the first.
  void finishQuietly() {
    try {
      finish();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "slamperf: warning: could not write all results: %s\n", e.what());
    }
  }

  ResolvedRun run_;
  const RunOptions& options_;
  RunFolder& folder_;
  std::ostream& console_;
  RunReport report_;
  ProgressLine progress_;
  std::unique_ptr<FramesCsv> csv_;
  std::unique_ptr<RgbdDataset> dataset_;
  uint2 inputSize_{0, 0};
  std::unique_ptr<kfusion::Kernels> kernels_;
  std::unique_ptr<KernelTimer> timer_;
  std::unique_ptr<kfusion::Pipeline> pipeline_;
  Trajectory estimate_, frameGroundTruth_;
};

void printWarnings(const RunReport& report) {
  for (const std::string& warning : report.warnings)
    std::fprintf(stderr, "slamperf: warning: %s\n", warning.c_str());
}

}  // namespace

RunResult runBenchmark(const RunOptions& options, std::ostream& console) {
  ResolvedRun run = resolveRun(options);
  stopIfInterrupted();
  RunFolder folder(options.out.empty() ? defaultOutDir(run.set, run.backend) : options.out, options.force);
  RunSession session(std::move(run), options, folder, console);
  try {
    session.execute();
  } catch (...) {
    console << (folder.holdsPreviousRun()
                    ? fmt::format("run folder: {} (unchanged: it still holds the previous run)\n", folder.dir())
                    : fmt::format("run folder (failed run): {}\n", folder.dir()))
            << std::flush;
    throw;
  }
  if (!options.quiet) printRunTable(console, session.report());
  console << fmt::format("run folder: {}\n", folder.dir()) << std::flush;
  printWarnings(session.report());
  return {folder.dir(), session.report().frames.size()};
}

}  // namespace slamperf
