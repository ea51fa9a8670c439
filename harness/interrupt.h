// Ctrl-C, a kill and a closed terminal (SIGINT, SIGTERM, SIGHUP) end slamperf at the next point
// where stopping loses nothing: a run stops at a frame boundary and writes everything computed.
// The handlers are installed once, at program start, so an interrupt during the first seconds of
// a run (opening the dataset, allocating the volume) is deferred like any other instead of killing
// the process. A second signal while the first is pending kills at once (the default action), so a
// process stuck in a read can still be stopped. A signal ignored when slamperf starts (nohup, a
// background job) stays ignored.
#pragma once

#include "common/error.h"

namespace slamperf {

// Thrown where a pending interrupt is noticed; main() exits with 128 + the signal's number, as a
// shell reports a process killed by it.
class Interrupted : public Error {
 public:
  explicit Interrupted(int signal);
  int signal() const { return signal_; }

 private:
  int signal_;
};

void installInterruptHandlers();
// The signal received and not yet acted on, or 0.
int pendingInterrupt();
// Throws Interrupted when a signal is pending.
void stopIfInterrupted();

}  // namespace slamperf
