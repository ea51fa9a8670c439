#include "cuda/dnaslam_tracker.h"

#include <algorithm>
#include <cstring>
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
                                   const dnaslam::TrackRules& rules)
    : context_(std::move(context)),
      table_(table),
      scratch_(scratch),
      reduction_(reduction),
      rules_(rules),
      state_(context_, sizeof(DnaTrackState), kWhat),
      input_(context_, sizeof(DnaTrackState), kWhat),
      output_(context_, sizeof(DnaTrackState), kWhat) {}

DnaDeviceTracker::~DnaDeviceTracker() {
  if (!rt::tryUseDevice(context_->device())) return;
  for (rt::Event e : marks_) rt::destroyEvent(e);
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

  const bool sync = timer.mode() == TimingMode::sync;
  intervalKernel_.clear();
  const rt::Stream s = context_->stream();
  auto mark = [&] {
    const size_t i = intervalKernel_.size();
    if (i == marks_.size()) marks_.push_back(rt::createEvent(true, "device tracking timing"));
    rt::record(marks_[i], s, "device tracking timing");
  };
  if (sync) {
    enqueue(levels, [&](int kernel, auto&& step) {
      timer.begin(kernel);
      step();
      timer.end(kernel);
    });
  } else {
    mark();
    enqueue(levels, [&](int kernel, auto&& step) {
      step();
      intervalKernel_.push_back(kernel);
      mark();
    });
  }
  context_->synchronize(kWhat);
  if (!sync)
    for (size_t i = 0; i < intervalKernel_.size(); ++i)
      timer.add(intervalKernel_[i], double(rt::elapsedMs(marks_[i], marks_[i + 1], "device tracking timing")), 1);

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
