// The OpenCV odometry peer (bench/opencv_odometry.cpp) run as a program: the run folder it writes,
// its accuracy on noise-free synthetic frames, `slamperf report` and `slamperf eval` on its folder,
// and one-line errors for bad input. Built only where OpenCV's rgbd module is.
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

constexpr const char* kErrorPrefix = "slamperf_opencv_odometry: error: ";

// As runSlamperf, for the peer program.
Outcome runOdometry(const std::string& args, const TempDir& dir, int timeoutS = 300) {
  const std::string out = dir / "odometry_stdout.txt", err = dir / "odometry_stderr.txt";
  const std::string command = fmt::format("timeout -s KILL {} {} {} >{} 2>{}", timeoutS,
                                          quoted(SLAMPERF_OPENCV_ODOMETRY_BINARY), args, quoted(out), quoted(err));
  const int status = std::system(command.c_str());
  Outcome o;
  o.exitCode = WIFEXITED(status) && WEXITSTATUS(status) != 137 ? WEXITSTATUS(status) : -1;
  o.out = readText(out);
  o.err = readText(err);
  return o;
}

void expectOneLineError(const Outcome& o, const std::string& part) {
  EXPECT_EQ(o.exitCode, 2) << o.err;
  EXPECT_EQ(o.err.rfind(kErrorPrefix, 0), 0u) << o.err;
  EXPECT_EQ(lines(o.err).size(), 1u) << o.err;
  EXPECT_CONTAINS(o.err, part);
}

nlohmann::json readSummary(const std::string& runDir) {
  return nlohmann::json::parse(readText(runDir + "/summary.json"));
}

// 20 noise-free frames of the room: the camera moves about 12 cm.
constexpr const char* kRoom = "synthetic:room,frames=20,noise=none";
constexpr size_t kRoomFrames = 20;
// On exact depth, the ICP methods (and RgbdOdometry against keyframes, which starts each frame from
// the last motion) end within a millimetre of the truth (0.1 to 0.6 mm measured). RgbdOdometry frame
// to frame stops short of convergence with OpenCV's iteration counts, under-estimating every motion
// from a standing start: 4.1 mm after 20 frames (0.8 mm with 30 iterations a level). A trajectory
// standing still is 40 mm off (checked below, so the bounds mean something).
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
  const Outcome o = runOdometry(fmt::format("--dataset {} --out {}", kRoom, quoted(run)), dir);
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
  const size_t odometryMs = column("odometry_ms"), tracked = column("tracked");
  for (size_t f = 0; f < kRoomFrames; ++f) {
    const std::vector<std::string> row = split(csv[f + 1], ',');
    ASSERT_EQ(row.size(), header.size()) << csv[f + 1];
    EXPECT_EQ(row[convertCalls], "1");
    EXPECT_EQ(row[odometryCalls], f == 0 ? "0" : "1") << "frame " << f;  // frame 0 has nothing to track against
    if (f > 0) {
      EXPECT_GT(std::stod(row[odometryMs]), 0.0) << "frame " << f;
    }
    EXPECT_EQ(row[tracked], "1") << "frame " << f;
  }

  const nlohmann::json s = readSummary(run);
  EXPECT_EQ(s["status"], "complete");
  EXPECT_EQ(s["set"], "opencv-rgbd");
  EXPECT_EQ(s["backend"], "opencv");
  EXPECT_EQ(s["device"]["backend"], "opencv");
  EXPECT_EQ(s["frames"]["processed"], kRoomFrames);
  EXPECT_EQ(s["frames"]["tracked"], kRoomFrames);
  EXPECT_EQ(s["kernels"]["odometry"]["calls"], kRoomFrames - 1);
  EXPECT_EQ(s["kernels"]["convert"]["calls"], kRoomFrames);
  EXPECT_EQ(s["params"]["method"]["value"], "rgbd");
  EXPECT_EQ(s["dataset"]["camera"]["fx"], 525.0);
  EXPECT_NEAR(s["accuracy"]["ate"]["rmse_m"].get<double>(), ate, 1e-9);
  EXPECT_EQ(s["tracking_failed"], false);

  const Outcome report = runSlamperf("report " + quoted(run), dir);
  ASSERT_EQ(report.exitCode, 0) << report.err;
  EXPECT_CONTAINS(report.out, "opencv-rgbd");
  EXPECT_CONTAINS(report.out, "  odometry");
  EXPECT_CONTAINS(report.out, "  convert");
  const Outcome eval =
      runSlamperf("eval --gt " + quoted(run + "/groundtruth.txt") + " --est " + quoted(run + "/trajectory.txt"), dir);
  ASSERT_EQ(eval.exitCode, 0) << eval.err;
  EXPECT_CONTAINS(eval.out, fmt::format("absolute_translational_error.rmse {:.6f} m", ate));
}

