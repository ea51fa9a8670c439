// Which backends a test or benchmark runs on, from the registry's list: a backend that is not
// available here (not compiled in, no device) stays in the list of those to test, so that it shows
// as skipped with its reason instead of silently missing.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "backend_status.h"
#include "registry.h"

namespace slamperf::testkit {

// Every backend the registry knows, available or not, best first; `except` (the reference the
// others are compared with) left out.
inline std::vector<std::string> backendNames(const std::string& except = "") {
  std::vector<std::string> names;
  for (const BackendStatus& b : listBackends())
    if (b.name != except) names.push_back(b.name);
  return names;
}

// The backends that can run here, best first: what a benchmark measures.
inline std::vector<std::string> availableBackends() {
  std::vector<std::string> names;
  for (const BackendStatus& b : listBackends())
    if (b.available) names.push_back(b.name);
  return names;
}

// Why `backend` cannot run here ("backend opencl: no OpenCL platform", "unknown backend x"), or
// nothing when it can.
inline std::optional<std::string> unavailableReason(const std::string& backend) {
  for (const BackendStatus& b : listBackends())
    if (b.name == backend) {
      if (b.available) return std::nullopt;
      return "backend " + b.name + ": " + b.detail;
    }
  return "unknown backend " + backend;
}

}  // namespace slamperf::testkit
