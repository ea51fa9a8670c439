// The backends, chosen by name at run time, and which kernel set each one runs. A backend registers
// itself (its status on this machine and its own parameters, e.g. openmp.schedule) and, for every
// set it implements, a factory with that pair's parameters (e.g. kfusion's cuda.icp). The harness
// asks for (set, backend) by name: a backend that is not compiled in, has no device, or does not
// implement the set is an Error that says which and how to get it, never a silent fallback.
//
// Registration is explicit: backends/<backend>/backend.cpp registers that backend and its sets;
// registry.cpp calls each backend's registration once, best backend first. Every backend's
// parameters are known to every build (a config written for a CUDA machine parses anywhere);
// only the factories and the device depend on what was compiled in.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "backend_status.h"
#include "common/device.h"
#include "common/error.h"
#include "common/params.h"

namespace slamperf {

struct BackendEntry {
  std::string name;
  std::function<BackendStatus()> status;
  std::vector<ParamSpec> params;                      // the backend's own, for every set
  std::function<std::vector<std::string>()> devices;  // one line per device it can see (may be empty)
};

// How one backend makes one set's kernels; `make` is empty when the backend is not compiled in.
struct KernelsEntry {
  std::string set, backend;
  std::vector<ParamSpec> params;  // this pair's own
  std::function<std::unique_ptr<SetKernels>(const ParamSet&)> make;
};

class BackendRegistry {
 public:
  void add(BackendEntry backend) { backends_.push_back(std::move(backend)); }
  void add(KernelsEntry kernels) { kernels_.push_back(std::move(kernels)); }
  const std::vector<BackendEntry>& backends() const { return backends_; }
  const std::vector<KernelsEntry>& kernels() const { return kernels_; }
  // The entry for (set, backend), or null when the backend does not implement the set.
  const KernelsEntry* find(const std::string& set, const std::string& backend) const;

 private:
  std::vector<BackendEntry> backends_;
  std::vector<KernelsEntry> kernels_;
};

// Every backend slamperf knows, best first, with what it implements.
const BackendRegistry& backendRegistry();

// Every backend, best first, with its status in this build on this machine.
std::vector<BackendStatus> listBackends();
// Whether `backend` implements `set` and can run it here; if not, `why` says why.
bool canRun(const std::string& set, const std::string& backend, std::string* why = nullptr);
// The default backend for a set: the first available GPU backend that implements it, else the
// best CPU one (openmp, then cpp; OpenCL on a CPU device such as PoCL comes after them).
std::string bestBackend(const std::string& set);
// Every device the backends can see, one line each, for `slamperf list`.
std::vector<std::string> deviceDescriptions();
// The parameters of the backends themselves and of every backend's pairing with `set`.
std::vector<ParamSpec> backendParamSpecs(const std::string& set);

// The kernels of `set` on `backend`; throws Error when canRun says no.
std::unique_ptr<SetKernels> makeSetKernels(const std::string& set, const std::string& backend,
                                           const ParamSet& params);
// The same, as the set's own interface (kfusion::Kernels, ...).
template <class Kernels>
std::unique_ptr<Kernels> makeKernels(const std::string& set, const std::string& backend, const ParamSet& params) {
  std::unique_ptr<SetKernels> kernels = makeSetKernels(set, backend, params);
  if (!dynamic_cast<Kernels*>(kernels.get()))
    throw Error("backend '" + backend + "' registered kernels of another interface for set '" + set + "'");
  return std::unique_ptr<Kernels>(static_cast<Kernels*>(kernels.release()));
}

// The `device` parameter every GPU backend takes.
ParamSpec gpuDeviceParam();

// Each backend's registration (backends/<backend>/backend.cpp).
void registerCudaBackend(BackendRegistry& registry);
void registerOpenclBackend(BackendRegistry& registry);
void registerOpenmpBackend(BackendRegistry& registry);
void registerCppBackend(BackendRegistry& registry);

}  // namespace slamperf
