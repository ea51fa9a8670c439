#include "report.h"

#include <algorithm>
#include <filesystem>
#include <ostream>

#include <fmt/format.h>

#include "files.h"
#include "input_file.h"

namespace slamperf {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

AccuracyReport evaluateAccuracy(const Trajectory& groundTruth, const Trajectory& estimate,
                                TrajectoryAlignment alignment) {
  AccuracyReport acc;
  acc.groundTruthPoses = groundTruth.size();
  acc.alignment = alignment;
  if (groundTruth.empty()) {
    acc.ateUnavailable = acc.rpeUnavailable = "the dataset has no ground truth";
    return acc;
  }
  try {
    acc.ate = absoluteTrajectoryError(groundTruth, estimate, 0.02, alignment);
  } catch (const Error& e) {
    acc.ateUnavailable = e.what();
  }
  try {
    acc.rpe = relativePoseError(groundTruth, estimate);
  } catch (const Error& e) {
    acc.rpeUnavailable = e.what();
  }
  return acc;
}

namespace {

// Statistics of no frames are null, not zeros that could pass for measurements.
ojson statsJson(const SampleStats& s) {
  auto value = [&](double v) { return s.count ? ojson(v) : ojson(nullptr); };
  return {{"frames", s.count},      {"mean_ms", value(s.mean)}, {"median_ms", value(s.median)},
          {"min_ms", value(s.min)}, {"max_ms", value(s.max)},   {"total_ms", value(s.total)}};
}

ojson itemsJson(const std::vector<TimedItem>& items) {
  ojson j = ojson::object();
  for (const auto& item : items) {
    ojson entry = {{"calls", item.calls}};
    entry.update(statsJson(item.ms));
    j[item.name] = entry;
  }
  return j;
}

ojson timingJson(const TimingSummary& t) {
  return {{"kernels", itemsJson(t.kernels)},
          {"stages", itemsJson(t.stages)},
          {"computation", statsJson(t.computation)},
          {"host_wall", statsJson(t.hostWall)},
          {"read", statsJson(t.read)}};
}

ojson fpsJson(const TimingSummary& t) {
  auto fps = [](const SampleStats& s) {
    return s.count && s.mean > 0 ? ojson(1000.0 / s.mean) : ojson(nullptr);
  };
  return {{"computation", fps(t.computation)}, {"host_wall", fps(t.hostWall)}};
}

ojson errorStatsJson(const ErrorStats& s, const std::string& unit) {
  return {{"rmse_" + unit, s.rmse}, {"mean_" + unit, s.mean}, {"median_" + unit, s.median},
          {"std_" + unit, s.std},   {"min_" + unit, s.min},   {"max_" + unit, s.max}};
}

ojson accuracyJson(const AccuracyReport& acc) {
  ojson j = {{"ground_truth_poses", acc.groundTruthPoses}};
  if (acc.ate) {
    ojson ate = {{"matched", acc.ate->matched},
                 {"alignment", acc.alignment == TrajectoryAlignment::planar ? "planar" : "rigid"}};
    ate.update(errorStatsJson(acc.ate->translation, "m"));
    j["ate"] = ate;
  } else {
    j["ate_unavailable"] = acc.ateUnavailable;
  }
  if (acc.rpe) {
    ojson rpe = {{"delta_s", acc.rpe->delta}, {"pairs", acc.rpe->pairs}};
    rpe.update(errorStatsJson(acc.rpe->translation, "m_per_s"));
    rpe.update(errorStatsJson(acc.rpe->rotation, "deg_per_s"));
    j["rpe"] = rpe;
  } else {
    j["rpe_unavailable"] = acc.rpeUnavailable;
  }
  return j;
}

ojson paramsJson(const ParamSet& params) {
  ojson j = ojson::object();
  for (const auto& spec : params.specs())
    j[spec.name] = {{"value", params.text(spec.name)}, {"default", params.isDefault(spec.name)}};
  return j;
}

template <class T>
ojson optionalJson(const std::optional<T>& v) {
  return v ? ojson(*v) : ojson(nullptr);
}

ojson datasetJson(const RunReport& r) {
  ojson j = {{"spec", r.datasetSpec},
             {"description", r.datasetDescription},
             {"frames_available", optionalJson(r.datasetFrames)},
             {"frame_limit", optionalJson(r.frameLimit)}};
  j["input_size"] = r.inputSize ? ojson::array({r.inputSize->x, r.inputSize->y}) : ojson(nullptr);
  if (r.camera)
    j["camera"] = {{"fx", r.camera->fx},
                   {"fy", r.camera->fy},
                   {"cx", r.camera->cx},
                   {"cy", r.camera->cy},
                   {"source", r.cameraSource}};
  else
    j["camera"] = nullptr;
  return j;
}

// How many frames have each of the set's flag columns set, in the layout's order.
std::vector<std::pair<std::string, size_t>> flagCounts(const RunReport& r) {
  std::vector<std::pair<std::string, size_t>> counts;
  for (size_t c = 0; c < r.layout.columns.size(); ++c) {
    if (r.layout.columns[c].kind != ColumnSpec::flag) continue;
    size_t n = 0;
    for (const auto& f : r.frames) n += c < f.columns.size() && f.columns[c] != 0;
    counts.emplace_back(r.layout.columns[c].name, n);
  }
  return counts;
}

size_t trackedFrames(const RunReport& r) {
  size_t tracked = 0;
  for (const auto& f : r.frames) tracked += f.tracked;
  return tracked;
}

ojson framesJson(const RunReport& r) {
  size_t warmup = 0;
  for (const auto& f : r.frames) warmup += f.warmup;
  ojson j = {{"processed", r.frames.size()},
             {"warmup", warmup},
             {"measured", r.frames.size() - warmup},
             {"tracked", trackedFrames(r)}};
  for (const auto& [name, count] : flagCounts(r)) j[name] = count;
  return j;
}

}  // namespace

ojson summaryJson(const RunReport& r) {
  ojson j;
  j["status"] = r.status;
  if (r.status != "complete") j["error"] = r.error;
  j["set"] = r.set;
  j["backend"] = r.backend;
  j["device"] = r.device ? ojson{{"backend", r.device->backend},
                                 {"name", r.device->name},
                                 {"description", r.device->description}}
                         : ojson(nullptr);
  j["machine"] = {{"hostname", r.machine.hostname},
                  {"cpu", r.machine.cpu},
                  {"logical_cores", r.machine.logicalCores},
                  {"memory_bytes", r.machine.memoryBytes}};
  j["build"] = {
      {"version", r.build.version}, {"compiler", r.build.compiler}, {"build_type", r.build.buildType}};
  j["started_utc"] = r.startedUtc;
  j["elapsed_s"] = r.elapsedS;
  j["configs"] = r.configs;
  j["dataset"] = datasetJson(r);
  j["params"] = r.params ? paramsJson(*r.params) : ojson(nullptr);
  j["timing"] = {{"mode", r.timing == TimingMode::sync ? "sync" : "events"},
                 {"warmup_frames", r.warmupFrames}};
  j["tracking_failed"] = r.trackingFailed;
  j["warnings"] = r.warnings;
  j["frames"] = framesJson(r);
  const TimingSummary measured = summarizeTiming(r.layout, r.frames, false);
  j.update(timingJson(measured));
  j["fps"] = fpsJson(measured);
  const TimingSummary warmup = summarizeTiming(r.layout, r.frames, true);
  if (warmup.frames > 0) j["warmup"] = timingJson(warmup);
  j["accuracy"] = accuracyJson(r.accuracy);
  return j;
}

void writeSummary(const std::string& path, const RunReport& report) {
  writeFileAtomic(path, summaryJson(report).dump(2) + "\n");
}

// ---- the console table at the end of a run --------------------------------------------------------

namespace {

void printTimingRow(std::ostream& out, const std::string& name, const std::string& calls,
                    const SampleStats& s, double computationTotal) {
  const std::string share =
      computationTotal > 0 ? fmt::format("{:.1f}%", 100.0 * s.total / computationTotal) : std::string("-");
  out << fmt::format("  {:<17} {:>7} {:>9.3f} {:>9.3f} {:>9.3f} {:>7}\n", name, calls, s.mean, s.median,
                     s.max, share);
}

void printAccuracy(std::ostream& out, const AccuracyReport& acc) {
  if (acc.ate)
    out << fmt::format("ATE: rmse {:.4f} m, mean {:.4f} m, max {:.4f} m over {} poses\n",
                       acc.ate->translation.rmse, acc.ate->translation.mean, acc.ate->translation.max,
                       acc.ate->matched);
  else
    out << "ATE: not available (" << acc.ateUnavailable << ")\n";
  if (acc.rpe)
    out << fmt::format("RPE over {} s: rmse {:.4f} m/s, {:.3f} deg/s ({} pairs)\n", acc.rpe->delta,
                       acc.rpe->translation.rmse, acc.rpe->rotation.rmse, acc.rpe->pairs);
  else
    out << "RPE: not available (" << acc.rpeUnavailable << ")\n";
}

}  // namespace

namespace {

void printTimingTable(std::ostream& out, const RunReport& r, const TimingSummary& t) {
  const double computationTotal = t.computation.total;
  out << fmt::format("  {:<17} {:>7} {:>9} {:>9} {:>9} {:>7}\n", "kernel", "calls", "mean ms", "median ms",
                     "max ms", "share");
  for (const auto& k : t.kernels)
    if (k.calls > 0) printTimingRow(out, k.name, std::to_string(k.calls), k.ms, computationTotal);
  out << fmt::format("  {:<17}\n", "stage");
  for (size_t s = 0; s < t.stages.size(); ++s) {
    const auto& stage = t.stages[s];
    if (stage.ms.count == 0) continue;
    const std::string name = r.layout.inComputation[s] ? stage.name : stage.name + " *";
    printTimingRow(out, name, std::to_string(stage.calls), stage.ms, computationTotal);
  }
  printTimingRow(out, "computation", "", t.computation, computationTotal);
  printTimingRow(out, "host wall", "", t.hostWall, 0);
  out << "  (times per frame in which the kernel or stage ran; * = not part of the computation)\n";
  if (t.computation.mean > 0 && t.hostWall.mean > 0)
    out << fmt::format("fps: {:.2f} by computation, {:.2f} by host wall time\n", 1000.0 / t.computation.mean,
                       1000.0 / t.hostWall.mean);
}

}  // namespace

void printRunTable(std::ostream& out, const RunReport& r) {
  const TimingSummary t = summarizeTiming(r.layout, r.frames, false);
  out << fmt::format("{} on {} ({}), {}\n", r.set, r.backend, r.device ? r.device->name : "no device",
                     r.datasetDescription);
  out << fmt::format("{} frames measured, {} warm-up; timing: {}\n", t.frames, r.frames.size() - t.frames,
                     r.timing == TimingMode::sync ? "sync" : "events");
  if (t.frames > 0)
    printTimingTable(out, r, t);
  else if (r.frames.empty())
    out << "no frames measured: the dataset gave none\n";
  else
    out << fmt::format("no frames measured: all {} processed frames were warm-up (--warmup {})\n",
                       r.frames.size(), r.warmupFrames);
  std::string flags;
  for (const auto& [name, count] : flagCounts(r)) flags += fmt::format(", {} {}", name, count);
  out << fmt::format("tracked {} of {} frames{}\n", trackedFrames(r), r.frames.size(), flags);
  printAccuracy(out, r.accuracy);
}

// ---- slamperf report: runs side by side ------------------------------------------------------------

namespace {

struct RunColumn {
  std::string name;
  ojson summary;  // ordered: kernels stay in pipeline order
};

RunColumn loadRun(const std::string& dir) {
  const fs::path path = fs::path(dir) / "summary.json";
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(path, ec)))
    throw Error(fmt::format("{}: no summary.json here (is it a run folder?)", dir));
  const std::string text = readInputFile(path.string());
  RunColumn run;
  try {
    run.summary = ojson::parse(text);
  } catch (const ojson::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
  if (!run.summary.is_object()) throw Error(fmt::format("{}: not a run summary", path.string()));
  fs::path name = fs::path(dir).lexically_normal();
  if (name.filename().empty()) name = name.parent_path();
  run.name = name.filename().string();
  return run;
}

// The number at a JSON pointer, when there is one.
std::optional<double> numberAt(const ojson& j, const std::string& pointer) {
  const ojson::json_pointer p(pointer);
  if (!j.contains(p) || !j.at(p).is_number()) return std::nullopt;
  return j.at(p).get<double>();
}

std::string textAt(const ojson& j, const std::string& pointer) {
  const ojson::json_pointer p(pointer);
  if (!j.contains(p)) return "-";
  const auto& v = j.at(p);
  return v.is_string() ? v.get<std::string>() : v.is_null() ? "-" : v.dump();
}

using Table = std::vector<std::vector<std::string>>;

void addTextRow(Table& table, const std::string& label, const std::vector<RunColumn>& runs,
                const std::string& pointer) {
  std::vector<std::string> row = {label};
  for (const auto& run : runs) row.push_back(textAt(run.summary, pointer));
  table.push_back(row);
}

// A numeric row: each run's value and, after the first, its ratio to the first run's value.
void addNumberRow(Table& table, const std::string& label, const std::vector<RunColumn>& runs,
                  const std::string& pointer, int decimals) {
  std::vector<std::string> row = {label};
  const std::optional<double> first = numberAt(runs[0].summary, pointer);
  for (size_t i = 0; i < runs.size(); ++i) {
    const std::optional<double> v = numberAt(runs[i].summary, pointer);
    std::string cell = v ? fmt::format("{:.{}f}", *v, decimals) : "-";
    if (i > 0 && v && first && *first != 0) cell += fmt::format(" (x{:.2f})", *v / *first);
    row.push_back(cell);
  }
  table.push_back(row);
}

void printTable(std::ostream& out, const Table& table) {
  std::vector<size_t> widths;
  for (const auto& row : table)
    for (size_t c = 0; c < row.size(); ++c) {
      if (widths.size() <= c) widths.push_back(0);
      widths[c] = std::max(widths[c], row[c].size());
    }
  for (const auto& row : table) {
    std::string line;
    for (size_t c = 0; c < row.size(); ++c)
      line += c == 0 ? fmt::format("{:<{}}", row[c], widths[c]) : fmt::format("  {:>{}}", row[c], widths[c]);
    out << line << '\n';
  }
}

// Kernel names in the order the runs list them, each once.
std::vector<std::string> kernelNames(const std::vector<RunColumn>& runs) {
  std::vector<std::string> names;
  for (const auto& run : runs) {
    if (!run.summary.contains("kernels") || !run.summary["kernels"].is_object()) continue;
    for (const auto& item : run.summary["kernels"].items())
      if (std::find(names.begin(), names.end(), item.key()) == names.end()) names.push_back(item.key());
  }
  return names;
}

// JSON pointers escape '/' and '~'; kernel names have neither, but be safe.
std::string pointerToken(std::string name) {
  std::string escaped;
  for (char c : name) escaped += c == '~' ? "~0" : c == '/' ? "~1" : std::string(1, c);
  return escaped;
}

}  // namespace

