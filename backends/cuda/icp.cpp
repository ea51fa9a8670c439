#include "cuda/icp.h"

#include <fmt/format.h>

#include <cstring>

#include "cuda/kfusion_kernels.h"

namespace slamperf::cuda {
namespace {

CudaKFusionKernels& cudaKernels(kfusion::Kernels& kernels) {
  auto* cuda = dynamic_cast<CudaKFusionKernels*>(&kernels);
  if (!cuda) throw Error("the device ICP needs the cuda backend's kernels");
  return *cuda;
}

void fillState(IcpDeviceState& s, const std::array<double, 16>& pose, float threshold) {
  std::memset(&s, 0, sizeof s);
  for (int i = 0; i < 16; ++i) {
    s.pose[i] = pose[i];
    s.Ttrack[i] = float(pose[i]);  // as kfusion::toMat4
  }
  s.icpThreshold = threshold;
}

}  // namespace

struct DeviceIcp::Impl {
  CudaKFusionKernels& kernels;
  std::vector<IcpTrackArgs> levels;
  std::vector<int> iterations;
  float icpThreshold;
  IcpOptions options;
  IcpFrameArgs frame{};  // the persistent launch's arguments
  DeviceMemory state, framePartials;
  PinnedMemory input, output;  // the state as sent at the start of a frame and as read at its end
  // Events between the launches: interval i (marks[i] to marks[i + 1]) times intervalKernel[i].
  std::vector<rt::Event> marks;
  std::vector<int> intervalKernel;
  rt::Graph graph = nullptr;
  rt::GraphExec exec = nullptr;

  Impl(CudaKFusionKernels& k, float threshold, IcpOptions o)
      : kernels(k),
        icpThreshold(threshold),
        options(o),
        state(k.context(), sizeof(IcpDeviceState), "device ICP"),
        input(k.context(), sizeof(IcpDeviceState), "device ICP"),
        output(k.context(), sizeof(IcpDeviceState), "device ICP") {}

  ~Impl() {
    if (!rt::tryUseDevice(kernels.context()->device())) return;
    rt::destroyGraphExec(exec);
    rt::destroyGraph(graph);
    for (rt::Event e : marks) rt::destroyEvent(e);
  }

  // A frame's tracking, queued on the stream: state in, every level's iterations, state out.
  // timed(kernel, step) queues each step and times it.
  template <class Timed>
  void enqueue(Timed&& timed) {
    const rt::Stream s = kernels.context()->stream();
    auto* device = state.as<IcpDeviceState>();
    timed(kfusion::kSolve, [&] { rt::copyToDevice(device, input.get(), sizeof(IcpDeviceState), s, "device ICP"); });
    const KernelTable& t = kernels.table();
    if (options.launch == IcpLaunch::persistent) {
      timed(kfusion::kTrack, [&] { rt::checkLaunch(t.icpFrame(s, frame, device), "the frame's ICP (persistent)"); });
    } else {
      for (int l = int(levels.size()) - 1; l >= 0; --l)
        for (int i = 0; i < iterations[l]; ++i) {
          if (options.launch == IcpLaunch::fused) {
            timed(kfusion::kTrack, [&] {
              rt::checkLaunch(t.icpTrackReduceSolve(s, levels[l], device, kernels.scratch()),
                              "track+reduce+solve (device ICP)");
            });
            continue;
          }
          timed(kfusion::kTrack, [&] { rt::checkLaunch(t.icpTrack(s, levels[l], device), "track (device ICP)"); });
          const ImageView<const kfusion::TrackData> rows{levels[l].out.data, levels[l].out.size};
          timed(kfusion::kReduce, [&] {
            rt::checkLaunch(t.icpReduceSolve(s, rows, l, device, kernels.scratch()), "reduce+solve (device ICP)");
          });
        }
    }
    timed(kfusion::kSolve, [&] { rt::copyToHost(output.get(), device, sizeof(IcpDeviceState), s, "device ICP"); });
  }

  // Queues the frame with an event after every step (recorded by a graph's replays too).
  void enqueueMarked() {
    const rt::Stream s = kernels.context()->stream();
    intervalKernel.clear();
    auto mark = [&] {
      const size_t i = intervalKernel.size();
      if (i == marks.size()) marks.push_back(rt::createEvent(true, "device ICP timing"));
      rt::recordInGraph(marks[i], s, "device ICP timing");
    };
    mark();
    enqueue([&](int kernel, auto&& step) {
      step();
      intervalKernel.push_back(kernel);
      mark();
    });
  }

