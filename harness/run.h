// `slamperf run`: the benchmark driver. It resolves the run's settings (command line over configs
// over defaults), claims the run folder (run_folder.h), then reads the dataset frame by frame,
// drives the set's pipeline, records every kernel's time per frame and writes the run folder as it
// goes:
//   frames.csv       one row per frame, appended and flushed as each finishes
//   trajectory.txt   the estimated poses in TUM format, written at the end (also on error)
//   groundtruth.txt  the dataset's ground truth over the processed frames, when it has one
//   summary.json     settings, machine, device, build, statistics, accuracy, warnings; at the end
//   renders/         PNGs of the render images, with --renders
// A failure after the folder is taken over still writes everything processed so far, with
// summary.json's status "failed" and the error, then throws the error on. An interrupt (Ctrl-C,
// SIGTERM, SIGHUP; interrupt.h) ends the run the same way at the next frame boundary.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "common/params.h"

namespace slamperf {

struct RunOptions {
  std::string set;                   // empty: a config's `set`, else kfusion
  std::string backend;               // empty: a config's `backend`, else bestBackend()
  std::string dataset;               // empty: a config's `dataset`, else the set's default (synthetic:room)
  std::vector<std::string> configs;  // YAML files, applied in order
  std::vector<std::string> params;   // "key=value", applied in order after the configs
  std::optional<size_t> frames;      // frames to process, warm-up included; empty: a config's, else all
  std::optional<size_t> warmup;      // leading frames kept out of the statistics; empty: a config's, else 0
  std::string out;                   // the run folder; empty: results/<set>-<backend>-<UTC yyyymmdd-HHMMSS>
  bool force = false;                // replace a previous run in `out` (once the new one has results)
  bool sync = false;                 // time with a device synchronisation after each kernel
  bool renders = false;              // write the render images of each rendered frame
  bool quiet = false;                // no progress line and no table
};

// The settings of a run after configs and the command line are merged and checked.
struct ResolvedRun {
  std::string set, backend;
  std::string dataset;  // the spec with the set's default options added (withDefaultOptions)
  std::optional<size_t> frames;
  size_t warmup = 0;
  std::vector<std::string> configs;
  ParamSet params;
};

// Merges and validates; throws Error (naming file:line or the key) before anything is written.
ResolvedRun resolveRun(const RunOptions& options);

// The kernel sets this build runs.
std::vector<std::string> knownSets();
// All parameters of a set: its own and the backends'. Throws Error for an unknown set.
ParamSet setParams(const std::string& set);

struct RunResult {
  std::string outDir;
  size_t framesProcessed = 0;
};

// Runs the benchmark, printing the table (unless quiet) to `console`. Throws Error on bad input;
// see the top of this file for what is written then.
RunResult runBenchmark(const RunOptions& options, std::ostream& console);

}  // namespace slamperf