void compareRuns(std::ostream& out, const std::vector<std::string>& runDirs) {
  if (runDirs.empty()) throw Error("report: name at least one run folder");
  std::vector<RunColumn> runs;
  for (const auto& dir : runDirs) runs.push_back(loadRun(dir));
  Table table;
  std::vector<std::string> header = {"run"};
  for (const auto& run : runs) header.push_back(run.name);
  table.push_back(header);
  addTextRow(table, "status", runs, "/status");
  addTextRow(table, "set", runs, "/set");
  addTextRow(table, "backend", runs, "/backend");
  addTextRow(table, "device", runs, "/device/name");
  addTextRow(table, "dataset", runs, "/dataset/spec");
  addTextRow(table, "timing", runs, "/timing/mode");
  addNumberRow(table, "frames measured", runs, "/frames/measured", 0);
  addNumberRow(table, "frames tracked", runs, "/frames/tracked", 0);
  table.push_back({"mean ms per frame"});
  for (const auto& name : kernelNames(runs))
    addNumberRow(table, "  " + name, runs, "/kernels/" + pointerToken(name) + "/mean_ms", 3);
  addNumberRow(table, "  computation", runs, "/computation/mean_ms", 3);
  addNumberRow(table, "  host wall", runs, "/host_wall/mean_ms", 3);
  addNumberRow(table, "fps (computation)", runs, "/fps/computation", 2);
  addNumberRow(table, "fps (host wall)", runs, "/fps/host_wall", 2);
  addNumberRow(table, "ATE rmse m", runs, "/accuracy/ate/rmse_m", 4);
  addNumberRow(table, "RPE rmse m/s", runs, "/accuracy/rpe/rmse_m_per_s", 4);
  addNumberRow(table, "RPE rmse deg/s", runs, "/accuracy/rpe/rmse_deg_per_s", 3);
  for (auto& row : table) row.resize(header.size());
  printTable(out, table);
  if (runs.size() > 1) out << "(xR: the run's value divided by the first run's)\n";
}

}  // namespace slamperf
