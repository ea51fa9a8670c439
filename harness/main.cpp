// slamperf's entry point: everything is in the harness library (program.h, cli.h).
#include "program.h"

int main(int argc, char** argv) { return slamperf::runProgram(argc, argv, "slamperf"); }
