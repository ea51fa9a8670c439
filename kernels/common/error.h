// The one exception type for what the user can fix or must know: a bad input or an unavailable
// resource. Its message is meant for the user and names the file, line, key or device.
#pragma once

#include <stdexcept>

namespace slamperf {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace slamperf
