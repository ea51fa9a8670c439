#include "sets/sets.h"

#include <fmt/format.h>

#include "datasets/dataset.h"

namespace slamperf {

const std::vector<KernelSetDescriptor>& kernelSets() {
  static const std::vector<KernelSetDescriptor> sets = {kfusionSet()};
  return sets;
}

const KernelSetDescriptor& kernelSet(const std::string& name) {
  std::vector<std::string> names;
  for (const KernelSetDescriptor& set : kernelSets()) {
    if (set.name == name) return set;
    names.push_back(set.name);
  }
  throw Error(fmt::format("unknown kernel set '{}' (known: {})", name, fmt::join(names, ", ")));
}

}  // namespace slamperf
