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
#include "image_io.h"
#include "interrupt.h"
#include "kernel_set.h"
#include "machine.h"
#include "profile.h"
#include "program.h"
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

}  // namespace

std::vector<std::string> knownSets() {
  std::vector<std::string> names;
  for (const KernelSetDescriptor& set : kernelSets()) names.push_back(set.name);
  return names;
}

ParamSet setParams(const std::string& set) {
  const KernelSetDescriptor& descriptor = kernelSet(set);
  std::vector<ParamSpec> specs = descriptor.params();
  if (descriptor.ownBackend.empty())
    for (auto& spec : backendParamSpecs(set)) specs.push_back(std::move(spec));
  return ParamSet(std::move(specs));
}

namespace {

// The backend a run of `set` uses: the one asked for, else the set's best; checked.
std::string chooseBackend(const KernelSetDescriptor& set, const std::string& asked) {
  if (!set.ownBackend.empty()) {
    if (!asked.empty() && asked != set.ownBackend)
      throw Error(fmt::format("set '{}' runs on {} only, not on backend '{}'", set.name, set.ownBackend, asked));
    return set.ownBackend;
  }
  const std::string backend = asked.empty() ? bestBackend(set.name) : asked;
  if (std::string why; !canRun(set.name, backend, &why)) throw Error(why);
  return backend;
}

}  // namespace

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
  if (const auto& check = kernelSet(set).checkParams) check(params);
  const std::string backend = lastSetting(options.backend, configs, &ConfigFile::backend, std::string());
  const std::string chosenBackend = chooseBackend(kernelSet(set), backend);
  // The spec as the set reads it: with the set's default options under the spec's own.
  const std::string dataset = withDefaultOptions(
      lastSetting(options.dataset, configs, &ConfigFile::dataset, kernelSet(set).defaultDataset),
      kernelSet(set).datasetDefaults);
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
    report_.layout = kernelSet(run_.set).layout;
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
    setRun_ = kernelSet(run_.set).start(SetRunContext{run_.params, run_.backend, run_.dataset, report_.timing,
                                                      report_, options_.quiet ? nullptr : &console_});
  }

  std::optional<size_t> expectedFrames() const {
    const std::optional<size_t> available = report_.datasetFrames;
    if (run_.frames && available) return std::min(*run_.frames, *available);
    return run_.frames ? run_.frames : available;
  }

  void processFrames() {
    const std::optional<size_t> total = expectedFrames();
    double wallTotal = 0;
    while (!run_.frames || report_.frames.size() < *run_.frames) {
      stopIfInterrupted();
      const Clock::time_point readStart = Clock::now();
      const std::optional<InputFrame> frame = setRun_->read();
      if (!frame) break;
      const double readMs = msSince(readStart);
      FrameRecord& record = processFrame(*frame);
      record.readMs = readMs;
      csv_->append(record);
      wallTotal += record.hostWallMs;
      progress_.update(report_.frames.size(), total, wallTotal / double(report_.frames.size()),
                       record.pose.translation());
    }
    progress_.clear();
  }

  FrameRecord& processFrame(const InputFrame& frame) {
    FrameRecord record;
    record.frame = report_.frames.size();
    record.timestamp = frame.timestamp;
    record.warmup = record.frame < run_.warmup;
    const Clock::time_point start = Clock::now();
    FrameOutcome outcome = setRun_->process();
    setRun_->timer().collect(record.kernelMs, record.kernelCalls);
    record.hostWallMs = msSince(start);
    record.pose = outcome.pose;
    record.tracked = outcome.tracked;
    record.trackingAttempted = outcome.trackingAttempted;
    record.columns = std::move(outcome.columns);
    estimate_.push_back({frame.timestamp, record.pose});
    if (frame.groundTruth) frameGroundTruth_.push_back({frame.timestamp, *frame.groundTruth});
    report_.frames.push_back(std::move(record));
    if (options_.renders && outcome.rendered) writeRenders(report_.frames.back().frame);
    return report_.frames.back();
  }

  void writeRenders(size_t frame) {
    for (const RenderImage& render : setRun_->renders()) {
      const std::vector<uchar4> pixels = render.image->download();
      writePng(path(fmt::format("renders/{:06d}_{}.png", frame, render.name)),
               reinterpret_cast<const uint8_t*>(pixels.data()), render.image->size(), 4);
    }
  }

  // Ground truth as the accuracy uses it: the dataset's, else what its frames carried.
  const Trajectory& groundTruth() const {
    if (setRun_ && !setRun_->groundTruth().empty()) return setRun_->groundTruth();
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
    if (!setRun_) {
      report_.accuracy.ateUnavailable = report_.accuracy.rpeUnavailable =
          "not evaluated: the run stopped before its dataset and ground truth were read, or before its set-up "
          "finished (see error)";
    } else {
      report_.accuracy = evaluateAccuracy(groundTruth(), estimate_, kernelSet(run_.set).trajectoryAlignment);
    }
    checkTracking();
  }

  // Frame 0 is tracked by definition; of the later frames tracking ran on (the set says which),
  // most must be tracked for the trajectory to say anything about the algorithm.
  void checkTracking() {
    size_t attempted = 0, tracked = 0;
    for (const FrameRecord& f : report_.frames)
      if (f.trackingAttempted) {
        ++attempted;
        tracked += f.tracked;
      }
    if (attempted == 0 || double(tracked) >= kMinTrackedShare * double(attempted)) return;
    report_.trackingFailed = true;
    report_.warnings.push_back(fmt::format(
        "tracking failed on most frames: {} of the {} frames after the first that tracking ran on were "
        "tracked; the trajectory and its accuracy show a lost camera, not the algorithm (check the camera "
        "and the {} parameters)",
        tracked, attempted, run_.set));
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
    if (setRun_) attempt([&] { setRun_->writeResults(folder_.dir()); });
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
      std::fprintf(stderr, "%s: warning: could not write all results: %s\n", programName(), e.what());
    }
  }

  ResolvedRun run_;
  const RunOptions& options_;
  RunFolder& folder_;
  std::ostream& console_;
  RunReport report_;
  ProgressLine progress_;
  std::unique_ptr<FramesCsv> csv_;
  std::unique_ptr<SetRun> setRun_;
  Trajectory estimate_, frameGroundTruth_;
};

void printWarnings(const RunReport& report) {
  for (const std::string& warning : report.warnings)
    std::fprintf(stderr, "%s: warning: %s\n", programName(), warning.c_str());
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
