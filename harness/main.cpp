// slamperf's entry point: everything is in the harness library (cli.h); here only errors become
// one line on stderr and an exit code: 2 for bad input, 128 + the signal's number for an interrupt
// (as a shell reports a process the signal killed), 1 for an internal error.
#include <cstdio>
#include <new>

#include "cli.h"
#include "common/error.h"
#include "interrupt.h"

int main(int argc, char** argv) {
  slamperf::installInterruptHandlers();
  try {
    const int status = slamperf::runCommandLine(argc, argv);
    slamperf::stopIfInterrupted();  // a command that finished anyway still reports the interrupt
    return status;
  } catch (const slamperf::Interrupted& e) {
    std::fprintf(stderr, "slamperf: %s\n", e.what());
    return 128 + e.signal();
  } catch (const slamperf::Error& e) {
    std::fprintf(stderr, "slamperf: error: %s\n", e.what());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "slamperf: error: out of memory\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "slamperf: internal error: %s\n", e.what());
    return 1;
  }
  return 2;
}
