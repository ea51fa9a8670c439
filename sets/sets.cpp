#include "sets/sets.h"

#include <fmt/format.h>

#include "datasets/dataset.h"

namespace slamperf {

namespace {

std::vector<KernelSetDescriptor>& sets() {
  static std::vector<KernelSetDescriptor> all = {kfusionSet(), dnaslamSet(), pfslamSet()};
  return all;
}

}  // namespace

const std::vector<KernelSetDescriptor>& kernelSets() { return sets(); }

void addKernelSet(KernelSetDescriptor set) { sets().push_back(std::move(set)); }

const KernelSetDescriptor& kernelSet(const std::string& name) {
  std::vector<std::string> names;
  for (const KernelSetDescriptor& set : kernelSets()) {
    if (set.name == name) return set;
    names.push_back(set.name);
  }
  throw Error(fmt::format("unknown kernel set '{}' (known: {})", name, fmt::join(names, ", ")));
}

}  // namespace slamperf
