// The generic parts a kernel set plugs into: the backend registry's (set, backend) pairs and the
// set descriptors that the run driver, reports and `list` work from.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "datasets/dataset.h"
#include "kernel_set.h"
#include "registry.h"
#include "run.h"

namespace slamperf {
namespace {

TEST(Registry, EverySetIsImplementedByTheSerialReference) {
  for (const KernelSetDescriptor& set : kernelSets()) {
    std::string why;
    EXPECT_TRUE(canRun(set.name, "cpp", &why)) << set.name << ": " << why;
    EXPECT_NE(backendRegistry().find(set.name, "cpp"), nullptr) << set.name;
  }
}

TEST(Registry, PairsThatCannotRunSayWhy) {
  std::string why;
  EXPECT_FALSE(canRun("no_such_set", "cpp", &why));
  EXPECT_EQ(why, "backend 'cpp' does not implement kernel set 'no_such_set'");
  EXPECT_FALSE(canRun("kfusion", "vulkan", &why));
  EXPECT_NE(why.find("unknown backend 'vulkan' (known: cuda, opencl, openmp, cpp)"), std::string::npos) << why;
  EXPECT_THROW(makeSetKernels("no_such_set", "cpp", setParams("kfusion")), Error);
}

TEST(Registry, BackendParametersAreKnownToEveryBuildAndNamedOnce) {
  // cuda.icp is kfusion-on-cuda's own; openmp.* and device belong to the backends, for any set.
  std::set<std::string> names;
  for (const ParamSpec& s : backendParamSpecs("kfusion")) EXPECT_TRUE(names.insert(s.name).second) << s.name;
  for (const char* name : {"device", "cuda.fmad", "cuda.icp", "cuda.integrate", "openmp.schedule"})
    EXPECT_EQ(names.count(name), 1u) << name;
  std::set<std::string> otherSet;
  for (const ParamSpec& s : backendParamSpecs("no_such_set")) otherSet.insert(s.name);
  EXPECT_EQ(otherSet.count("cuda.icp"), 0u);
  EXPECT_EQ(otherSet.count("openmp.schedule"), 1u);
}

TEST(KernelSets, DescriptorsAreCompleteAndUnknownSetsListTheKnown) {
  std::set<std::string> names;
  for (const KernelSetDescriptor& set : kernelSets()) {
    EXPECT_TRUE(names.insert(set.name).second) << set.name;
    const KernelSetLayout& l = set.layout;
    EXPECT_EQ(l.set, set.name);
    ASSERT_EQ(l.kernels.size(), l.kernelStage.size()) << set.name;
    ASSERT_EQ(l.stages.size(), l.inComputation.size()) << set.name;
    for (int stage : l.kernelStage) EXPECT_LT(size_t(stage), l.stages.size()) << set.name;
    EXPECT_FALSE(set.params().empty()) << set.name;
    EXPECT_TRUE(set.start) << set.name;
    bool kindKnown = false;
    for (const DatasetKind& kind : datasetKinds()) kindKnown |= kind.name == set.datasetKind;
    EXPECT_TRUE(kindKnown) << set.name << " reads '" << set.datasetKind << "'";
  }
  try {
    kernelSet("no_such_set");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown kernel set 'no_such_set' (known: kfusion"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace slamperf
