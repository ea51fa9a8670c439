// A program on the harness: slamperf itself (harness/main.cpp) and peer programs that add their
// own kernel set first (bench/opencv_odometry.cpp). Runs the command line (cli.h); errors become
// one line on stderr, "<program>: error: ...", and an exit code: 2 for bad input, 128 + the
// signal's number for an interrupt (as a shell reports a process the signal killed), 1 for an
// internal error.
#pragma once

namespace slamperf {

int runProgram(int argc, char** argv, const char* program);

// The running program's name as its messages start ("slamperf: warning: ..."): the one runProgram
// was given, "slamperf" before (tests driving the library).
const char* programName();

}  // namespace slamperf
