#include "registry.h"

#include <fmt/format.h>

namespace slamperf {

const KernelsEntry* BackendRegistry::find(const std::string& set, const std::string& backend) const {
  for (const KernelsEntry& k : kernels_)
    if (k.set == set && k.backend == backend) return &k;
  return nullptr;
}

ParamSpec gpuDeviceParam() {
  return {"device", ParamType::text, "", 0, 0,
          "GPU backends: the device, by index or a substring of its name (empty: the first GPU, else the first)"};
}

const BackendRegistry& backendRegistry() {
  static const BackendRegistry registry = [] {
    BackendRegistry r;
    registerCudaBackend(r);
    registerOpenclBackend(r);
    registerOpenmpBackend(r);
    registerCppBackend(r);
    return r;
  }();
  return registry;
}

std::vector<BackendStatus> listBackends() {
  std::vector<BackendStatus> list;
  for (const BackendEntry& b : backendRegistry().backends()) list.push_back(b.status());
  return list;
}

bool canRun(const std::string& set, const std::string& backend, std::string* why) {
  const BackendRegistry& registry = backendRegistry();
  std::vector<std::string> names;
  for (const BackendEntry& b : registry.backends()) {
    names.push_back(b.name);
    if (b.name != backend) continue;
    const BackendStatus status = b.status();
    std::string reason;
    if (!status.available)
      reason = fmt::format("backend '{}' is unavailable: {}", backend, status.detail);
    else if (!registry.find(set, backend))
      reason = fmt::format("backend '{}' does not implement kernel set '{}'", backend, set);
    if (why) *why = reason;
    return reason.empty();
  }
  if (why) *why = fmt::format("unknown backend '{}' (known: {})", backend, fmt::join(names, ", "));
  return false;
}

std::string bestBackend(const std::string& set) {
  const std::vector<BackendStatus> backends = listBackends();
  const BackendRegistry& registry = backendRegistry();
  for (const auto& b : backends)
    if (b.available && b.gpu && registry.find(set, b.name)) return b.name;
  for (const char* cpu : {"openmp", "cpp"})
    for (const auto& b : backends)
      if (b.available && b.name == cpu && registry.find(set, b.name)) return b.name;
  return "cpp";
}

std::vector<std::string> deviceDescriptions() {
  std::vector<std::string> lines;
  for (const BackendEntry& b : backendRegistry().backends())
    if (b.devices)
      for (std::string& line : b.devices()) lines.push_back(std::move(line));
  return lines;
}

std::vector<ParamSpec> backendParamSpecs(const std::string& set) {
  std::vector<ParamSpec> specs;
  const auto addNew = [&](const std::vector<ParamSpec>& from) {
    for (const ParamSpec& s : from) {
      bool known = false;
      for (const ParamSpec& have : specs) known |= have.name == s.name;  // "device" is every GPU backend's
      if (!known) specs.push_back(s);
    }
  };
  for (const BackendEntry& b : backendRegistry().backends()) addNew(b.params);
  for (const KernelsEntry& k : backendRegistry().kernels())
    if (k.set == set) addNew(k.params);
  return specs;
}

std::unique_ptr<SetKernels> makeSetKernels(const std::string& set, const std::string& backend,
                                           const ParamSet& params) {
  std::string why;
  if (!canRun(set, backend, &why)) throw Error(why);
  const KernelsEntry* entry = backendRegistry().find(set, backend);
  if (!entry->make) throw Error(fmt::format("backend '{}' is not compiled in", backend));
  return entry->make(params);
}

}  // namespace slamperf
