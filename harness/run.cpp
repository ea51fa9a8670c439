#include "run.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <ostream>

#include <fmt/format.h>

#include "config.h"
#include "datasets/dataset.h"
#include "image_io.h"
#include "kfusion/pipeline.h"
#include "machine.h"
#include "profile.h"
#include "registry.h"
#include "report.h"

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

// ---- the run folder -----------------------------------------------------------------------------

std::string defaultOutDir(const std::string& set, const std::string& backend) {
  const std::string base = fmt::format("results/{}-{}-{}", set, backend, utcNow("%Y%m%d-%H%M%S"));
  std::string dir = base;
  for (int n = 2; fs::exists(dir); ++n) dir = fmt::format("{}-{}", base, n);  // two runs in one second
  return dir;
}

// Creates the folder; a previous run's files in it are removed so that nothing stale survives.
void prepareOutDir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw Error(fmt::format("{}: cannot create the run folder: {}", dir, ec ? ec.message() : "not a folder"));
  const bool previousRun =
      fs::exists(fs::path(dir) / "summary.json") || fs::exists(fs::path(dir) / "frames.csv");
  if (!previousRun) return;
  for (const char* name : {"summary.json", "frames.csv", "trajectory.txt"})
    fs::remove(fs::path(dir) / name, ec);
  fs::remove_all(fs::path(dir) / "renders", ec);
}

// ---- interruption -----------------------------------------------------------------------------------

std::atomic<int> gSignal{0};
extern "C" void onSignal(int signal) { gSignal = signal; }

// Ctrl-C (or a kill) ends the run after the current frame, so its results are still written.
class InterruptGuard {
 public:
  InterruptGuard() {
    gSignal = 0;
    previousInt_ = std::signal(SIGINT, onSignal);
    previousTerm_ = std::signal(SIGTERM, onSignal);
  }
  ~InterruptGuard() {
    std::signal(SIGINT, previousInt_);
    std::signal(SIGTERM, previousTerm_);
  }
  void check() const {
    if (const int s = gSignal)
      throw Error(fmt::format("interrupted by signal {} ({})", s, s == SIGINT ? "SIGINT" : "SIGTERM"));
  }

 private:
  void (*previousInt_)(int);
  void (*previousTerm_)(int);
};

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

class RunSession {
 public:
  RunSession(ResolvedRun run, const RunOptions& options, std::string outDir, std::ostream& console)
      : run_(std::move(run)),
        options_(options),
        outDir_(std::move(outDir)),
        console_(console),
        progress_(!options.quiet && isatty(STDERR_FILENO)) {
    report_.set = run_.set;
    report_.backend = run_.backend;
    report_.outDir = outDir_;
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

  // Runs to the end or the first error; either way the folder is complete afterwards.
  void execute() {
    const Clock::time_point start = Clock::now();
    try {
      csv_ = std::make_unique<FramesCsv>(path("frames.csv"), report_.layout);
      setUp();
      processFrames();
      report_.status = "complete";
    } catch (const std::exception& e) {
      report_.status = "failed";
      report_.error = e.what();
      progress_.clear();
      report_.elapsedS = msSince(start) / 1000;
      finishQuietly();
      throw;
    }
    report_.elapsedS = msSince(start) / 1000;
    finish();
  }

  const RunReport& report() const { return report_; }

 private:
  std::string path(const std::string& name) const { return (fs::path(outDir_) / name).string(); }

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
    kernels_ = makeKFusionKernels(run_.backend, run_.params);
    report_.device = kernels_->device().info();
    timer_ = kernels_->device().makeTimer(kfusion::kKernelCount, report_.timing);
    pipeline_ = std::make_unique<kfusion::Pipeline>(*kernels_, params, inputSize_, *camera, *timer_);
    if (options_.renders) {
      std::error_code ec;
      fs::create_directories(path("renders"), ec);
      if (ec) throw Error(fmt::format("{}: cannot create folder: {}", path("renders"), ec.message()));
    }
  }

  std::optional<size_t> expectedFrames() const {
    const std::optional<size_t> available = dataset_->frameCount();
    if (run_.frames && available) return std::min(*run_.frames, *available);
    return run_.frames ? run_.frames : available;
  }

  void processFrames() {
    InterruptGuard interrupt;
    const std::optional<size_t> total = expectedFrames();
    RgbdFrame frame;
    double wallTotal = 0;
    while (!run_.frames || report_.frames.size() < *run_.frames) {
      interrupt.check();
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

  void finish() {
    writeTumTrajectory(path("trajectory.txt"), estimate_);
    const Trajectory& datasetTruth = dataset_ ? dataset_->groundTruth() : frameGroundTruth_;
    report_.accuracy = evaluateAccuracy(datasetTruth.empty() ? frameGroundTruth_ : datasetTruth, estimate_);
    writeSummary(path("summary.json"), report_);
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
  std::string outDir_;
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

}  // namespace

RunResult runBenchmark(const RunOptions& options, std::ostream& console) {
  ResolvedRun run = resolveRun(options);
  const std::string outDir = options.out.empty() ? defaultOutDir(run.set, run.backend) : options.out;
  prepareOutDir(outDir);
  RunSession session(std::move(run), options, outDir, console);
  try {
    session.execute();
  } catch (...) {
    console << fmt::format("run folder (failed run): {}\n", outDir) << std::flush;
    throw;
  }
  if (!options.quiet) printRunTable(console, session.report());
  console << fmt::format("run folder: {}\n", outDir) << std::flush;
  return {outDir, session.report().frames.size()};
}

}  // namespace slamperf
