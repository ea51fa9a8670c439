#include "cuda/dnaslam_tracker.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <utility>

#include "common/checks.h"
#include "common/error.h"

namespace slamperf::cuda {

using dnaslam::TrackLevel;

namespace {

DnaLevelViews levelViews(const dnaslam::LevelImages& level) {
  return {deviceView(level.intensity), deviceView(level.depth), deviceView(level.gradient)};
}

constexpr const char* kWhat = "device tracking (cuda.tracking=device)";

}  // namespace

DnaDeviceTracker::DnaDeviceTracker(std::shared_ptr<const Context> context, const DnaKernelTable& table,
                                   const DnaReduceScratch& scratch, DnaReduction reduction,
                                   const dnaslam::TrackRules& rules, bool persistent)
    : context_(std::move(context)),
      table_(table),
      scratch_(scratch),
      reduction_(reduction),
      rules_(rules),
      state_(context_, sizeof(DnaTrackState), kWhat),
      input_(context_, sizeof(DnaTrackState), kWhat),
      output_(context_, sizeof(DnaTrackState), kWhat),
      persistent_(persistent) {
  static_assert(kDnaTrackedKernels == dnaslam::kKernelCount, "the persistent tracker times every kernel");
  if (!persistent_) return;
  framePartials_ = DeviceMemory(context_, 2 * sizeof(double) * kDnaMaxReduceBlocks * DNA_NORMAL_TERMS, kWhat);
  for (rt::Event& e : copyMarks_) e = rt::createEvent(true, "persistent tracking timing");
}

DnaDeviceTracker::~DnaDeviceTracker() {
  if (!rt::tryUseDevice(context_->device())) return;
  for (CapturedFrame& f : frames_) {
    rt::destroyGraphExec(f.exec);
    rt::destroyGraph(f.graph);
    for (rt::Event e : f.marks) rt::destroyEvent(e);
  }
  for (rt::Event e : copyMarks_)
    if (e) rt::destroyEvent(e);
}

// A frame's tracking, queued on the stream: state in, every level's iterations, state out.
// timed(kernel, step) queues each step and times it.
template <class Timed>
void DnaDeviceTracker::enqueue(const std::vector<TrackLevel>& levels, Timed&& timed) {
  using namespace dnaslam;  // NOLINT: the kernel indices
  const rt::Stream s = context_->stream();
  DnaTrackState* d = state_.as<DnaTrackState>();
  timed(kSolve, [&] { rt::copyToDevice(d, input_.get(), sizeof(DnaTrackState), s, kWhat); });
  for (int l = int(levels.size()) - 1; l >= 0; --l) {
    const TrackLevel& level = levels[size_t(l)];
    const ImageView<const float4> residual = deviceView(std::as_const(*level.residual));
    const ImageView<const float> jacobian = deviceView(std::as_const(*level.jacobian));
    const ImageView<const float> weight = deviceView(std::as_const(*level.weight));
    const DnaLevelViews reference = levelViews(level.reference), current = levelViews(level.current);
    for (int i = 0; i < level.iterations; ++i) {
      timed(kResiduals, [&] {
        rt::checkLaunch(table_.trackResiduals(s, deviceView(*level.residual), deviceView(*level.jacobian),
                                              reference, current, level.camera, rules_.uncertainty, d),
                        "residuals (device tracking)");
      });
      if (rules_.freshCovariance(i))
        timed(kScale, [&] {
          rt::checkLaunch(table_.trackScale(s, reduction_, residual, &d->sample, 0, d, scratch_),
                          "scale (device tracking)");
          rt::checkLaunch(table_.trackUpdate(s, d, kTrackSampleScale, l, 0), "scale (device tracking update)");
        });
      if (rules_.reweighted())
        for (int k = 0; k < rules_.scaleIterations; ++k)
          timed(kScale, [&] {
            rt::checkLaunch(table_.trackScale(s, reduction_, residual, &d->scale.next, 1, d, scratch_),
                            "scale (device tracking)");
            rt::checkLaunch(table_.trackUpdate(s, d, kTrackScaleStep, l, 0), "scale (device tracking update)");
          });
      timed(kWeights, [&] {
        rt::checkLaunch(table_.trackWeights(s, deviceView(*level.weight), residual, d), "weights (device tracking)");
      });
      timed(kNormalEquations, [&] {
        rt::checkLaunch(table_.trackNormalEquations(s, reduction_, residual, jacobian, weight, d, scratch_),
                        "normalEquations (device tracking)");
      });
      const int endsLevel = i == level.iterations - 1 ? 1 : 0;
      timed(kSolve, [&] {
        rt::checkLaunch(table_.trackUpdate(s, d, kTrackSolve, l, endsLevel), "solve (device tracking update)");
      });
    }
  }
  timed(kSolve, [&] { rt::copyToHost(output_.get(), d, sizeof(DnaTrackState), s, kWhat); });
}

DnaDeviceTracker::CapturedFrame& DnaDeviceTracker::captured(const std::vector<TrackLevel>& levels) {
  std::vector<uint64_t> key;
  auto bits = [](float v) {
    uint32_t b;
    std::memcpy(&b, &v, sizeof b);
    return uint64_t(b);
  };
  for (const TrackLevel& l : levels) {
    for (const void* p : std::initializer_list<const void*>{devicePointer(std::as_const(*l.residual)), devicePointer(std::as_const(*l.jacobian)),
                          devicePointer(std::as_const(*l.weight)), devicePointer(l.reference.intensity),
                          devicePointer(l.reference.depth), devicePointer(l.reference.gradient),
                          devicePointer(l.current.intensity), devicePointer(l.current.depth),
                          devicePointer(l.current.gradient)})
      key.push_back(uint64_t(reinterpret_cast<uintptr_t>(p)));
    key.insert(key.end(), {uint64_t(l.iterations), uint64_t(l.residual->size().x), uint64_t(l.residual->size().y),
                           bits(l.camera.fx), bits(l.camera.fy), bits(l.camera.cx), bits(l.camera.cy)});
  }
  for (CapturedFrame& f : frames_)
    if (f.key == key) return f;

  CapturedFrame& f = frames_.emplace_back();
  f.key = std::move(key);
  const rt::Stream s = context_->stream();
  auto mark = [&] {
    f.marks.push_back(rt::createEvent(true, "device tracking timing"));
    rt::recordInGraph(f.marks.back(), s, "device tracking timing");
  };
  rt::beginCapture(s, "capturing the device tracking graph");
  try {
    mark();
    enqueue(levels, [&](int kernel, auto&& step) {
      step();
      f.intervalKernel.push_back(kernel);
      mark();
    });
  } catch (...) {
    rt::abandonCapture(s);
    throw;
  }
  f.graph = rt::endCapture(s, "capturing the device tracking graph");
  f.exec = rt::instantiate(f.graph, "instantiating the device tracking graph");
  return f;
}

void DnaDeviceTracker::trackPersistent(const std::vector<TrackLevel>& levels, KernelTimer& timer) {
  using namespace dnaslam;  // NOLINT: the kernel indices
  requireArgument(levels.size() <= size_t(kDnaMaxTrackLevels), "cuda", "persistent tracking",
                  "{} pyramid levels (at most {})", levels.size(), kDnaMaxTrackLevels);
  DnaTrackFrameArgs a{};
  a.levels = int(levels.size());
  unsigned largest = 0;
  for (size_t l = 0; l < levels.size(); ++l) {
    const TrackLevel& level = levels[l];
    a.level[l] = {deviceView(*level.residual), deviceView(*level.jacobian), deviceView(*level.weight),
                  levelViews(level.reference),  levelViews(level.current),  level.camera,
                  level.iterations};
    if (level.iterations > 0) largest = std::max(largest, unsigned(level.residual->count()));
  }
  a.uncertainty = rules_.uncertainty;
  a.scaleIterations = rules_.scaleIterations;
  a.reweighted = rules_.reweighted() ? 1 : 0;
  rt::checkLaunch(table_.trackFrameBlocks(largest, a.blocks),
                  "the frame's tracking (cuda.tracking=persistent: a cooperative launch; cuda.tracking=device needs "
                  "none)");
  a.partials = framePartials_.as<double>();
  const rt::Stream s = context_->stream();
  DnaTrackState* d = state_.as<DnaTrackState>();
  rt::record(copyMarks_[0], s, kWhat);
  rt::copyToDevice(d, input_.get(), sizeof(DnaTrackState), s, kWhat);
  rt::record(copyMarks_[1], s, kWhat);
  rt::checkLaunch(table_.trackFrame(s, a, d), "the frame's tracking (cuda.tracking=persistent)");
  rt::record(copyMarks_[2], s, kWhat);
  rt::copyToHost(output_.get(), d, sizeof(DnaTrackState), s, kWhat);
  rt::record(copyMarks_[3], s, kWhat);
  context_->synchronize(kWhat);
  const DnaTrackState& out = *output_.as<DnaTrackState>();
  for (int k = 0; k < kKernelCount; ++k)
    if (out.phaseCalls[k] > 0) timer.add(k, double(out.phaseNs[k]) * 1e-6, out.phaseCalls[k]);
  timer.add(kSolve,
            double(rt::elapsedMs(copyMarks_[0], copyMarks_[1], kWhat) + rt::elapsedMs(copyMarks_[2], copyMarks_[3], kWhat)),
            0);
}

dnaslam::TrackOutcome DnaDeviceTracker::track(const std::vector<TrackLevel>& levels,
                                              const std::array<double, 16>& pose, KernelTimer& timer) {
  context_->makeCurrent();
  for (const TrackLevel& level : levels)
    requireArgument(level.residual->count() * DNA_NORMAL_TERMS <= 0xffffffffu, "cuda", "device tracking",
                    "{} pixels (the reductions index {} values a pixel in 32 bits)", level.residual->count(),
                    DNA_NORMAL_TERMS);
  DnaTrackState& in = *input_.as<DnaTrackState>();
  std::memset(static_cast<void*>(&in), 0, sizeof in);
  std::copy(pose.begin(), pose.end(), in.pose);
  in.warp = dnaslam::warpOf(in.pose);
  in.sample = dnaslam::sampleWhitening();
  in.convergence = rules_.convergence;
  in.nu = rules_.nu;
  in.scaleTolerance = rules_.scaleTolerance;
  in.lastLevel = -1;

  if (persistent_ && timer.mode() == TimingMode::events) {
    trackPersistent(levels, timer);
  } else if (timer.mode() == TimingMode::sync) {  // a graph cannot synchronise between its steps
    enqueue(levels, [&](int kernel, auto&& step) {
      timer.begin(kernel);
      step();
      timer.end(kernel);
    });
    context_->synchronize(kWhat);
  } else {
    const CapturedFrame& f = captured(levels);
    rt::launch(f.exec, context_->stream(), "device tracking graph");
    context_->synchronize(kWhat);
    for (size_t i = 0; i < f.intervalKernel.size(); ++i)
      timer.add(f.intervalKernel[i], double(rt::elapsedMs(f.marks[i], f.marks[i + 1], "device tracking timing")), 1);
  }

  const DnaTrackState& out = *output_.as<DnaTrackState>();
  dnaslam::TrackOutcome result;
  std::copy(out.pose, out.pose + 16, result.pose.begin());
  std::copy(out.last, out.last + DNA_NORMAL_TERMS, result.last.begin());
  result.iterations = out.iterations;
  result.lastLevel = out.lastLevel;
  choleskySolves_ = out.solvePath[0];
  pseudoInverseSolves_ = out.solvePath[1];
  return result;
}

}  // namespace slamperf::cuda
