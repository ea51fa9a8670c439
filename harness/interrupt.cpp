#include "interrupt.h"

#include <signal.h>
#include <string.h>

#include <atomic>

#include <fmt/format.h>

namespace slamperf {
namespace {

constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};

std::atomic<int> gPending{0};
static_assert(std::atomic<int>::is_always_lock_free, "read and written in a signal handler");

extern "C" void onInterrupt(int signal) {
  int none = 0;
  if (gPending.compare_exchange_strong(none, signal)) return;
  // A second signal: the user insists; end as the default action would.
  ::signal(signal, SIG_DFL);
  ::raise(signal);
}

}  // namespace

Interrupted::Interrupted(int signal)
    : Error(fmt::format("interrupted by SIG{} (signal {})", sigabbrev_np(signal), signal)), signal_(signal) {}

void installInterruptHandlers() {
  struct sigaction action {};
  action.sa_handler = onInterrupt;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // a read interrupted by the signal goes on; the run stops after it
  for (int signal : kSignals) {
    struct sigaction previous {};
    // A signal ignored from the start stays ignored: `nohup slamperf ...` must survive a closed terminal.
    if (sigaction(signal, nullptr, &previous) == 0 && previous.sa_handler == SIG_IGN) continue;
    sigaction(signal, &action, nullptr);
  }
}

int pendingInterrupt() { return gPending.load(); }

void stopIfInterrupted() {
  if (const int signal = pendingInterrupt()) throw Interrupted(signal);
}

}  // namespace slamperf
