// The OpenCV odometry peer (bench/opencv_odometry.cpp: slamperf with the set opencv_rgbd) run as a
// program: the run folder it writes, its accuracy on noise-free synthetic frames, `report` and
// `eval` on its folder (its own and slamperf's), and one-line errors for bad input. Built only
// where OpenCV's rgbd module is.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "datasets/dataset.h"
#include "metrics.h"
#include "run_support.h"
#include "trajectory.h"

namespace slamperf::test {
namespace {

constexpr const char* kProgram = "slamperf_opencv_odometry";

Outcome runOdometry(const std::string& args, const TempDir& dir) {
  return runBinary(SLAMPERF_OPENCV_ODOMETRY_BINARY, args, dir, "", 300);
}

void expectOneLineError(const Outcome& o, const std::string& part) {
  expectUserError(o, kProgram);
  EXPECT_CONTAINS(o.err, part);
}

nlohmann::json readSummary(const std::string& runDir) {
  return nlohmann::json::parse(readText(runDir + "/summary.json"));
}

// 20 noise-free frames of the room: the camera moves about 12 cm; at half size for the methods'
// runs below, which track it as closely (measured).
constexpr const char* kRoom = "synthetic:room,frames=20,noise=none";
constexpr const char* kHalfRoom = "synthetic:room,frames=20,noise=none,width=320,height=240";
constexpr size_t kRoomFrames = 20;
// On exact depth, the ICP methods (and RgbdOdometry against keyframes, which starts each frame from
// the last motion) end within a millimetre of the truth (0.1 to 0.6 mm measured at full size).
// RgbdOdometry frame to frame stops short of convergence with OpenCV's iteration counts,
// under-estimating every motion from a standing start: 4.1 mm after 20 frames (0.8 mm with 30
// iterations a level). A trajectory standing still is 40 mm off (checked below, so the bounds mean
// something).
constexpr double kMaxAteM = 0.008, kMaxAteConvergedM = 0.002;

// ATE of the run folder's trajectory against its groundtruth.txt, as `slamperf eval` computes it.
double ateOfFolder(const std::string& runDir) {
  return absoluteTrajectoryError(readTumTrajectory(runDir + "/groundtruth.txt"),
                                 readTumTrajectory(runDir + "/trajectory.txt"))
      .translation.rmse;
}

TEST(OpenCvOdometry, RgbdOdometryWritesARunFolderThatSlamperfReads) {
  TempDir dir;
  const std::string run = dir / "run";
  const Outcome o = runOdometry(fmt::format("run opencv_rgbd --dataset {} --out {}", kRoom, quoted(run)), dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_CONTAINS(o.out, "camera: fx 525 fy 525 cx 319.5 cy 239.5");
  EXPECT_CONTAINS(o.out, "odometry");  // the table
  EXPECT_CONTAINS(o.out, "run folder: " + run);

  const Trajectory estimate = readTumTrajectory(run + "/trajectory.txt");
  const Trajectory truth = readTumTrajectory(run + "/groundtruth.txt");
  ASSERT_EQ(estimate.size(), kRoomFrames);
  ASSERT_EQ(truth.size(), kRoomFrames);
  EXPECT_TRUE(estimate[0].pose.isApprox(Eigen::Isometry3d::Identity()));
  const double ate = ateOfFolder(run);
  EXPECT_LT(ate, kMaxAteM);
  Trajectory standingStill = estimate;
  for (StampedPose& p : standingStill) p.pose = Eigen::Isometry3d::Identity();
  EXPECT_GT(absoluteTrajectoryError(truth, standingStill).translation.rmse, 4 * kMaxAteM);

  const std::vector<std::string> csv = readLines(run + "/frames.csv");
  ASSERT_EQ(csv.size(), kRoomFrames + 1);
  const std::vector<std::string> header = split(csv[0], ',');
  const auto column = [&](const std::string& name) {
    const auto at = std::find(header.begin(), header.end(), name);
    EXPECT_NE(at, header.end()) << name << " not in " << csv[0];
    return size_t(at - header.begin());
  };
  const size_t odometryCalls = column("odometry_calls"), convertCalls = column("convert_calls");
  const size_t odometryMs = column("odometry_ms"), tracked = column("tracked"), keyframe = column("keyframe");
  for (size_t f = 0; f < kRoomFrames; ++f) {
    const std::vector<std::string> row = split(csv[f + 1], ',');
    ASSERT_EQ(row.size(), header.size()) << csv[f + 1];
    EXPECT_EQ(row[convertCalls], "1");
    EXPECT_EQ(row[odometryCalls], f == 0 ? "0" : "1") << "frame " << f;  // frame 0 has nothing to track against
    if (f > 0) {
      EXPECT_GT(std::stod(row[odometryMs]), 0.0) << "frame " << f;
    }
    EXPECT_EQ(row[tracked], "1") << "frame " << f;
    EXPECT_EQ(row[keyframe], "1") << "frame " << f;  // frame to frame: each is the next one's reference
  }

  const nlohmann::json s = readSummary(run);
  EXPECT_EQ(s["status"], "complete");
  EXPECT_EQ(s["set"], "opencv_rgbd");
  EXPECT_EQ(s["backend"], "opencv");
  EXPECT_EQ(s["device"]["backend"], "opencv");
  EXPECT_CONTAINS(s["device"]["description"].get<std::string>(), "OpenCV");
  EXPECT_EQ(s["frames"]["processed"], kRoomFrames);
  EXPECT_EQ(s["frames"]["tracked"], kRoomFrames);
  EXPECT_EQ(s["frames"]["keyframe"], kRoomFrames);
  EXPECT_EQ(s["kernels"]["odometry"]["calls"], kRoomFrames - 1);
  EXPECT_EQ(s["kernels"]["convert"]["calls"], kRoomFrames);
  EXPECT_EQ(s["params"]["method"]["value"], "rgbd");
  EXPECT_EQ(s["dataset"]["camera"]["fx"], 525.0);
  EXPECT_NEAR(s["accuracy"]["ate"]["rmse_m"].get<double>(), ate, 1e-9);
  EXPECT_EQ(s["tracking_failed"], false);

  // The peer's own report and eval, and slamperf's, read the folder alike.
  for (const std::string& binary : {std::string(SLAMPERF_OPENCV_ODOMETRY_BINARY), std::string(SLAMPERF_BINARY)}) {
    SCOPED_TRACE(binary);
    const Outcome report = runBinary(binary, "report " + quoted(run), dir);
    ASSERT_EQ(report.exitCode, 0) << report.err;
    EXPECT_CONTAINS(report.out, "opencv_rgbd");
    EXPECT_CONTAINS(report.out, "  odometry");
    EXPECT_CONTAINS(report.out, "  convert");
    const Outcome eval = runBinary(
        binary, "eval --gt " + quoted(run + "/groundtruth.txt") + " --est " + quoted(run + "/trajectory.txt"), dir);
    ASSERT_EQ(eval.exitCode, 0) << eval.err;
    EXPECT_CONTAINS(eval.out, fmt::format("absolute_translational_error.rmse {:.6f} m", ate));
  }
}

// The ICP methods at half size; icp through a config naming the set and the dataset. RgbdOdometry
// against keyframes at full size, where it converges (1.6 mm at half size is too near the bound).
TEST(OpenCvOdometry, EveryMethodAndTheKeyframeReferenceTrackTheRoom) {
  TempDir dir;
  const std::string config = dir / "icp.yaml";
  writeText(config, fmt::format("set: opencv_rgbd\ndataset: {}\nparams:\n  method: icp\n", kHalfRoom));
  for (const std::string& options :
       {fmt::format("run opencv_rgbd --dataset {} --param method=rgbd-icp", kHalfRoom), "run --config " + quoted(config),
        fmt::format("run opencv_rgbd --dataset {} --param reference=keyframe", kRoom)}) {
    SCOPED_TRACE(options);
    const std::string run = dir / "run";
    const Outcome o = runOdometry(options + " --force --quiet --out " + quoted(run), dir);
    ASSERT_EQ(o.exitCode, 0) << o.err;
    EXPECT_LT(ateOfFolder(run), kMaxAteConvergedM);
    const nlohmann::json s = readSummary(run);
    EXPECT_EQ(s["frames"]["tracked"], kRoomFrames);
    if (s["params"]["reference"]["value"] == "keyframe") {  // 12 cm of motion, a keyframe every 5 cm at most
      EXPECT_GE(s["frames"]["keyframe"], 3);
      EXPECT_LT(s["frames"]["keyframe"], kRoomFrames / 2);
    } else {
      EXPECT_EQ(s["frames"]["keyframe"], kRoomFrames);
    }
  }
}

TEST(OpenCvOdometry, CameraOptionForADatasetWithoutIntrinsics) {
  TempDir dir;
  const std::string rawFile = dir / "room.raw";
  {
    std::unique_ptr<RgbdDataset> room = openRgbdDataset("synthetic:room,frames=3,width=160,height=120,noise=none");
    std::ofstream out(rawFile, std::ios::binary);
    for (RgbdFrame frame; room->next(frame);) appendRawFrame(out, frame);
  }
  const std::string raw = " --dataset raw:" + quoted(rawFile);
  expectOneLineError(runOdometry("run opencv_rgbd" + raw + " --out " + quoted(dir / "none"), dir),
                     "set camera=fx,fy,cx,cy");
  const std::string run = dir / "run";
  const Outcome o = runOdometry(
      "run opencv_rgbd" + raw + " --param camera=131.25,131.25,79.5,59.5 --warmup 2 --out " + quoted(run), dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  const nlohmann::json s = readSummary(run);
  EXPECT_EQ(s["dataset"]["camera"]["fx"], 131.25);
  EXPECT_EQ(s["dataset"]["camera"]["source"], "parameter camera");
  EXPECT_EQ(s["frames"]["processed"], 3);
  EXPECT_EQ(s["frames"]["warmup"], 2);
  EXPECT_EQ(s["kernels"]["odometry"]["calls"], 1);  // frame 2; frames 0 and 1 are warm-up
  EXPECT_TRUE(s["accuracy"].contains("ate_unavailable"));
  EXPECT_FALSE(std::filesystem::exists(run + "/groundtruth.txt"));
  EXPECT_EQ(readTumTrajectory(run + "/trajectory.txt").size(), 3u);
}

TEST(OpenCvOdometry, BadInputIsOneLineNamingTheOptionOrFile) {
  TempDir dir;
  const std::string out = " --out " + quoted(dir / "run");
  const std::string room = "run opencv_rgbd --dataset synthetic:room,frames=2,width=64,height=48";
  const Outcome method = runOdometry(room + out + " --param method=orb", dir);
  expectOneLineError(method, "method");
  EXPECT_CONTAINS(method.err, "rgbd-icp");  // the choices
  expectOneLineError(runOdometry(room + out + " --param camera=0,500,320,240", dir), "camera");
  expectOneLineError(runOdometry(room + out + " --param max_depth=0.1 --param min_depth=0.5", dir), "max_depth");
  expectOneLineError(runOdometry(room + out + " --param iterations=5,5", dir), "min_gradient_magnitudes");
  expectOneLineError(runOdometry(room + out + " --param lambda=3", dir), "lambda");
  expectOneLineError(runOdometry(room + out + " --frames 0", dir), "--frames");
  expectOneLineError(runOdometry(room + out + " --backend openmp", dir), "runs on opencv only");
  expectOneLineError(runOdometry(room + out + " --method icp", dir), "--method");  // the old program's option
  expectOneLineError(runOdometry("run opencv_orb" + out, dir), "opencv_rgbd");     // the known sets
  EXPECT_FALSE(std::filesystem::exists(dir / "run/summary.json"));  // the errors above came before the run
  // A dataset that cannot be opened: the folder records the failed run.
  expectOneLineError(
      runOdometry("run opencv_rgbd --dataset tum:" + quoted(dir / "absent") + " --out " + quoted(dir / "failed"), dir),
      "absent");
  const nlohmann::json failed = readSummary(dir / "failed");
  EXPECT_EQ(failed["status"], "failed");
  EXPECT_CONTAINS(failed["error"].get<std::string>(), "absent");
  // The set reads what dnaslam reads: its dataset defaults are dnaslam's.
  EXPECT_EQ(failed["dataset"]["spec"], "tum:" + (dir / "absent") + ",undistort=yes,time=colour");

  ASSERT_EQ(runOdometry(room + out + " --quiet", dir).exitCode, 0);
  expectOneLineError(runOdometry(room + out, dir), "--force");  // the folder holds that run now
  EXPECT_EQ(runOdometry(room + out + " --quiet --force", dir).exitCode, 0);
}

}  // namespace
}  // namespace slamperf::test