TEST(OpenCvOdometry, EveryMethodAndTheKeyframeReferenceTrackTheRoom) {
  for (const char* options : {"--method rgbd-icp", "--method icp", "--reference keyframe",
                              "--method icp --reference keyframe"}) {
    SCOPED_TRACE(options);
    TempDir dir;
    const std::string run = dir / "run";
    const Outcome o = runOdometry(fmt::format("--dataset {} {} --out {} --quiet", kRoom, options, quoted(run)), dir);
    ASSERT_EQ(o.exitCode, 0) << o.err;
    EXPECT_LT(ateOfFolder(run), kMaxAteConvergedM);
    const nlohmann::json s = readSummary(run);
    EXPECT_EQ(s["frames"]["tracked"], kRoomFrames);
  }
}

TEST(OpenCvOdometry, CameraOptionForADatasetWithoutIntrinsics) {
  TempDir dir;
  const std::string raw = dir / "room.raw";
  {
    std::unique_ptr<RgbdDataset> room = openRgbdDataset("synthetic:room,frames=3,width=160,height=120,noise=none");
    std::ofstream out(raw, std::ios::binary);
    for (RgbdFrame frame; room->next(frame);) appendRawFrame(out, frame);
  }
  expectOneLineError(runOdometry("--dataset raw:" + quoted(raw) + " --out " + quoted(dir / "none"), dir),
                     "--camera fx,fy,cx,cy");
  const std::string run = dir / "run";
  const Outcome o = runOdometry(
      "--dataset raw:" + quoted(raw) + " --camera 131.25,131.25,79.5,59.5 --warmup 2 --out " + quoted(run), dir);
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
  const std::string room = " --dataset synthetic:room,frames=2,width=64,height=48";
  expectOneLineError(runOdometry(room + out + " --method orb", dir), "--method");
  expectOneLineError(runOdometry(room + out + " --method orb", dir), "rgbd-icp");  // the choices
  expectOneLineError(runOdometry(room + out + " --camera 0,500,320,240", dir), "--camera");
  expectOneLineError(runOdometry(room + out + " --param max_depth=0.1 --param min_depth=0.5", dir), "max_depth");
  expectOneLineError(runOdometry(room + out + " --param iterations=5,5", dir), "min_gradient_magnitudes");
  expectOneLineError(runOdometry(room + out + " --param lambda=3", dir), "lambda");
  expectOneLineError(runOdometry(room + out + " --frames 0", dir), "--frames");
  expectOneLineError(runOdometry(room, dir), "--out");
  EXPECT_FALSE(std::filesystem::exists(dir / "run/summary.json"));  // the errors above came before the run
  // A dataset that cannot be opened: the folder records the failed run.
  expectOneLineError(runOdometry(" --dataset tum:" + quoted(dir / "absent") + " --out " + quoted(dir / "failed"), dir),
                     "absent");
  const nlohmann::json failed = readSummary(dir / "failed");
  EXPECT_EQ(failed["status"], "failed");
  EXPECT_CONTAINS(failed["error"].get<std::string>(), "absent");

  ASSERT_EQ(runOdometry(room + out + " --quiet", dir).exitCode, 0);
  expectOneLineError(runOdometry(room + out, dir), "--force");  // the folder holds that run now
  EXPECT_EQ(runOdometry(room + out + " --quiet --force", dir).exitCode, 0);
}

}  // namespace
}  // namespace slamperf::test
