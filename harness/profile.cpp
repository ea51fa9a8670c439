#include "profile.h"

#include <fmt/format.h>

#include "common/error.h"
#include "files.h"

namespace slamperf {

std::vector<double> stageMs(const KernelSetLayout& layout, const FrameRecord& record) {
  std::vector<double> ms(layout.stages.size(), 0.0);
  for (size_t k = 0; k < layout.kernels.size(); ++k) ms[layout.kernelStage[k]] += record.kernelMs[k];
  return ms;
}

std::vector<bool> stageRan(const KernelSetLayout& layout, const FrameRecord& record) {
  std::vector<bool> ran(layout.stages.size(), false);
  for (size_t k = 0; k < layout.kernels.size(); ++k)
    if (record.kernelCalls[k] > 0) ran[layout.kernelStage[k]] = true;
  return ran;
}

double computationMs(const KernelSetLayout& layout, const FrameRecord& record) {
  const std::vector<double> stages = stageMs(layout, record);
  double total = 0;
  for (size_t s = 0; s < stages.size(); ++s)
    if (layout.inComputation[s]) total += stages[s];
  return total;
}

FramesCsv::FramesCsv(const std::string& path, KernelSetLayout layout)
    : path_(path), layout_(std::move(layout)), out_(path, std::ios::trunc) {
  if (!out_) throw Error(fmt::format("{}: cannot create file: {}", path_, systemReason()));
  out_ << header(layout_) << '\n' << std::flush;
}

void FramesCsv::append(const FrameRecord& record) {
  out_ << row(layout_, record) << '\n' << std::flush;
  if (!out_) throw Error(fmt::format("{}: cannot write: {}", path_, systemReason()));
}

std::string FramesCsv::header(const KernelSetLayout& layout) {
  std::string h = "frame,timestamp,warmup";
  for (const auto& k : layout.kernels) h += "," + k + "_ms";
  for (const auto& k : layout.kernels) h += "," + k + "_calls";
  for (const auto& s : layout.stages) h += "," + s + "_ms";
  h += ",computation_ms,read_ms,host_wall_ms,tx,ty,tz,qx,qy,qz,qw";
  h += ",tracked";
  for (const ColumnSpec& c : layout.columns) h += "," + c.name;
  return h;
}

std::string FramesCsv::row(const KernelSetLayout& layout, const FrameRecord& r) {
  std::string line = fmt::format("{},{:.6f},{:d}", r.frame, r.timestamp, int(r.warmup));
  for (double ms : r.kernelMs) line += fmt::format(",{:.4f}", ms);
  for (int calls : r.kernelCalls) line += fmt::format(",{}", calls);
  for (double ms : stageMs(layout, r)) line += fmt::format(",{:.4f}", ms);
  line += fmt::format(",{:.4f},{:.4f},{:.4f}", computationMs(layout, r), r.readMs, r.hostWallMs);
  const Eigen::Vector3d t = r.pose.translation();
  Eigen::Quaterniond q(r.pose.rotation());
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // one of the two equal quaternions, as TUM files do
  line += fmt::format(",{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}", t.x(), t.y(), t.z(), q.x(), q.y(),
                      q.z(), q.w());
  line += fmt::format(",{:d}", int(r.tracked));
  for (size_t c = 0; c < layout.columns.size(); ++c) {
    const double value = c < r.columns.size() ? r.columns[c] : 0.0;
    if (layout.columns[c].kind == ColumnSpec::real)
      line += fmt::format(",{:.6g}", value);
    else
      line += fmt::format(",{}", static_cast<long long>(value));
  }
  return line;
}

TimingSummary summarizeTiming(const KernelSetLayout& layout, const std::vector<FrameRecord>& records,
                              bool warmup) {
  const size_t kernels = layout.kernels.size(), stages = layout.stages.size();
  std::vector<std::vector<double>> kernelMs(kernels), stageSamples(stages);
  std::vector<long long> calls(kernels, 0);
  std::vector<double> computation, hostWall, read;
  for (const auto& r : records) {
    if (r.warmup != warmup) continue;
    for (size_t k = 0; k < kernels; ++k) {
      if (r.kernelCalls[k] == 0) continue;
      kernelMs[k].push_back(r.kernelMs[k]);
      calls[k] += r.kernelCalls[k];
    }
    const std::vector<double> ms = stageMs(layout, r);
    const std::vector<bool> ran = stageRan(layout, r);
    for (size_t s = 0; s < stages; ++s)
      if (ran[s]) stageSamples[s].push_back(ms[s]);
    computation.push_back(computationMs(layout, r));
    hostWall.push_back(r.hostWallMs);
    read.push_back(r.readMs);
  }
  TimingSummary summary;
  summary.frames = computation.size();
  for (size_t k = 0; k < kernels; ++k)
    summary.kernels.push_back({layout.kernels[k], calls[k], summarize(kernelMs[k])});
  for (size_t s = 0; s < stages; ++s) {
    long long stageCalls = 0;
    for (size_t k = 0; k < kernels; ++k)
      if (layout.kernelStage[k] == int(s)) stageCalls += calls[k];
    summary.stages.push_back({layout.stages[s], stageCalls, summarize(stageSamples[s])});
  }
  summary.computation = summarize(computation);
  summary.hostWall = summarize(hostWall);
  summary.read = summarize(read);
  return summary;
}

}  // namespace slamperf
