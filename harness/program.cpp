#include "program.h"

#include <cstdio>
#include <new>

#include "cli.h"
#include "common/error.h"
#include "interrupt.h"

namespace slamperf {

namespace {
const char* currentProgram = "slamperf";
}  // namespace

const char* programName() { return currentProgram; }

int runProgram(int argc, char** argv, const char* program) {
  currentProgram = program;
  installInterruptHandlers();
  try {
    const int status = runCommandLine(argc, argv);
    stopIfInterrupted();  // a command that finished anyway still reports the interrupt
    return status;
  } catch (const Interrupted& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return 128 + e.signal();
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", program, e.what());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: error: out of memory\n", program);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", program, e.what());
    return 1;
  }
  return 2;
}

}  // namespace slamperf