  void capture() {
    const rt::Stream s = kernels.context()->stream();
    rt::beginCapture(s, "capturing the device ICP graph");
    try {
      enqueueMarked();
    } catch (...) {
      rt::abandonCapture(s);
      throw;
    }
    graph = rt::endCapture(s, "capturing the device ICP graph");
    exec = rt::instantiate(graph, "instantiating the device ICP graph");
  }
};

DeviceIcp::DeviceIcp(kfusion::Kernels& kernels, const kfusion::IcpProblem& problem, IcpOptions options) {
  CudaKFusionKernels& cuda = cudaKernels(kernels);
  if (problem.levels.empty() || problem.levels.size() > size_t(kMaxIcpLevels))
    throw Error(fmt::format("device ICP: {} pyramid levels (1 to {} supported)", problem.levels.size(),
                            kMaxIcpLevels));
  impl_ = std::make_unique<Impl>(cuda, problem.icpThreshold, options);
  for (size_t l = 0; l < problem.levels.size(); ++l) {
    const kfusion::IcpLevel& level = problem.levels[l];
    const uint2 size = level.track->size();
    if (level.vertex->size().x < size.x || level.vertex->size().y < size.y ||
        level.normal->size().x < size.x || level.normal->size().y < size.y)
      throw Error(fmt::format("device ICP: level {}'s input images are smaller than its track image", l));
    IcpTrackArgs a{};
    a.out = deviceView(*level.track);
    a.inVertex = deviceView(*level.vertex);
    a.inNormal = deviceView(*level.normal);
    a.refVertex = deviceView(*problem.refVertex);
    a.refNormal = deviceView(*problem.refNormal);
    a.distThreshold = problem.distThreshold;
    a.normalThreshold = problem.normalThreshold;
    a.level = int(l);
    impl_->levels.push_back(a);
    impl_->iterations.push_back(level.iterations);
  }
  if (options.launch == IcpLaunch::persistent) {
    if (options.graph) throw Error("device ICP: the persistent kernel is one launch a frame; it takes no graph");
    cuda.context()->makeCurrent();
    IcpFrameArgs& f = impl_->frame;
    f.levels = int(problem.levels.size());
    for (int l = 0; l < f.levels; ++l) {
      f.level[l] = impl_->levels[size_t(l)];
      f.iterations[l] = impl_->iterations[size_t(l)];
    }
    const uint2 finest = problem.levels[0].track->size();
    rt::checkLaunch(cuda.table().icpFrameBlocks(finest.x * finest.y, f.blocks),
                    "the frame's ICP (cuda.icp=persistent: a cooperative launch; cuda.icp=graph needs none)");
    impl_->framePartials =
        DeviceMemory(cuda.context(), 2 * sizeof(double) * f.blocks * kfusion::kReductionSize, "device ICP");
    f.partials = impl_->framePartials.as<double>();
  }
}

DeviceIcp::~DeviceIcp() = default;

IcpResult DeviceIcp::run(const std::array<double, 16>& initialPose, const Mat4& projectReference,
                         KernelTimer* timer) {
  Impl& m = *impl_;
  const std::shared_ptr<const Context>& context = m.kernels.context();
  context->makeCurrent();
  IcpDeviceState& in = *m.input.as<IcpDeviceState>();
  fillState(in, initialPose, m.icpThreshold);
  const Matrix4 view = plainMatrix(projectReference);
  std::memcpy(in.projectReference, view.m, sizeof view.m);
  const bool sync = timer && timer->mode() == TimingMode::sync;
  if (sync) {  // a graph cannot synchronise between its kernels
    m.enqueue([&](int kernel, auto&& step) {
      timer->begin(kernel);
      step();
      timer->end(kernel);
    });
  } else if (m.options.graph) {
    if (!m.exec) m.capture();
    rt::launch(m.exec, context->stream(), "device ICP graph");
  } else {
    m.enqueueMarked();
  }
  context->synchronize("device ICP");
  if (timer && !sync)
    for (size_t i = 0; i < m.intervalKernel.size(); ++i)
      timer->add(m.intervalKernel[i], double(rt::elapsedMs(m.marks[i], m.marks[i + 1], "device ICP timing")), 1);
  const IcpDeviceState& out = *m.output.as<IcpDeviceState>();
  IcpResult result;
  std::copy(out.pose, out.pose + 16, result.pose.begin());
  std::copy(out.reduction, out.reduction + kfusion::kReductionSize, result.reduction.begin());
  result.iterations = out.iterations;
  result.choleskySolves = out.solvePath[0];
  result.pseudoInverseSolves = out.solvePath[1];
  return result;
}

std::array<double, 16> deviceSolveStep(kfusion::Kernels& kernels, const kfusion::Reduction& reduction,
                                       const std::array<double, 16>& pose, float threshold, bool& converged,
                                       bool& cholesky) {
  CudaKFusionKernels& cuda = cudaKernels(kernels);
  const std::shared_ptr<const Context>& context = cuda.context();
  context->makeCurrent();
  DeviceMemory state(context, sizeof(IcpDeviceState), "device solve");
  PinnedMemory host(context, sizeof(IcpDeviceState), "device solve");
  IcpDeviceState& s = *host.as<IcpDeviceState>();
  fillState(s, pose, threshold);
  std::copy(reduction.begin(), reduction.end(), s.reduction);
  const rt::Stream stream = context->stream();
  rt::copyToDevice(state.get(), &s, sizeof s, stream, "device solve");
  rt::checkLaunch(cuda.table().solveOnce(stream, state.as<IcpDeviceState>(), 0), "device solve");
  rt::copyToHost(&s, state.get(), sizeof s, stream, "device solve");
  context->synchronize("device solve");
  converged = s.converged[0] != 0;
  cholesky = s.solvePath[0] == 1;
  std::array<double, 16> result;
  std::copy(s.pose, s.pose + 16, result.begin());
  return result;
}

}  // namespace slamperf::cuda
