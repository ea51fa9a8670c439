// What a backend is on this machine: available (and on which device) or not, and why not.
#pragma once

#include <string>

namespace slamperf {

struct BackendStatus {
  std::string name;
  bool available;
  std::string detail;  // the device when available, else the reason it is not
  bool gpu = false;    // runs on a GPU (known once available)
};

}  // namespace slamperf
