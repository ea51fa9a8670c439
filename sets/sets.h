// The kernel sets of this build: one descriptor function per set (sets/<set>.cpp), listed once in
// sets.cpp. See harness/kernel_set.h for what a descriptor says.
#pragma once

#include "kernel_set.h"

namespace slamperf {

KernelSetDescriptor kfusionSet();
KernelSetDescriptor dnaslamSet();
KernelSetDescriptor pfslamSet();

}  // namespace slamperf
