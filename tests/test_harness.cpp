// The slamperf program: config and --param parsing, the run folder of a short run, and every kind
// of bad input run through the real binary (exit code 2, one line naming the file/line or key,
// and for a failure mid-run the frames before it written out).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "config.h"
#include "datasets/dataset.h"
#include "image_io.h"
#include "kernel_set.h"
#include "profile.h"
#include "registry.h"
#include "report.h"
#include "run.h"
#include "run_support.h"
#include "trajectory.h"

namespace slamperf {
namespace {
namespace fs = std::filesystem;

using namespace slamperf::test;

// ---- configs ----------------------------------------------------------------------------------------

TEST(Config, NestedMapsFlattenToDottedKeysAndListsToCommaLists) {
  const ConfigFile c = parseConfigText(
      "params:\n"
      "  volume:\n"
      "    resolution: 128\n"
      "    size: [1, 2, 3]\n"
      "  icp.iterations: [3, 2]\n",
      "a.yaml");
  ASSERT_EQ(c.params.size(), 3u);
  EXPECT_EQ(c.params[0].key, "volume.resolution");
  EXPECT_EQ(c.params[0].value, "128");
  EXPECT_EQ(c.params[0].where, "a.yaml:3");
  EXPECT_EQ(c.params[1].key, "volume.size");
  EXPECT_EQ(c.params[1].value, "1,2,3");
  EXPECT_EQ(c.params[2].key, "icp.iterations");
  ParamSet params = setParams("kfusion");
  applyParams(params, c.params);
  EXPECT_EQ(params.integers("volume.resolution"), (std::vector<int>{128, 128, 128}));
  EXPECT_EQ(params.reals("volume.size"), (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(params.integers("icp.iterations"), (std::vector<int>{3, 2}));
}

TEST(Config, TopLevelSettings) {
  const ConfigFile c = parseConfigText(
      "set: kfusion\nbackend: cpp\ndataset: synthetic:office\nframes: 12\nwarmup: 0\n", "b.yaml");
  EXPECT_EQ(c.set.value_or(""), "kfusion");
  EXPECT_EQ(c.backend.value_or(""), "cpp");
  EXPECT_EQ(c.dataset.value_or(""), "synthetic:office");
  EXPECT_EQ(c.frames.value_or(0), 12u);
  EXPECT_EQ(c.warmup.value_or(99), 0u);
  EXPECT_TRUE(parseConfigText("", "empty.yaml").params.empty());
}

TEST(Config, UnknownTopLevelKeyNamesFileLineAndKey) {
  const std::string e = errorOf([] { parseConfigText("set: kfusion\n\nframse: 3\n", "c.yaml"); });
  EXPECT_CONTAINS(e, "c.yaml:3");
  EXPECT_CONTAINS(e, "'framse'");
}

TEST(Config, UnknownParameterNamesFileLineAndKey) {
  const ConfigFile c = parseConfigText("params:\n  mu: 0.2\n  volume:\n    resolutoin: 64\n", "d.yaml");
  ParamSet params = setParams("kfusion");
  const std::string e = errorOf([&] { applyParams(params, c.params); });
  EXPECT_CONTAINS(e, "d.yaml:4");
  EXPECT_CONTAINS(e, "'volume.resolutoin'");
}

TEST(Config, WrongTypesAreErrors) {
  ParamSet params = setParams("kfusion");
  const ConfigFile c = parseConfigText("params:\n  mu: fast\n", "e.yaml");
  const std::string e = errorOf([&] { applyParams(params, c.params); });
  EXPECT_CONTAINS(e, "e.yaml:2");
  EXPECT_CONTAINS(e, "'mu'");
  EXPECT_CONTAINS(e, "not a number");
  EXPECT_CONTAINS(errorOf([] { parseConfigText("frames: many\n", "f.yaml"); }), "f.yaml:1: 'frames'");
  EXPECT_CONTAINS(errorOf([] { parseConfigText("frames: -3\n", "f.yaml"); }), "f.yaml:1: 'frames'");
  EXPECT_CONTAINS(errorOf([] { parseConfigText("params: 5\n", "g.yaml"); }),
                  "g.yaml:1: 'params' must be a map");
  EXPECT_CONTAINS(errorOf([] { parseConfigText("backend: [a, b]\n", "h.yaml"); }), "h.yaml:1: 'backend'");
  EXPECT_CONTAINS(errorOf([] { parseConfigText("params:\n  icp:\n    iterations: [[1], 2]\n", "i.yaml"); }),
                  "i.yaml:3");
  EXPECT_CONTAINS(errorOf([] { parseConfigText("- a\n- b\n", "j.yaml"); }), "j.yaml:1");
}

TEST(Config, OutOfRangeValueNamesFileLineAndKey) {
  ParamSet params = setParams("kfusion");
  const ConfigFile c =
      parseConfigText("params:\n  compute_size_ratio: 2\n  volume: {resolution: 4}\n", "k.yaml");
  const std::string e = errorOf([&] { applyParams(params, c.params); });
  EXPECT_CONTAINS(e, "k.yaml:3");
  EXPECT_CONTAINS(e, "'volume.resolution'");
  EXPECT_CONTAINS(e, "out of range");
}

TEST(Config, YamlSyntaxErrorNamesFileAndLine) {
  const std::string e = errorOf([] { parseConfigText("set: kfusion\nparams:\n  mu: [1, 2\n", "l.yaml"); });
  EXPECT_CONTAINS(e, "l.yaml:");
  EXPECT_CONTAINS(e, "YAML syntax error");
  EXPECT_CONTAINS(errorOf([] { parseConfigText("a: 1\n b: 2\n", "m.yaml"); }), "m.yaml:2");
}

TEST(Config, MissingFileIsAnErrorNamingIt) {
  EXPECT_CONTAINS(errorOf([] { loadConfigFile("/nonexistent/x.yaml"); }), "/nonexistent/x.yaml");
}

TEST(Config, ShippedConfigsApply) {
  const std::string root = SLAMPERF_SOURCE_DIR;
  ParamSet defaults = setParams("kfusion");
  applyParams(defaults, loadConfigFile(root + "/configs/kfusion.yaml").params);
  for (const auto& spec : defaults.specs())
    EXPECT_TRUE(defaults.isDefault(spec.name))
        << "configs/kfusion.yaml differs from the default of " << spec.name;

  ParamSet slambench = setParams("kfusion");
  applyParams(slambench, loadConfigFile(root + "/configs/slambench_kfusion.yaml").params);
  EXPECT_EQ(slambench.integer("compute_size_ratio"), 2);
  EXPECT_EQ(slambench.integers("volume.resolution"), (std::vector<int>{256, 256, 256}));
  EXPECT_EQ(slambench.reals("volume.size"), (std::vector<double>{4.8, 4.8, 4.8}));
  EXPECT_EQ(slambench.integer("integration_rate"), 1);
  EXPECT_EQ(slambench.integer("rendering_rate"), 4);

  const ConfigFile tum = loadConfigFile(root + "/configs/datasets/tum_fr1_rpy.yaml");
  EXPECT_EQ(tum.dataset.value_or(""), "tum:../shared/data/tum/fr1_rpy_250");
  ParamSet camera = setParams("kfusion");
  applyParams(camera, tum.params);
  EXPECT_EQ(camera.reals("camera"), (std::vector<double>{517.3, 516.5, 318.6, 255.3}));
}

TEST(ParamArgument, KeyEqualsValue) {
  const ParamAssignment a = parseParamArgument("volume.resolution=128");
  EXPECT_EQ(a.key, "volume.resolution");
  EXPECT_EQ(a.value, "128");
  EXPECT_EQ(a.where, "--param");
  EXPECT_EQ(parseParamArgument("camera=").value, "");
  EXPECT_EQ(parseParamArgument("icp.iterations=3,2,1").value, "3,2,1");
  EXPECT_CONTAINS(errorOf([] { parseParamArgument("volume.resolution"); }), "key=value");
  EXPECT_CONTAINS(errorOf([] { parseParamArgument("=3"); }), "key=value");
  ParamSet params = setParams("kfusion");
  EXPECT_CONTAINS(errorOf([&] { applyParams(params, {parseParamArgument("mu=2")}); }),
                  "--param: parameter 'mu' = '2': 2 is out of range");
}

TEST(ResolveRun, CommandLineOverConfigsOverDefaults) {
  TempDir dir;
  writeText(dir / "a.yaml", "backend: cpp\nframes: 10\nwarmup: 2\nparams:\n  mu: 0.2\n  max_weight: 50\n");
  writeText(dir / "b.yaml", "params:\n  mu: 0.25\n");
  RunOptions options;
  options.configs = {dir / "a.yaml", dir / "b.yaml"};
  options.params = {"max_weight=60"};
  options.frames = 3;
  const ResolvedRun run = resolveRun(options);
  EXPECT_EQ(run.set, "kfusion");
  EXPECT_EQ(run.backend, "cpp");
  EXPECT_EQ(run.dataset, "synthetic:room");
  EXPECT_EQ(run.frames.value_or(0), 3u);
  EXPECT_EQ(run.warmup, 2u);
  EXPECT_DOUBLE_EQ(run.params.real("mu"), 0.25);
  EXPECT_DOUBLE_EQ(run.params.real("max_weight"), 60);
  EXPECT_TRUE(run.params.has("openmp.schedule"));  // the backends' parameters are in the same set

  RunOptions bare;
  EXPECT_EQ(resolveRun(bare).backend, bestBackend("kfusion"));
  EXPECT_FALSE(resolveRun(bare).frames.has_value());
}

// A set's dataset defaults apply under the spec's own options, and only where its scheme takes them.
TEST(ResolveRun, TheSetsDatasetDefaultsApplyUnderTheSpecsOwnOptions) {
  auto resolved = [](const std::string& set, const std::string& dataset) {
    RunOptions options;
    options.set = set;
    options.backend = "cpp";
    options.dataset = dataset;
    return resolveRun(options).dataset;
  };
  EXPECT_EQ(resolved("dnaslam", "tum:/data/fr1"), "tum:/data/fr1,undistort=yes,time=colour");
  EXPECT_EQ(resolved("dnaslam", "tum:/data/fr1,undistort=no"), "tum:/data/fr1,undistort=no,time=colour");
  EXPECT_EQ(resolved("dnaslam", "tum:/data/fr1,time=depth,undistort=no"), "tum:/data/fr1,time=depth,undistort=no");
  EXPECT_EQ(resolved("dnaslam", "synthetic:room,frames=3"), "synthetic:room,frames=3");
  EXPECT_EQ(resolved("dnaslam", "raw:/data/seq.raw"), "raw:/data/seq.raw");
  EXPECT_EQ(resolved("kfusion", "tum:/data/fr1"), "tum:/data/fr1") << "kfusion reads the frames as recorded";
  EXPECT_TRUE(kernelSet("kfusion").datasetDefaults.empty());
  // A config's dataset gets them too.
  TempDir dir;
  writeText(dir / "d.yaml", "set: dnaslam\ndataset: tum:/data/fr1,time=depth\n");
  RunOptions options;
  options.configs = {dir / "d.yaml"};
  options.backend = "cpp";
  EXPECT_EQ(resolveRun(options).dataset, "tum:/data/fr1,time=depth,undistort=yes");
}

TEST(ResolveRun, UnknownSetBackendAndMismatchedConfig) {
  RunOptions options;
  options.set = "orbslam";
  EXPECT_CONTAINS(errorOf([&] { resolveRun(options); }), "unknown kernel set 'orbslam' (known: kfusion, ");
  options.set = "";
  options.backend = "vulkan";
  EXPECT_CONTAINS(errorOf([&] { resolveRun(options); }), "unknown backend 'vulkan' (known: ");
  TempDir dir;
  writeText(dir / "p.yaml", "set: pfslam\n");
  RunOptions mismatch;
  mismatch.set = "kfusion";
  mismatch.configs = {dir / "p.yaml"};
  EXPECT_CONTAINS(errorOf([&] { resolveRun(mismatch); }), "p.yaml: the config is for set 'pfslam'");
}

// ---- the run folder ---------------------------------------------------------------------------------

TEST(RunFolder, ShortRunWritesFramesTrajectoryAndSummary) {
  TempDir dir;
  RunOptions options;
  options.set = "kfusion";
  options.dataset = "synthetic:room";
  options.params = {"volume.resolution=64", "compute_size_ratio=2"};
  options.frames = 5;
  options.out = dir / "run";
  options.quiet = true;
  std::ostringstream console;
  const RunResult result = runBenchmark(options, console);
  EXPECT_EQ(result.framesProcessed, 5u);
  EXPECT_EQ(result.outDir, dir / "run");

  const std::vector<std::string> csv = lines(readText(dir / "run/frames.csv"));
  ASSERT_EQ(csv.size(), 6u);
  const std::vector<std::string> header = split(csv[0], ',');
  ASSERT_GE(header.size(), 3u);
  EXPECT_EQ(header[0], "frame");
  EXPECT_EQ(header[1], "timestamp");
  EXPECT_EQ(header[2], "warmup");
  for (const char* column :
       {"acquire_ms", "integrate_ms", "renderVolume_ms", "track_calls", "preprocessing_ms", "rendering_ms",
        "computation_ms", "read_ms", "host_wall_ms", "tx", "qw", "tracked", "integrated", "rendered",
        "icp_iterations", "residual_m", "inlier_fraction"})
    EXPECT_NE(std::find(header.begin(), header.end(), column), header.end()) << column;
  EXPECT_EQ(header.size(), 3 + 14 * 2 + 5 + 3 + 7 + 6u);
  for (size_t i = 1; i < csv.size(); ++i) {
    const std::vector<std::string> row = split(csv[i], ',');
    ASSERT_EQ(row.size(), header.size()) << csv[i];
    EXPECT_EQ(row[0], std::to_string(i - 1));
  }

  const Trajectory trajectory = readTumTrajectory(dir / "run/trajectory.txt");
  ASSERT_EQ(trajectory.size(), 5u);
  EXPECT_NEAR(trajectory[4].time, 4.0 / 30, 1e-6);

  const nlohmann::json s = nlohmann::json::parse(readText(dir / "run/summary.json"));
  EXPECT_EQ(s["status"], "complete");
  EXPECT_FALSE(s.contains("error"));
  EXPECT_EQ(s["set"], "kfusion");
  EXPECT_EQ(s["backend"], bestBackend("kfusion"));
  EXPECT_EQ(s["device"]["backend"], bestBackend("kfusion"));
  EXPECT_GT(s["machine"]["logical_cores"].get<int>(), 0);
  EXPECT_FALSE(s["build"]["version"].get<std::string>().empty());
  EXPECT_EQ(s["dataset"]["spec"], "synthetic:room");
  EXPECT_EQ(s["params"]["volume.resolution"]["value"], "64,64,64");
  EXPECT_EQ(s["params"]["volume.resolution"]["default"], false);
  EXPECT_EQ(s["params"]["mu"]["default"], true);
  EXPECT_EQ(s["timing"]["mode"], "events");
  EXPECT_EQ(s["frames"]["processed"], 5);
  EXPECT_EQ(s["frames"]["measured"], 5);
  EXPECT_EQ(s["frames"]["tracked"], 5);
  const auto& integrate = s["kernels"]["integrate"];
  EXPECT_EQ(integrate["calls"], 5);  // the first four frames are always integrated, then every 2nd
  EXPECT_GT(integrate["mean_ms"].get<double>(), 0);
  EXPECT_LE(integrate["min_ms"].get<double>(), integrate["median_ms"].get<double>());
  EXPECT_LE(integrate["median_ms"].get<double>(), integrate["max_ms"].get<double>());
  EXPECT_NEAR(integrate["total_ms"].get<double>(), 5 * integrate["mean_ms"].get<double>(), 1e-6);
  EXPECT_EQ(s["kernels"]["track"]["frames"], 4);  // frame 0 defines the map, nothing to track against
  EXPECT_EQ(s["kernels"].size(), 14u);
  EXPECT_EQ(s["stages"].size(), 5u);
  EXPECT_GT(s["computation"]["mean_ms"].get<double>(), 0);
  EXPECT_GT(s["fps"]["computation"].get<double>(), 0);
  EXPECT_EQ(s["accuracy"]["ate"]["matched"], 5);
  EXPECT_LT(s["accuracy"]["ate"]["rmse_m"].get<double>(), 0.02);
  EXPECT_TRUE(s["accuracy"].contains("rpe_unavailable"));  // 5 frames span less than the 1 s RPE interval
}

TEST(RunFolder, WarmupFramesAreRecordedButReportedSeparately) {
  TempDir dir;
  const Outcome o = runSlamperf(
      std::string("run kfusion ") + kSmallRun + " --frames 4 --warmup 2 --quiet --out " + quoted(dir / "run"),
      dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  const std::vector<std::string> csv = lines(readText(dir / "run/frames.csv"));
  ASSERT_EQ(csv.size(), 5u);
  EXPECT_EQ(split(csv[1], ',')[2], "1");
  EXPECT_EQ(split(csv[2], ',')[2], "1");
  EXPECT_EQ(split(csv[3], ',')[2], "0");
  const nlohmann::json s = nlohmann::json::parse(readText(dir / "run/summary.json"));
  EXPECT_EQ(s["frames"]["warmup"], 2);
  EXPECT_EQ(s["frames"]["measured"], 2);
  EXPECT_EQ(s["computation"]["frames"], 2);
  EXPECT_EQ(s["warmup"]["computation"]["frames"], 2);
  EXPECT_EQ(s["kernels"]["acquire"]["calls"], 2);
  EXPECT_EQ(s["warmup"]["kernels"]["acquire"]["calls"], 2);
}

TEST(RunFolder, RendersTableAndSyncMode) {
  TempDir dir;
  const Outcome o = runSlamperf(
      std::string("run kfusion ") + kSmallRun + " --frames 2 --sync --renders --out " + quoted(dir / "run"),
      dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_TRUE(o.err.empty()) << o.err;  // no progress line when stderr is not a terminal
  for (const char* image : {"000000_depth.png", "000000_track.png", "000000_volume.png"}) {
    EXPECT_TRUE(fs::exists(dir / ("run/renders/" + std::string(image)))) << image;
    EXPECT_EQ(readColourImage(dir / ("run/renders/" + std::string(image))).size.x, 160u);
  }
  EXPECT_FALSE(fs::exists(dir / "run/renders/000001_depth.png"));  // rendering_rate 4
  EXPECT_CONTAINS(o.out, "bilateralFilter");
  EXPECT_CONTAINS(o.out, "fps");
  EXPECT_CONTAINS(o.out, "ATE");
  EXPECT_CONTAINS(o.out, "run folder: " + dir / "run");
  const nlohmann::json s = nlohmann::json::parse(readText(dir / "run/summary.json"));
  EXPECT_EQ(s["timing"]["mode"], "sync");
}

TEST(RunFolder, ShippedTumPresetRunsFromTheRepositoryRoot) {
  const std::string root = SLAMPERF_SOURCE_DIR;
  if (!fs::exists(root + "/../shared/data/tum/fr1_rpy_250/depth.txt"))
    GTEST_SKIP() << "no TUM data at ../shared/data/tum/fr1_rpy_250 (see ../shared/data/README.md)";
  TempDir dir;
  const Outcome o = runSlamperf(
      "run -c configs/datasets/tum_fr1_rpy.yaml -c configs/slambench_kfusion.yaml "
      "--frames 3 --param volume.resolution=64 --quiet --out " +
          quoted(dir / "run"),
      dir, root);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  const nlohmann::json s = nlohmann::json::parse(readText(dir / "run/summary.json"));
  EXPECT_EQ(s["dataset"]["camera"]["fx"].get<double>(), 517.3f);
  EXPECT_EQ(s["params"]["compute_size_ratio"]["value"], "2");
  EXPECT_EQ(s["frames"]["processed"], 3);
  EXPECT_EQ(s["accuracy"]["ate"]["matched"], 3);  // TUM's motion-capture ground truth
}

// ---- bad input through the binary --------------------------------------------------------------------

TEST(BadInput, UnknownConfigKeyNamesFileAndLineAndWritesNothing) {
  TempDir dir;
  writeText(dir / "bad.yaml", "set: kfusion\nparams:\n  mu: 0.1\nbakend: cpp\n");
  const Outcome o =
      runSlamperf("run kfusion --config " + quoted(dir / "bad.yaml") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "bad.yaml:4");
  EXPECT_CONTAINS(o.err, "'bakend'");
  EXPECT_FALSE(fs::exists(dir / "run"));
}

TEST(BadInput, UnknownConfigParameterNamesFileLineAndKey) {
  TempDir dir;
  writeText(dir / "bad.yaml", "params:\n  icp:\n    iteratons: [1]\n");
  const Outcome o =
      runSlamperf("run --config " + quoted(dir / "bad.yaml") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "bad.yaml:3");
  EXPECT_CONTAINS(o.err, "'icp.iteratons'");
}

TEST(BadInput, ConfigWrongTypeAndOutOfRange) {
  TempDir dir;
  writeText(dir / "type.yaml", "params:\n  tracking_rate: 1.5\n");
  Outcome o = runSlamperf("run --config " + quoted(dir / "type.yaml") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "type.yaml:2");
  EXPECT_CONTAINS(o.err, "'tracking_rate'");
  writeText(dir / "range.yaml", "params:\n  volume:\n    size: [2, 2, 200]\n");
  o = runSlamperf("run --config " + quoted(dir / "range.yaml") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "range.yaml:3");
  EXPECT_CONTAINS(o.err, "200 is out of range");
}

TEST(BadInput, ConfigSyntaxErrorAndMissingConfig) {
  TempDir dir;
  writeText(dir / "syntax.yaml", "params:\n  mu: 0.1\n  volume: {resolution: 64\n");
  Outcome o =
      runSlamperf("run --config " + quoted(dir / "syntax.yaml") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "syntax.yaml:");
  o = runSlamperf("run --config " + quoted(dir / "missing.yaml") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "missing.yaml");
}

TEST(BadInput, ParamErrorsNameTheKey) {
  TempDir dir;
  Outcome o = runSlamperf("run --param volume.resolutoin=64 --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "--param: unknown parameter 'volume.resolutoin'");
  o = runSlamperf("run --param mu=5 --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "'mu'");
  EXPECT_CONTAINS(o.err, "out of range");
  o = runSlamperf("run --param icp.iterations=3,x --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "'icp.iterations'");
  o = runSlamperf("run --param cuda.integrate=full --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "'cuda.integrate'");
  EXPECT_CONTAINS(o.err, "not a valid choice; expected one of culled, sweep");
  o = runSlamperf("run --param mu --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "key=value");
  EXPECT_FALSE(fs::exists(dir / "run"));
}

TEST(BadInput, UnknownSetAndBackend) {
  TempDir dir;
  Outcome o = runSlamperf("run orbslam --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "unknown kernel set 'orbslam' (known: kfusion, ");
  o = runSlamperf("run kfusion --backend metal --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "unknown backend 'metal'");
  EXPECT_FALSE(fs::exists(dir / "run"));
}

TEST(BadInput, UnavailableBackendSaysWhy) {
  std::string unavailable, reason;
  for (const auto& b : listBackends())
    if (!b.available) {
      unavailable = b.name;
      reason = b.detail;
      break;
    }
  if (unavailable.empty()) GTEST_SKIP() << "every backend is available in this build";
  TempDir dir;
  const Outcome o =
      runSlamperf("run kfusion --backend " + unavailable + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "backend '" + unavailable + "' is unavailable: " + reason);
}

TEST(BadInput, MissingDatasetWritesAFailedSummary) {
  TempDir dir;
  const Outcome o =
      runSlamperf("run --dataset tum:" + quoted(dir / "nothing") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "nothing");
  const nlohmann::json s = nlohmann::json::parse(readText(dir / "run/summary.json"));
  EXPECT_EQ(s["status"], "failed");
  EXPECT_CONTAINS(s["error"].get<std::string>(), dir / "nothing");
  EXPECT_EQ(s["frames"]["processed"], 0);
  EXPECT_EQ(lines(readText(dir / "run/frames.csv")).size(), 1u);  // the header only
}

TEST(BadInput, ListedFileMissingMidRunKeepsTheFramesBefore) {
  TempDir dir;
  const std::string tum = writeTumFolder(dir, 5);
  const std::vector<std::string> depthLines = lines(readText(tum + "/depth.txt"));
  const std::string missing = split(depthLines[3 + 3], ' ')[1];  // frame 3, after 3 comment lines
  fs::remove(tum + "/" + missing);
  const Outcome o =
      runSlamperf("run --dataset tum:" + quoted(tum) + kTumCamera + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "depth.txt:7");  // the line that lists it
  EXPECT_CONTAINS(o.err, missing);
  EXPECT_EQ(lines(readText(dir / "run/frames.csv")).size(), 1u + 3);
  EXPECT_EQ(readTumTrajectory(dir / "run/trajectory.txt").size(), 3u);
  const nlohmann::json s = nlohmann::json::parse(readText(dir / "run/summary.json"));
  EXPECT_EQ(s["status"], "failed");
  EXPECT_CONTAINS(s["error"].get<std::string>(), "depth.txt:7");
  EXPECT_EQ(s["frames"]["processed"], 3);
  EXPECT_EQ(s["kernels"]["acquire"]["calls"], 3);
}

TEST(BadInput, WrongImageSizeAndDepthFormatMidRun) {
  TempDir dir;
  const std::string tum = writeTumFolder(dir, 4);
  const std::vector<std::string> depthLines = lines(readText(tum + "/depth.txt"));
  const std::string second = tum + "/" + split(depthLines[3 + 1], ' ')[1];
  const std::vector<uint16_t> small(32 * 24, 5000);
  writeDepthPng(second, small.data(), {32, 24});
  Outcome o =
      runSlamperf("run --dataset tum:" + quoted(tum) + kTumCamera + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "depth.txt:5");
  EXPECT_CONTAINS(o.err, "32x24");
  EXPECT_EQ(lines(readText(dir / "run/frames.csv")).size(), 1u + 1);

  const std::vector<uint8_t> eightBit(64 * 48, 50);
  writePng(second, eightBit.data(), {64, 48}, 1);  // 8-bit: not a depth image
  o = runSlamperf("run --dataset tum:" + quoted(tum) + kTumCamera + " --out " + quoted(dir / "run8"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "16-bit");
  EXPECT_EQ(nlohmann::json::parse(readText(dir / "run8/summary.json"))["status"], "failed");
}

// SLAMBench .raw frames of 64x48 (the same tilted plane).
void writeRawFile(const std::string& path, int frames) {
  std::ofstream out(path, std::ios::binary);
  RgbdFrame frame;
  frame.depthSize = frame.rgbSize = {64, 48};
  frame.depthMm.assign(64 * 48, 1000);
  for (size_t i = 0; i < frame.depthMm.size(); ++i)
    frame.depthMm[i] = uint16_t(1000 + 4 * (i % 64) + 2 * (i / 64));
  frame.rgb.assign(64 * 48 * 3, 100);
  for (int f = 0; f < frames; ++f) {
    frame.index = f;
    appendRawFrame(out, frame);
  }
}

TEST(BadInput, DatasetWithoutIntrinsicsNeedsTheCameraParameter) {
  TempDir dir;
  writeRawFile(dir / "a.raw", 2);
  Outcome o = runSlamperf("run --dataset raw:" + quoted(dir / "a.raw") +
                              " --param volume.resolution=32 --out " + quoted(dir / "run"),
                          dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "camera=fx,fy,cx,cy");
  o = runSlamperf(
      "run --dataset raw:" + quoted(dir / "a.raw") + kTumCamera + " --quiet --out " + quoted(dir / "ok"),
      dir);
  EXPECT_EQ(o.exitCode, 0) << o.err;
  const nlohmann::json s = nlohmann::json::parse(readText(dir / "ok/summary.json"));
  EXPECT_EQ(s["dataset"]["camera"]["source"], "parameter camera");
  EXPECT_TRUE(s["accuracy"].contains("ate_unavailable"));  // .raw has no ground truth
  EXPECT_FALSE(fs::exists(dir / "ok/groundtruth.txt"));
}

TEST(BadInput, TruncatedRawFileKeepsTheWholeFrames) {
  TempDir dir;
  writeRawFile(dir / "t.raw", 3);
  fs::resize_file(dir / "t.raw", fs::file_size(dir / "t.raw") - 1000);
  const Outcome o = runSlamperf(
      "run --dataset raw:" + quoted(dir / "t.raw") + kTumCamera + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "t.raw");
  EXPECT_CONTAINS(o.err, "truncated");
  EXPECT_EQ(lines(readText(dir / "run/frames.csv")).size(), 1u + 2);
  EXPECT_EQ(nlohmann::json::parse(readText(dir / "run/summary.json"))["frames"]["processed"], 2);
}

TEST(BadInput, ParametersThatDoNotFitTheInput) {
  TempDir dir;
  const Outcome o = runSlamperf(
      std::string("run ") + kSmallRun + " --param compute_size_ratio=7 --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "'compute_size_ratio'");
  EXPECT_EQ(nlohmann::json::parse(readText(dir / "run/summary.json"))["status"], "failed");
}

TEST(BadInput, UsageErrorsExitWithTwo) {
  TempDir dir;
  for (const char* args :
       {"run --frames", "run --frames many", "run --frames -3", "run --frames 0", "run --warmup 1.5",
        "run --bogus", "frobnicate", "eval --gt x", "report", "run kfusion extra"}) {
    // Should a bad option be accepted, the run stays tiny.
    const std::string safety =
        std::string(args).rfind("run", 0) == 0
            ? " --dataset synthetic:room,frames=2,width=64,height=48 --out " + quoted(dir / "run")
            : "";
    const Outcome o = runSlamperf(args + safety, dir);
    EXPECT_EQ(o.exitCode, 2) << args << ": " << o.err;
    EXPECT_EQ(o.err.rfind("slamperf: error: ", 0), 0u) << args << ": " << o.err;
  }
}

// ---- the other commands -------------------------------------------------------------------------------

TEST(Commands, VersionAndHelpForEveryCommand) {
  TempDir dir;
  Outcome o = runSlamperf("--version", dir);
  EXPECT_EQ(o.exitCode, 0);
  EXPECT_CONTAINS(o.out, std::string("slamperf ") + SLAMPERF_VERSION);
  for (const char* command : {"", "run ", "list ", "eval ", "report "}) {
    o = runSlamperf(std::string(command) + "--help", dir);
    EXPECT_EQ(o.exitCode, 0) << command;
    EXPECT_CONTAINS(o.out, "Usage:") << command;
  }
}

TEST(Commands, ListShowsSetsBackendsDatasetsAndParameters) {
  TempDir dir;
  const Outcome o = runSlamperf("list", dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  for (const char* text :
       {"kfusion", "bilateralFilter", "cpp", "available", "synthetic:", "room", "tum:<dir>", "raw:<file>",
        "volume.resolution", "256,256,256", "3 integers in [8, 1024]", "openmp.schedule",
        "(reads rgbd datasets; default options undistort=yes,time=colour)"})
    EXPECT_CONTAINS(o.out, text);
  for (const auto& b : listBackends())
    if (!b.available) {
      EXPECT_CONTAINS(o.out, b.detail);
    }
}

TEST(Commands, EvalPrintsAteAndRpe) {
  TempDir dir;
  Trajectory gt, est;
  for (int i = 0; i < 60; ++i) {
    StampedPose p;
    p.time = i / 30.0;
    p.pose.translation() = Eigen::Vector3d(0.01 * i, 0, 0);
    gt.push_back(p);
    p.pose.translation().y() = i % 2 ? 0.01 : -0.01;  // 1 cm of error everywhere
    est.push_back(p);
  }
  writeTumTrajectory(dir / "gt.txt", gt);
  writeTumTrajectory(dir / "est.txt", est);
  Outcome o = runSlamperf("eval --gt " + quoted(dir / "gt.txt") + " --est " + quoted(dir / "est.txt"), dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  const size_t at = o.out.find("absolute_translational_error.rmse ");
  ASSERT_NE(at, std::string::npos) << o.out;
  EXPECT_NEAR(std::stod(o.out.substr(at + 34)), 0.01, 1e-3);
  EXPECT_CONTAINS(o.out, "translational_drift.rmse");
  o = runSlamperf("eval --gt " + quoted(dir / "none.txt") + " --est " + quoted(dir / "est.txt"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "none.txt");
  o = runSlamperf("eval --delta 0 --gt " + quoted(dir / "gt.txt") + " --est " + quoted(dir / "est.txt"), dir);
  expectUserError(o);
}

void writeSummaryFile(const std::string& dir, const std::string& backend, double integrateMs, double fps) {
  fs::create_directories(dir);
  nlohmann::json s = {{"status", "complete"},
                      {"set", "kfusion"},
                      {"backend", backend},
                      {"kernels", {{"integrate", {{"mean_ms", integrateMs}}}}},
                      {"computation", {{"mean_ms", 1000 / fps}}},
                      {"fps", {{"computation", fps}}},
                      {"accuracy", {{"ate", {{"rmse_m", 0.01}}}}}};
  writeText(dir + "/summary.json", s.dump());
}

TEST(Commands, ReportComparesRunsWithRatiosToTheFirst) {
  TempDir dir;
  writeSummaryFile(dir / "slow", "cpp", 40, 5);
  writeSummaryFile(dir / "fast", "openmp", 10, 20);
  Outcome o = runSlamperf("report " + quoted(dir / "slow") + " " + quoted(dir / "fast/"), dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_CONTAINS(o.out, "slow");
  EXPECT_CONTAINS(o.out, "fast");
  EXPECT_CONTAINS(o.out, "10.000 (x0.25)");  // integrate mean
  EXPECT_CONTAINS(o.out, "20.00 (x4.00)");   // fps
  EXPECT_CONTAINS(o.out, "0.0100 (x1.00)");  // ATE
  o = runSlamperf("report " + quoted(dir / "slow") + " " + quoted(dir / "nothing"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "nothing");
  writeText(dir / "slow/summary.json", "{ not json");
  o = runSlamperf("report " + quoted(dir / "slow"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "summary.json");
}

}  // namespace
}  // namespace slamperf
