#include "commands.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <ostream>

#include <fmt/format.h>

#include "datasets/dataset.h"
#include "kernel_set.h"
#include "metrics.h"
#include "registry.h"
#include "run.h"
#include "trajectory.h"

namespace slamperf {
namespace fs = std::filesystem;

std::string dataFolder() {
  if (const char* env = std::getenv("SLAMPERF_DATA"); env && *env) return env;
  return fs::is_directory("../shared/data") ? "../shared/data" : "";
}

std::vector<std::string> findSequences(const std::string& folder) {
  std::vector<std::string> specs;
  std::error_code ec;
  if (folder.empty() || !fs::is_directory(folder, ec)) return specs;
  fs::recursive_directory_iterator it(folder, fs::directory_options::skip_permission_denied, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    if (it->is_directory(ec)) {
      if (fs::exists(p / "depth.txt") || fs::exists(p / "associations.txt")) {
        specs.push_back("tum:" + p.string());
        it.disable_recursion_pending();  // a sequence's own subfolders (rgb/, depth/) hold no sequences
      } else if (it.depth() >= 2) {
        it.disable_recursion_pending();
      }
    } else if (p.extension() == ".raw") {
      specs.push_back("raw:" + p.string());
    }
  }
  std::sort(specs.begin(), specs.end());
  return specs;
}

namespace {

void listSets(std::ostream& out) {
  out << "kernel sets (stage: kernels):\n";
  for (const KernelSetDescriptor& set : kernelSets()) {
    std::string defaults;
    for (const DatasetOption& o : set.datasetDefaults) defaults += fmt::format(",{}={}", o.key, o.value);
    out << fmt::format("  {:<8} {} (reads {} datasets{})\n", set.name, set.description, set.datasetKind,
                       defaults.empty() ? "" : "; default options " + defaults.substr(1));
    const KernelSetLayout& layout = set.layout;
    for (size_t stage = 0; stage < layout.stages.size(); ++stage) {
      std::vector<std::string> kernels;
      for (size_t k = 0; k < layout.kernels.size(); ++k)
        if (layout.kernelStage[k] == int(stage)) kernels.push_back(layout.kernels[k]);
      out << fmt::format("    {:<14} {}\n", layout.stages[stage] + ":", fmt::join(kernels, ", "));
    }
  }
}

void listBackendStatus(std::ostream& out) {
  out << "backends (a set's default: a GPU backend when there is one, else openmp):\n";
  for (const auto& b : listBackends())
    out << fmt::format("  {:<8}  {:<11}  {}\n", b.name, b.available ? "available" : "unavailable", b.detail);
  const std::vector<std::string> devices = deviceDescriptions();
  if (!devices.empty()) out << "devices:\n";
  for (const auto& line : devices) out << "  " << line << "\n";
}

// Sets by backends: "yes" where the pair runs here, else why not; each set's default backend.
void listMatrix(std::ostream& out) {
  const std::vector<BackendStatus> backends = listBackends();
  size_t width = 9;
  for (const KernelSetDescriptor& set : kernelSets()) width = std::max(width, set.name.size());
  out << fmt::format("{:<{}}", "set", width + 1);
  for (const auto& b : backends) out << fmt::format(" {:<16}", b.name);
  out << " default\n";
  for (const KernelSetDescriptor& set : kernelSets()) {
    out << fmt::format("{:<{}}", set.name, width + 1);
    if (!set.ownBackend.empty()) {
      out << fmt::format(" runs on {} only (a peer's set)\n", set.ownBackend);
      continue;
    }
    for (const auto& b : backends) {
      std::string cell = "yes";
      if (!backendRegistry().find(set.name, b.name))
        cell = "not implemented";
      else if (!b.available)
        cell = b.detail.rfind("not compiled in", 0) == 0 ? "not compiled in" : "no device";
      out << fmt::format(" {:<16}", cell);
    }
    out << " " << bestBackend(set.name) << '\n';
  }
}

void listDatasets(std::ostream& out) {
  out << "datasets:\n";
  for (const DatasetKind& kind : datasetKinds()) {
    out << fmt::format("  {} ({}):\n", kind.name, kind.description);
    for (const std::string& spec : kind.specs) out << "    " << spec << '\n';
  }
  const std::string folder = dataFolder();
  if (folder.empty()) {
    out << "  sequences: none found (set SLAMPERF_DATA to a data folder)\n";
    return;
  }
  const std::vector<std::string> found = findSequences(folder);
  out << fmt::format("  sequences under {}:{}\n", folder, found.empty() ? " none" : "");
  for (const auto& spec : found) out << "    " << spec << '\n';
}

void listParams(std::ostream& out, const std::string& title, const std::vector<ParamSpec>& specs) {
  out << title << '\n';
  size_t width = 22;
  for (const auto& s : specs) width = std::max(width, s.name.size());
  for (const auto& s : specs) {
    const std::string value = s.defaultValue.empty() ? "(empty)" : s.defaultValue;
    out << fmt::format("  {:<{}} {:<13} {}\n  {:<{}} {:<13} {}\n", s.name, width, value, s.description, "", width,
                       "", typeName(s));
  }
}

}  // namespace

void listEverything(std::ostream& out) {
  listSets(out);
  out << '\n';
  listBackendStatus(out);
  out << '\n';
  listMatrix(out);
  out << '\n';
  listDatasets(out);
  for (const KernelSetDescriptor& set : kernelSets()) {
    out << '\n';
    listParams(out, set.name + " parameters (name, default, description / type):", set.params());
    if (!set.ownBackend.empty()) continue;
    out << '\n';
    listParams(out, set.name + " backend parameters:", backendParamSpecs(set.name));
  }
}

namespace {

// Seconds given to an option: finite, and >= 0 (or > 0 where zero makes no sense).
void checkSeconds(double value, const char* option, bool zeroAllowed) {
  if (std::isfinite(value) && (value > 0 || (zeroAllowed && value == 0))) return;
  throw Error(
      fmt::format("{} {}: expected a finite number of seconds {}", option, value, zeroAllowed ? ">= 0" : "> 0"));
}

Trajectory readPoses(const std::string& path) {
  Trajectory poses = readTumTrajectory(path);
  if (poses.empty()) throw Error(fmt::format("{}: no poses (the file is empty or holds only comments)", path));
  return poses;
}

}  // namespace

void evaluateTrajectories(std::ostream& out, const std::string& groundTruth, const std::string& estimate,
                          double maxTimeDiff, double delta) {
  checkSeconds(maxTimeDiff, "--max-dt", true);
  checkSeconds(delta, "--delta", false);
  const Trajectory gt = readPoses(groundTruth);
  const Trajectory est = readPoses(estimate);
  try {
    out << formatAte(absoluteTrajectoryError(gt, est, maxTimeDiff)) << std::flush;
  } catch (const Error& e) {
    throw Error(fmt::format("{} against {}: {}", estimate, groundTruth, e.what()));
  }
  // A trajectory shorter than delta still has its ATE: RPE is reported missing, as `run` does.
  try {
    out << formatRpe(relativePoseError(gt, est, delta, maxTimeDiff)) << std::flush;
  } catch (const Error& e) {
    out << fmt::format("rpe not available: {}; a --delta shorter than that span gives pose pairs\n", e.what())
        << std::flush;
  }
}

}  // namespace slamperf
