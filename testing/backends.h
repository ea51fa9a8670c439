// Which backends a test or benchmark of a kernel set runs on, from the registry's list: a backend
// that cannot run the set here (not compiled in, no device, the set not implemented yet) stays in
// the list of those to test, so that it shows as skipped with its reason instead of silently
// missing.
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

// The backends that can run `set` here, best first: what a benchmark measures.
inline std::vector<std::string> availableBackends(const std::string& set) {
  std::vector<std::string> names;
  for (const BackendStatus& b : listBackends())
    if (canRun(set, b.name)) names.push_back(b.name);
  return names;
}

// Why `backend` cannot run `set` here ("backend 'opencl' is unavailable: no OpenCL platform ...",
// "unknown backend 'x' ..."), or nothing when it can.
inline std::optional<std::string> unavailableReason(const std::string& set, const std::string& backend) {
  std::string why;
  if (canRun(set, backend, &why)) return std::nullopt;
  return why;
}

}  // namespace slamperf::testkit
