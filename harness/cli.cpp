#include "cli.h"

#include <algorithm>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "commands.h"
#include "config.h"
#include "machine.h"
#include "program.h"
#include "report.h"

namespace slamperf {

// The synthetic room has 300 frames; at the default parameters (640x480, 256^3 voxels) a frame takes
// about 0.7 s of CPU time, so 40 frames (1.3 s of camera motion: enough for RPE over 1 s) keep the
// default run well under a minute on two cores, even busy ones.
constexpr size_t kDefaultRunFrames = 40;

RunOptions defaultRunOptions() {
  RunOptions options;
  options.set = "kfusion";
  options.dataset = "synthetic:room";
  options.frames = kDefaultRunFrames;
  return options;
}

namespace {

struct RunArguments {
  RunOptions options;
  std::string frames, warmup;  // checked by parseCount, which rejects what CLI11 would wrap (-3)
  std::string device;          // shorthand for --param device=...
};

void addRunCommand(CLI::App& app, RunArguments& args) {
  CLI::App* run = app.add_subcommand("run", "run a kernel set over a dataset and write a run folder");
  RunOptions& o = args.options;
  run->add_option("set", o.set, "kernel set (default: a config's `set`, else kfusion)");
  run->add_option("--backend,-b", o.backend, "backend (default: the best available; see `slamperf list`)");
  run->add_option("--dataset,-d", o.dataset,
                  "synthetic:<scene>[,opts], tum:<dir>, raw:<file> or carmen:<file> "
                  "(default: the set's, synthetic:room; pfslam: synthetic:office)");
  run->add_option("--config,-c", o.configs, "YAML config; repeatable, applied in order")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  run->add_option("--param,-p", o.params, "key=value, applied after the configs; repeatable")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  run->add_option("--frames,-n", args.frames, "frames to process, warm-up included (default: all)");
  run->add_option("--warmup,-w", args.warmup,
                  "leading frames run and recorded, but kept out of the statistics");
  run->add_option("--out,-o", o.out, "run folder (default: results/<set>-<backend>-<UTC time>)");
  run->add_flag("--force", o.force,
                "replace a previous run in the --out folder (its files go once the new run has results)");
  run->add_option("--device", args.device,
                  "GPU backends' device: an index or part of its name (as --param device=...; see `slamperf list`)");
  run->add_flag("--sync", o.sync, "time kernels with a device synchronisation after each (as SLAMBench)");
  run->add_flag("--renders", o.renders, "write the render images of rendered frames to renders/");
  run->add_flag("--quiet,-q", o.quiet, "no progress line, no table");
}

struct EvalArguments {
  std::string groundTruth, estimate;
  double maxTimeDiff = 0.02, delta = 1.0;
};

void addEvalCommand(CLI::App& app, EvalArguments& args) {
  CLI::App* eval = app.add_subcommand("eval", "ATE and RPE of a TUM-format trajectory against ground truth");
  eval->add_option("--gt", args.groundTruth, "ground-truth trajectory (TUM format)")->required();
  eval->add_option("--est", args.estimate, "estimated trajectory (TUM format)")->required();
  eval->add_option("--max-dt", args.maxTimeDiff, "largest time difference of an associated pose pair (s)")
      ->capture_default_str();
  eval->add_option("--delta", args.delta, "RPE interval (s)")->capture_default_str();
}

int usageError(const CLI::App& app, const CLI::ParseError& e) {
  std::string command = programName();
  for (const CLI::App* sub : app.get_subcommands()) command += " " + sub->get_name();
  std::cerr << fmt::format("{}: error: {} (see '{} --help')\n", programName(), e.what(), command);
  return 2;
}

}  // namespace

int runCommandLine(int argc, const char* const* argv) {
  if (argc <= 1) {
    runBenchmark(defaultRunOptions(), std::cout);
    return 0;
  }
  CLI::App app{
      "slamperf: benchmarks of SLAM kernels (KinectFusion, ...) on several backends.\n"
      "Without arguments: slamperf run kfusion on the best backend over synthetic:room (" +
          std::to_string(kDefaultRunFrames) + " frames).",
      programName()};
  app.set_version_flag("--version", fmt::format("{} {} ({}, {})", programName(), buildInfo().version,
                                                buildInfo().buildType, buildInfo().compiler));
  app.require_subcommand(1, 1);
  RunArguments run;
  addRunCommand(app, run);
  app.add_subcommand("list", "kernel sets, backends, datasets and parameters");
  EvalArguments eval;
  addEvalCommand(app, eval);
  std::vector<std::string> reportDirs;
  app.add_subcommand("report", "compare run folders side by side")
      ->add_option("runs", reportDirs, "run folders; ratios are to the first")
      ->required();
  const std::string first = argv[1];
  const std::vector<std::string> commands = {"run", "list", "eval", "report"};
  if (first[0] != '-' && std::find(commands.begin(), commands.end(), first) == commands.end()) {
    std::cerr << fmt::format(
        "{0}: error: unknown command '{1}' (known: run, list, eval, report; see '{0} --help')\n", programName(),
        first);
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    return usageError(app, e);
  }
  const std::string command = app.get_subcommands().front()->get_name();
  if (command == "run") {
    CLI::App* sub = app.get_subcommand("run");
    if (sub->count("--frames")) run.options.frames = parseCount(run.frames, "--frames", 1);
    if (sub->count("--warmup")) run.options.warmup = parseCount(run.warmup, "--warmup", 0);
    if (sub->count("--device")) run.options.params.push_back("device=" + run.device);
    runBenchmark(run.options, std::cout);
  } else if (command == "list") {
    listEverything(std::cout);
  } else if (command == "eval") {
    evaluateTrajectories(std::cout, eval.groundTruth, eval.estimate, eval.maxTimeDiff, eval.delta);
  } else if (command == "report") {
    compareRuns(std::cout, reportDirs);
  }
  return 0;
}

}  // namespace slamperf
