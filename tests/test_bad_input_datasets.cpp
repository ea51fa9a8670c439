// Bad dataset input (issue 12): each case is a one-line Error naming the file and the line, key
// or byte, with the system's reason where there is one; through the binary, exit code 2 and a
// summary.json that records the failure beside the frames computed before it.
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"
#include "dataset_test_files.h"
#include "datasets/dataset.h"
#include "datasets/laser.h"
#include "image_io.h"

namespace slamperf {
namespace {

std::string tumSpec(const TempDir& dir) { return "tum:" + dir.path().string(); }

void readEveryFrame(const std::string& spec) {
  std::unique_ptr<RgbdDataset> dataset = openRgbdDataset(spec);
  RgbdFrame frame;
  while (dataset->next(frame)) {
  }
}

std::string errorOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// ---- editing files -----------------------------------------------------------------------------

// Line numbers count from 1, as the messages do.
void swapLines(const std::string& path, size_t a, size_t b) {
  std::vector<std::string> lines = readLines(path);
  std::swap(lines.at(a - 1), lines.at(b - 1));
  writeLines(path, lines);
}

void duplicateLine(const std::string& path, size_t line) {
  std::vector<std::string> lines = readLines(path);
  lines.insert(lines.begin() + long(line), lines.at(line - 1));
  writeLines(path, lines);
}

// ---- permissions -------------------------------------------------------------------------------

// chmod for the length of a scope: the folder must be removable afterwards.
class ModeForScope {
 public:
  ModeForScope(std::string path, mode_t mode) : path_(std::move(path)) {
    struct stat status {};
    ::stat(path_.c_str(), &status);
    previous_ = status.st_mode & 07777;
    ::chmod(path_.c_str(), mode);
  }
  ~ModeForScope() { ::chmod(path_.c_str(), previous_); }

 private:
  std::string path_;
  mode_t previous_ = 0;
};

struct UnprivilegedOutcome {
  bool ran = false;  // false: running as root, the child could not become another user
  std::string error;
};

// The Error that `action` throws while `locked` (under `dir`) has mode 000. Root reads files
// whatever their mode, so the action runs in a child process which, under root, first becomes user
// nobody; everything else under `dir` is made readable to all, whatever the umask, so that only
// the lock denies anything.
UnprivilegedOutcome errorWithPermissionDenied(const TempDir& dir, const std::string& locked,
                                              const std::function<void()>& action) {
  ::chmod(dir.path().parent_path().c_str(), 0755);
  ::chmod(dir.path().c_str(), 0755);
  for (const fs::directory_entry& entry : fs::recursive_directory_iterator(dir.path())) {
    ::chmod(entry.path().c_str(), entry.is_directory() ? 0755 : 0644);
  }
  ModeForScope lock(locked, 0);
  int fds[2];
  if (::pipe(fds) != 0) {
    ADD_FAILURE() << "pipe: " << std::strerror(errno);
    return {};
  }
  std::fflush(nullptr);
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(fds[0]);
    const uid_t nobody = 65534;
    if (::geteuid() == 0 &&
        (::setgroups(0, nullptr) != 0 || ::setgid(nobody) != 0 || ::setuid(nobody) != 0)) {
      ::_exit(3);
    }
    std::string message = "(no error)";
    try {
      action();
    } catch (const Error& e) {
      message = e.what();
    } catch (const std::exception& e) {
      message = std::string("(not a slamperf::Error) ") + e.what();
    }
    const ssize_t written = ::write(fds[1], message.data(), message.size());
    ::_exit(written == ssize_t(message.size()) ? 0 : 4);
  }
  ::close(fds[1]);
  UnprivilegedOutcome outcome;
  char buffer[4096];
  for (ssize_t got; (got = ::read(fds[0], buffer, sizeof buffer)) > 0;)
    outcome.error.append(buffer, size_t(got));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  const bool couldNotDropRoot = WIFEXITED(status) && WEXITSTATUS(status) == 3;
  outcome.ran = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (!outcome.ran && !couldNotDropRoot) ADD_FAILURE() << "the child process failed, status " << status;
  return outcome;
}

#define SKIP_UNLESS_RAN(outcome) \
  if (!(outcome).ran)            \
  GTEST_SKIP() << "running as root and could not become user nobody, so permissions cannot be denied here"

// ---- 1. lists out of time order ----------------------------------------------------------------

TEST(BadInputTumLists, DepthTimestampsOutOfOrderNameTheLine) {
  TempDir dir("swapped");
  writeTinyTum(dir);
  swapLines(dir / "depth.txt", 5, 6);  // 100.033333 and 100.066667
  EXPECT_EQ(
      errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
      (dir / "depth.txt") +
          ":6: timestamp 100.033333 is earlier than line 5's 100.066667 (the list must be in time order)");
}

TEST(BadInputTumLists, RepeatedLineNamesTheLine) {
  TempDir dir("duplicated");
  writeTinyTum(dir);
  duplicateLine(dir / "depth.txt", 5);
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
            (dir / "depth.txt") + ":6: timestamp 100.033333 repeats line 5's (a duplicated line?)");
}

TEST(BadInputTumLists, RgbGroundTruthAndAssociationsOutOfOrderNameTheLine) {
  TempDir dir("swapped");
  writeTinyTum(dir);
  swapLines(dir / "rgb.txt", 4, 5);  // 100.01 and 100.043333
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
            (dir / "rgb.txt") +
                ":5: timestamp 100.010000 is earlier than line 4's 100.043333 (the list must be in time "
                "order)");
  swapLines(dir / "rgb.txt", 4, 5);
  swapLines(dir / "groundtruth.txt", 2, 3);  // 99.90 and 99.91
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
            (dir / "groundtruth.txt") +
                ":3: timestamp 99.9000 is earlier than line 2's 99.9100 (the list must be in "
                "time order)");
  swapLines(dir / "groundtruth.txt", 2, 3);
  duplicateLine(dir / "groundtruth.txt", 3);
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
            (dir / "groundtruth.txt") + ":4: timestamp 99.9100 repeats line 3's (a duplicated line?)");

  // ICL-NUIM's layout: associations.txt and the frame-numbered ground truth.
  writeText(dir / "associations.txt", "1 depth/1.png 1 rgb/1.png\n0 depth/0.png 0 rgb/0.png\n");
  writeText(dir / "seq.gt.freiburg", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
  fs::remove(dir / "groundtruth.txt");
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
            (dir / "associations.txt") +
                ":2: timestamp 0 is earlier than line 1's 1 (the list must be in time "
                "order)");
  writeText(dir / "associations.txt", "0 depth/0.png 0 rgb/0.png\n1 depth/1.png 1 rgb/1.png\n");
  writeText(dir / "seq.gt.freiburg", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
            (dir / "seq.gt.freiburg") + ":3: timestamp 1 repeats line 2's (a duplicated line?)");
}

TEST(BadInputTumLists, BinaryFileListedAsTextIsQuotedPrintably) {
  TempDir dir("binary_list");
  writeTinyTum(dir);
  fs::copy_file(dir / "depth/0.png", dir / "depth.txt", fs::copy_options::overwrite_existing);
  // A PNG's first line: 0x89 'PNG' '\r'.
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
            (dir / "depth.txt") + ":1: expected 'timestamp filename', found '\\x89PNG'");
  writeText(dir / "depth.txt", std::string(200, '9') + "\n");
  EXPECT_EQ(
      errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
      (dir / "depth.txt") + ":1: expected 'timestamp filename', found '" + std::string(80, '9') + "...'");
}

// ---- 2. lists without images -------------------------------------------------------------------

TEST(BadInputTumLists, ListOfOnlyCommentsListsNoImages) {
  TempDir dir("empty_lists");
  writeTinyTum(dir);
  writeText(dir / "depth.txt", kListHeader);
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }), (dir / "depth.txt") + " lists no images");
  writeTinyTum(dir);
  writeText(dir / "rgb.txt", "");
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }), (dir / "rgb.txt") + " lists no images");
  writeText(dir / "associations.txt", "# nothing\n\n");
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }), (dir / "associations.txt") + " lists no images");
}

// ---- 3. unreadable files and folders: the system's reason --------------------------------------

TEST(BadInputTumFiles, UnreadableFolderGivesTheSystemsReason) {
  TempDir dir("locked");
  writeTinyTum(dir);
  const UnprivilegedOutcome o =
      errorWithPermissionDenied(dir, dir.path().string(), [&] { openRgbdDataset(tumSpec(dir)); });
  SKIP_UNLESS_RAN(o);
  EXPECT_EQ(o.error, tumSpec(dir) + ": cannot read the folder: Permission denied");
}

TEST(BadInputTumFiles, UnreadableListGivesTheSystemsReason) {
  TempDir dir("locked");
  writeTinyTum(dir);
  for (const char* list : {"depth.txt", "rgb.txt", "groundtruth.txt"}) {
    const UnprivilegedOutcome o =
        errorWithPermissionDenied(dir, dir / list, [&] { openRgbdDataset(tumSpec(dir)); });
    SKIP_UNLESS_RAN(o);
    EXPECT_EQ(o.error, (dir / list) + ": cannot open for reading: Permission denied");
  }
}

TEST(BadInputTumFiles, UnreadableImageGivesTheSystemsReason) {
  TempDir dir("locked");
  writeTinyTum(dir);
  const UnprivilegedOutcome o =
      errorWithPermissionDenied(dir, dir / "depth/1.png", [&] { readEveryFrame(tumSpec(dir)); });
  SKIP_UNLESS_RAN(o);
  EXPECT_EQ(o.error, (dir / "depth.txt") + ":5: " + (dir / "depth/1.png") +
                         ": cannot open for reading: Permission denied");
}

TEST(BadInputTumFiles, DirectoryWhereAFileShouldBeSaysSo) {
  TempDir dir("directories");
  writeTinyTum(dir);
  fs::remove(dir / "depth/1.png");
  fs::create_directory(dir / "depth/1.png");
  EXPECT_EQ(errorOf([&] { readEveryFrame(tumSpec(dir)); }),
            (dir / "depth.txt") + ":5: " + (dir / "depth/1.png") + ": is a directory");
  fs::remove(dir / "rgb.txt");
  fs::create_directory(dir / "rgb.txt");
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }), (dir / "rgb.txt") + ": is a directory");
  writeText(dir / "file", "");
  EXPECT_EQ(errorOf([&] { openRgbdDataset("tum:" + (dir / "file")); }),
            "tum:" + (dir / "file") + ": is not a directory");
}

// ---- 4. image sizes, checked before decoding ---------------------------------------------------

TEST(BadInputImages, HeaderClaimingAHugeImageIsRejectedBeforeAllocating) {
  TempDir dir("huge");
  writeTinyTum(dir);
  // A ~100-byte file claiming 40000x40000: 3.2 GB of rows had libpng been asked to decode it.
  claimPngSize(dir / "depth/1.png", 40000, 40000);
  EXPECT_LT(fs::file_size(dir / "depth/1.png"), 200u);
  EXPECT_EQ(
      errorOf([&] { readEveryFrame(tumSpec(dir)); }),
      (dir / "depth.txt") + ":5: " + (dir / "depth/1.png") + ": image too large: 40000x40000 (expected 8x6)");
  writeTinyTum(dir);
  claimPngSize(dir / "rgb/1.png", 9, 6);
  EXPECT_EQ(errorOf([&] { readEveryFrame(tumSpec(dir)); }),
            (dir / "rgb.txt") + ":5: " + (dir / "rgb/1.png") + ": image too large: 9x6 (expected 8x6)");
  // The first frame sets the size; it may be at most kMaxImageSide a side.
  claimPngSize(dir / "depth/0.png", 1000000, 1000000);
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }),
            (dir / "depth.txt") + ":4: " + (dir / "depth/0.png") +
                ": image too large: 1000000x1000000 (each side at most 8192)");
  EXPECT_EQ(errorOf([&] { readColourImage(dir / "depth/0.png"); }),
            (dir / "depth/0.png") + ": image too large: 1000000x1000000 (each side at most 8192)");
}

TEST(BadInputImages, ImageOfAnotherSizeNamesTheFile) {
  TempDir dir("sizes");
  writeTinyTum(dir);
  writeTinyDepth(dir / "depth/3.png", 3, {4, 3});  // a 320x240 frame in a 640x480 sequence, in small
  EXPECT_EQ(errorOf([&] { readEveryFrame(tumSpec(dir)); }),
            (dir / "depth.txt") + ":7: " + (dir / "depth/3.png") + ": wrong image size: 4x3 (expected 8x6)");
  writeTinyTum(dir);
  writeTinyRgb(dir / "rgb/3.png", 3, {8, 5});  // listed on line 6: rgb 2 comes after it in time
  EXPECT_EQ(errorOf([&] { readEveryFrame(tumSpec(dir)); }),
            (dir / "rgb.txt") + ":6: " + (dir / "rgb/3.png") + ": wrong image size: 8x5 (expected 8x6)");
}

TEST(BadInputImages, TruncatedOrEmptyPngNamesTheFile) {
  TempDir dir("truncated");
  writeTinyTum(dir);
  fs::resize_file(dir / "depth/1.png", fs::file_size(dir / "depth/1.png") - 20);
  EXPECT_EQ(errorOf([&] { readEveryFrame(tumSpec(dir)); }),
            (dir / "depth.txt") + ":5: " + (dir / "depth/1.png") +
                ": invalid PNG: the file ends early (truncated)");
  fs::resize_file(dir / "depth/1.png", 0);
  EXPECT_EQ(errorOf([&] { readEveryFrame(tumSpec(dir)); }),
            (dir / "depth.txt") + ":5: " + (dir / "depth/1.png") + ": empty file, not an image");
}

// ---- through the binary ------------------------------------------------------------------------

constexpr uint2 kRunSize{64, 48};  // small, but enough for KinectFusion's pyramid
const char* const kRunArgs = "--backend cpp --param volume.resolution=32";

nlohmann::json readSummary(const std::string& runDir) {
  return nlohmann::json::parse(readText(runDir + "/summary.json"));
}

size_t frameRows(const std::string& runDir) { return readLines(runDir + "/frames.csv").size() - 1; }

// A bad-input run: exit code 2, one line on stderr naming the cause, and a run folder whose
// summary.json records the failure with the same message.
void expectFailedRun(const Outcome& o, const std::string& runDir, const std::string& message) {
  EXPECT_EQ(o.exitCode, 2) << o.err;
  EXPECT_EQ(o.err, "slamperf: error: " + message + "\n");
  const nlohmann::json summary = readSummary(runDir);
  EXPECT_EQ(summary["status"], "failed");
  EXPECT_EQ(summary["error"], message);
}

TEST(BadInputImages, HugeImageThroughTheBinaryKeepsTheFramesBeforeIt) {
  TempDir dir("fr1_huge");
  writeTinyTum(dir, kRunSize);
  auto runInto = [&](const std::string& run) {
    return runSlamperf(
        fmt::format("run kfusion {} --quiet --dataset {} --out {}", kRunArgs, quoted(tumSpec(dir)), quoted(run)), dir);
  };
  claimPngSize(dir / "depth/3.png", 40000, 40000);  // the third frame (depth 2 has no rgb)
  const std::string run = dir / "run";
  expectFailedRun(runInto(run), run,
                  (dir / "depth.txt") + ":7: " + (dir / "depth/3.png") +
                      ": image too large: 40000x40000 (expected 64x48)");
  EXPECT_EQ(frameRows(run), 2u);
  EXPECT_EQ(readLines(run + "/trajectory.txt").size(), 3u) << "a header and the two frames";

  claimPngSize(dir / "depth/0.png", 1000000, 1000000);
  const std::string second = dir / "run2";
  expectFailedRun(runInto(second), second,
                  (dir / "depth.txt") + ":4: " + (dir / "depth/0.png") +
                      ": image too large: 1000000x1000000 (each side at most 8192)");
}

// ---- 5. SLAMBench .raw -------------------------------------------------------------------------

std::string rawSpec(const std::string& path) { return "raw:" + path; }

void putLittleEndian32(std::string& bytes, size_t at, uint32_t value) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = char(value >> (8 * i) & 0xff);
}

TEST(BadInputRaw, AbsurdSizesAreRejectedBeforeAllocating) {
  TempDir dir("raw");
  const std::string path = dir / "seq.raw";
  const uint64_t frameBytes = 16 + 7 * 5 * 5;  // 7x5 frames
  writeRaw(path, 3, {7, 5});
  std::string bytes = readText(path);
  // The first frame claims 8192x8192 (plausible sides): 128 MiB of depth that the file lacks.
  putLittleEndian32(bytes, 0, 8192);
  putLittleEndian32(bytes, 4, 8192);
  writeText(path, bytes);
  EXPECT_EQ(errorOf([&] { openRgbdDataset(rawSpec(path)); }),
            fmt::format("raw:{}: frame 0 is truncated: 134217728 bytes of depth expected at byte 8, the file "
                        "ends at byte {}",
                        path, 3 * frameBytes));
  // A later frame's header: an implausible side, then a size that differs from the first frame's.
  writeRaw(path, 3, {7, 5});
  bytes = readText(path);
  putLittleEndian32(bytes, frameBytes + 4, 100000);
  writeText(path, bytes);
  EXPECT_EQ(errorOf([&] { readEveryFrame(rawSpec(path)); }),
            fmt::format("raw:{}: frame 1 at byte {}: depth size 7x100000 is not plausible (each side must be "
                        "1..8192); is this a SLAMBench .raw file?",
                        path, frameBytes));
  putLittleEndian32(bytes, frameBytes + 4, 6);
  writeText(path, bytes);
  EXPECT_EQ(errorOf([&] { readEveryFrame(rawSpec(path)); }),
            fmt::format("raw:{}: frame 1 at byte {}: depth size 7x6 differs from the first frame's 7x5", path,
                        frameBytes));
}

TEST(BadInputRaw, TruncatedFrameNamesFrameAndOffset) {
  TempDir dir("raw");
  const std::string path = dir / "seq.raw";
  const uint64_t frameBytes = 16 + 7 * 5 * 5;
  writeRaw(path, 2, {7, 5});
  fs::resize_file(path, frameBytes + 8 + 30);  // frame 1's depth cut after 30 of its 70 bytes
  EXPECT_EQ(
      errorOf([&] { readEveryFrame(rawSpec(path)); }),
      fmt::format("raw:{}: frame 1 is truncated: 70 bytes of depth expected at byte {}, the file ends at "
                  "byte {}",
                  path, frameBytes + 8, frameBytes + 38));
  fs::resize_file(path, 5);
  EXPECT_EQ(
      errorOf([&] { openRgbdDataset(rawSpec(path)); }),
      fmt::format("raw:{}: frame 0 is truncated: 8 bytes of depth size expected at byte 0, the file ends "
                  "at byte 5",
                  path));
}

TEST(BadInputRaw, UnreadableFileOrDirectoryGivesTheReason) {
  TempDir dir("raw");
  const std::string path = dir / "seq.raw";
  writeRaw(path, 2, {7, 5});
  fs::create_directory(dir / "folder.raw");
  EXPECT_EQ(errorOf([&] { openRgbdDataset(rawSpec(dir / "folder.raw")); }),
            rawSpec(dir / "folder.raw") + ": is a directory");
  const UnprivilegedOutcome o = errorWithPermissionDenied(dir, path, [&] { openRgbdDataset(rawSpec(path)); });
  SKIP_UNLESS_RAN(o);
  EXPECT_EQ(o.error, rawSpec(path) + ": cannot open for reading: Permission denied");
}

TEST(BadInputRaw, TruncatedFrameThroughTheBinaryKeepsTheFramesBeforeIt) {
  TempDir dir("raw");
  const std::string path = dir / "seq.raw", run = dir / "run";
  const uint64_t frameBytes = 16 + uint64_t(kRunSize.x) * kRunSize.y * 5;
  writeRaw(path, 3, kRunSize);
  fs::resize_file(path, 3 * frameBytes - 100);
  const Outcome o = runSlamperf(
      fmt::format("run kfusion {} --quiet --param camera=60,60,31.5,23.5 --dataset {} --out {}", kRunArgs,
                  quoted(rawSpec(path)), quoted(run)),
      dir);
  expectFailedRun(
      o, run,
      fmt::format("raw:{}: frame 2 is truncated: {} bytes of colour expected at byte {}, the file ends at "
                  "byte {}",
                  path, kRunSize.x * kRunSize.y * 3, 2 * frameBytes + 16 + kRunSize.x * kRunSize.y * 2,
                  3 * frameBytes - 100));
  EXPECT_EQ(frameRows(run), 2u);
}

// ---- 6. the camera: where it comes from --------------------------------------------------------

TEST(DatasetsCamera, CameraFileInTheFolderOverridesTheFolderName) {
  TempDir dir("fr1_with_camera");
  writeTinyTum(dir);
  writeText(dir / "camera.txt", "# fx fy cx cy (pixels)\n\n  500 501.5 3.5e2 200 \n");
  auto dataset = openRgbdDataset(tumSpec(dir));
  const Intrinsics k = *dataset->intrinsics();
  EXPECT_FLOAT_EQ(k.fx, 500);
  EXPECT_FLOAT_EQ(k.fy, 501.5f);
  EXPECT_FLOAT_EQ(k.cx, 350);
  EXPECT_FLOAT_EQ(k.cy, 200);
  EXPECT_EQ(dataset->intrinsicsSource(), dir / "camera.txt");
  EXPECT_NE(dataset->description().find("camera.txt intrinsics"), std::string::npos)
      << dataset->description();
}

TEST(DatasetsCamera, SourceSaysWhereTheIntrinsicsCameFrom) {
  TempDir fr1("rgbd_dataset_freiburg1_xyz"), plain("plain"), icl("living_room_tiny");
  for (const TempDir* dir : {&fr1, &plain, &icl}) writeTinyTum(*dir);
  EXPECT_EQ(openRgbdDataset(tumSpec(fr1))->intrinsicsSource(),
            "TUM freiburg1, from the folder name 'rgbd_dataset_freiburg1_xyz'");
  EXPECT_EQ(openRgbdDataset(tumSpec(plain) + "/")->intrinsicsSource(),
            "TUM default, as the folder name 'plain' names no known camera and there is no camera.txt");
  EXPECT_EQ(openRgbdDataset(tumSpec(icl))->intrinsicsSource(),
            "ICL-NUIM, from the folder name 'living_room_tiny'");
  writeText(icl / "tiny.gt.freiburg", "0 0 0 0 0 0 0 1\n");
  fs::remove(icl / "groundtruth.txt");
  EXPECT_EQ(openRgbdDataset(tumSpec(icl))->intrinsicsSource(),
            "ICL-NUIM, as the folder holds tiny.gt.freiburg");
  EXPECT_EQ(openRgbdDataset("synthetic:room,frames=1,width=16,height=16")->intrinsicsSource(),
            "the synthetic camera");
}

TEST(BadInputCamera, MalformedCameraFileNamesFileAndLine) {
  TempDir dir("fr1_bad_camera");
  writeTinyTum(dir);
  const std::string camera = dir / "camera.txt";
  const std::pair<std::string, std::string> cases[] = {
      {"# fx fy cx cy\n500 501 300\n", ":2: expected 'fx fy cx cy [k1 k2 p1 p2 k3]', found '500 501 300'"},
      {"500 501 300 200 7\n", ":1: expected 'fx fy cx cy [k1 k2 p1 p2 k3]', found '500 501 300 200 7'"},
      {"500 501 300 200 0.1 0.2 0 0\n",
       ":1: expected 'fx fy cx cy [k1 k2 p1 p2 k3]', found '500 501 300 200 0.1 0.2 0 0'"},
      {"500 501 300 200 0.1 0.2 0 0 0 0\n",
       ":1: expected 'fx fy cx cy [k1 k2 p1 p2 k3]', found '500 501 300 200 0.1 0.2 0 0 0 0'"},
      {"500 501 300 nan\n", ":1: expected 'fx fy cx cy [k1 k2 p1 p2 k3]', found '500 501 300 nan'"},
      {"500 501 300 200 0.1 0.2 0 x 0\n",
       ":1: expected 'fx fy cx cy [k1 k2 p1 p2 k3]', found '500 501 300 200 0.1 0.2 0 x 0'"},
      {"500 five 300 200\n", ":1: expected 'fx fy cx cy [k1 k2 p1 p2 k3]', found '500 five 300 200'"},
      {"0 501 300 200\n", ":1: focal lengths must be positive, found fx 0 fy 501"},
      {"500 501 300 200\n\n500 501 300 200\n",
       ":3: a second camera line (line 1 was the first); the file holds one "
       "line 'fx fy cx cy [k1 k2 p1 p2 k3]'"},
      {"# only a comment\n", ": holds no camera line; expected one line 'fx fy cx cy [k1 k2 p1 p2 k3]'"},
  };
  for (const auto& [text, message] : cases) {
    writeText(camera, text);
    EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }), camera + message) << text;
  }
  fs::remove(camera);
  fs::create_directory(camera);
  EXPECT_EQ(errorOf([&] { openRgbdDataset(tumSpec(dir)); }), camera + ": is a directory");
}

TEST(DatasetsCamera, BinaryPrintsTheCameraAndRecordsWhereItCameFrom) {
  TempDir dir("fr1_tiny");
  writeTinyTum(dir, kRunSize);
  const std::string run = dir / "run";
  auto runWith = [&](const std::string& extra) {
    return runSlamperf(fmt::format("run kfusion {} {} --frames 2 --dataset {} --out {} --force", kRunArgs,
                                         extra, quoted(tumSpec(dir)), quoted(run)),
                             dir);
  };
  auto firstLine = [](const std::string& text) { return text.substr(0, text.find('\n')); };

  Outcome o = runWith("");
  ASSERT_EQ(o.exitCode, 0) << o.err;
  const std::string fromName = "TUM freiburg1, from the folder name 'fr1_tiny'";
  EXPECT_EQ(firstLine(o.out), "camera: fx 517.3 fy 516.5 cx 318.6 cy 255.3 (" + fromName + ")");
  EXPECT_EQ(readSummary(run)["dataset"]["camera"]["source"], fromName);

  writeText(dir / "camera.txt", "60 61 31.5 23.5\n");
  o = runWith("");
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_EQ(firstLine(o.out), "camera: fx 60 fy 61 cx 31.5 cy 23.5 (" + (dir / "camera.txt") + ")");
  const nlohmann::json camera = readSummary(run)["dataset"]["camera"];
  EXPECT_EQ(camera["source"], dir / "camera.txt");
  EXPECT_EQ(camera["fy"], 61);

  o = runWith("--param camera=50,51,32,24");  // the parameter still overrides the file
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_EQ(firstLine(o.out), "camera: fx 50 fy 51 cx 32 cy 24 (parameter camera)");

  writeText(dir / "camera.txt", "60 61 31.5\n");
  o = runWith("");
  EXPECT_EQ(o.exitCode, 2);
  EXPECT_EQ(o.err, "slamperf: error: " + (dir / "camera.txt") +
                       ":1: expected 'fx fy cx cy [k1 k2 p1 p2 k3]', found '60 61 31.5'\n");
}

// A set that declares undistort=yes and time=colour (dnaslam) reads a folder whose camera has lens
// distortion corrected, says so on the camera line and records the spec with its options; kfusion
// declares no defaults and reads the same folder as recorded.
TEST(DatasetsCamera, BinaryRecordsTheSetsDatasetDefaultsAndTheCorrection) {
  TempDir dir("tiny_distorted");
  writeTinyTum(dir, kRunSize);
  writeText(dir / "camera.txt", "60 61 31.5 23.5 0.01 -0.002 0 0 0\n");
  const std::string run = dir / "run";
  auto runSet = [&](const std::string& set, const std::string& spec) {
    const char* small =
        set == "kfusion" ? "--param volume.resolution=32" : "--param pyramid.levels=3 --param iterations=5";
    return runSlamperf(fmt::format("run {} --backend cpp --frames 2 --dataset {} --out {} --force {}", set,
                                   quoted(spec), quoted(run), small),
                       dir);
  };
  auto firstLine = [](const std::string& text) { return text.substr(0, text.find('\n')); };
  const std::string camera = "camera: fx 60 fy 61 cx 31.5 cy 23.5 (" + (dir / "camera.txt");
  const std::string corrected = "; lens distortion corrected: k1 0.01 k2 -0.002 p1 0 p2 0 k3 0";

  Outcome o = runSet("dnaslam", tumSpec(dir));
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_EQ(firstLine(o.out), camera + corrected + ")");
  nlohmann::json dataset = readSummary(run)["dataset"];
  EXPECT_EQ(dataset["spec"], tumSpec(dir) + ",undistort=yes,time=colour");
  EXPECT_EQ(dataset["camera"]["source"], (dir / "camera.txt") + corrected);
  EXPECT_NE(dataset["description"].get<std::string>().find("lens distortion corrected, colour times"),
            std::string::npos)
      << dataset["description"];

  o = runSet("dnaslam", tumSpec(dir) + ",undistort=no");  // the spec's own option wins
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_EQ(firstLine(o.out), camera + ")");
  EXPECT_EQ(readSummary(run)["dataset"]["spec"], tumSpec(dir) + ",undistort=no,time=colour");

  o = runSet("kfusion", tumSpec(dir));
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_EQ(firstLine(o.out), camera + ")");
  dataset = readSummary(run)["dataset"];
  EXPECT_EQ(dataset["spec"], tumSpec(dir));
  EXPECT_NE(dataset["description"].get<std::string>().find("lens distortion not corrected"), std::string::npos)
      << dataset["description"];
}

// ---- 7. CARMEN logs ----------------------------------------------------------------------------

std::string carmenSpec(const std::string& path) { return "carmen:" + path; }

std::string goodFlaser(double time) { return flaserLine({"1", "2", "3"}, 0.5, 0.25, 0.1, time); }

// The error of a log whose third line is `bad` between two good scans, or "(no error)".
std::string carmenErrorAtLine3(const TempDir& dir, const std::string& bad) {
  const std::string path = dir / "bad.log";
  writeLines(path, {"# a CARMEN log", goodFlaser(1), bad, goodFlaser(3)});
  return errorOf([&] { openLaserDataset(carmenSpec(path)); });
}

TEST(BadInputCarmen, MalformedFlaserLinesNameTheLineAndTheReason) {
  TempDir dir("carmen");
  const std::string at = (dir / "bad.log") + ":3: FLASER: ";
  EXPECT_EQ(carmenErrorAtLine3(dir, "FLASER 3 1 2 3 0 0 0"), at + "too few fields (8; at least 11 expected)");
  EXPECT_EQ(carmenErrorAtLine3(dir, flaserLine({"1", "x2", "3"}, 0, 0, 0, 2)),
            at + "field 4 (a reading) 'x2' is not a number");
  EXPECT_EQ(carmenErrorAtLine3(dir, flaserLine({"1", "2", "3"}, 0, 0, 0, 2) + " extra"),
            at + "the count does not match the line: n = 3 readings need n + 11 = 14 fields, the line has 15");
  std::string absurd = flaserLine({"1", "2", "3"}, 0, 0, 0, 2);
  absurd.replace(0, 8, "FLASER 200000");
  EXPECT_EQ(carmenErrorAtLine3(dir, absurd),
            at + "field 2 (n (the number of readings)) '200000' is not a whole number in [1, 100000]");
  EXPECT_EQ(carmenErrorAtLine3(dir, flaserLine({"1", "nan", "3"}, 0, 0, 0, 2)),
            at + "field 4 (a reading) 'nan' is not finite");
  EXPECT_EQ(carmenErrorAtLine3(dir, flaserLine({"1", "2", "3"}, 0, std::numeric_limits<double>::infinity(), 0, 2)),
            at + "field 7 (y) 'inf' is not finite");
  EXPECT_EQ(carmenErrorAtLine3(dir, flaserLine({"1", "2", "3"}, 0, 0, 0, 2).replace(13, 1, "1e999")),
            at + "field 5 (a reading) '1e999' is not finite");
  EXPECT_EQ(carmenErrorAtLine3(dir, flaserLine({"-1", "2", "3"}, 0, 0, 0, 2)), at + "reading 1 is negative (-1)");
  EXPECT_EQ(carmenErrorAtLine3(dir, flaserLine({"1", "\x89PNG\x01", "3"}, 0, 0, 0, 2)),
            at + "field 4 (a reading) '\\x89PNG\\x01' is not a number");
  EXPECT_EQ(carmenErrorAtLine3(dir, flaserLine({"1", "2", "3", "4"}, 0, 0, 0, 2)),
            at + "4 readings from -1.5708 rad, 0.785398 rad apart, max range 50 m differ from the first scan's "
                 "(line 2: 3 readings from -1.5708 rad, 1.5708 rad apart, 50 m): a log holds one laser");
}

TEST(BadInputCarmen, TimeGoingBackwardsMoreThanASecondNamesBothLines) {
  TempDir dir("carmen");
  EXPECT_EQ(carmenErrorAtLine3(dir, goodFlaser(0.5)), "(no error)") << "0.5 s early is restamped, not an error";
  EXPECT_EQ(carmenErrorAtLine3(dir, goodFlaser(-0.25)),
            (dir / "bad.log") + ":3: FLASER: time goes backwards: timestamp -0.25 is 1.250 s before line 2's 1 "
                                "(more than 1 s: lines out of order, or logs joined?)");
}

TEST(BadInputCarmen, MalformedRobotLaserAndParamLinesNameTheLine) {
  TempDir dir("carmen");
  const std::string path = dir / "robot.log";
  const std::string good = "ROBOTLASER1 0 -1.5 3 1.5 20 0.01 0 3 1 2 3 0 0 0 0 0 0 0 0 0 0.5 0.2 0 5 host 5";
  writeLines(path, {good, "ROBOTLASER1 0 -1.5 3 1.5 20 0.01 0 3 1 2 3 2 7 0 0 0 0 0 0 0 0.5 0.2 0 6 host 6"});
  EXPECT_EQ(errorOf([&] { openLaserDataset(carmenSpec(path)); }),
            path + ":2: ROBOTLASER1: the count does not match the line: num_readings = 3 and num_remissions = 2 "
                   "need 24 + 3 + 2 = 29 fields, the line has 27");
  writeLines(path, {"PARAM robot_front_laser_max far nohost 0", good});
  EXPECT_EQ(errorOf([&] { openLaserDataset(carmenSpec(path)); }),
            path + ":1: PARAM: field 3 (the parameter's value) 'far' is not a number");
  writeLines(path, {"# only odometry", "ODOM 0 0 0 0 0 0 1 host 1"});
  EXPECT_EQ(errorOf([&] { openLaserDataset(carmenSpec(path)); }),
            path + ": no FLASER or ROBOTLASER1 lines in 2 lines (not a CARMEN log?)");
}

TEST(BadInputCarmen, UnreadableFileGivesTheSystemsReason) {
  TempDir dir("carmen");
  const std::string path = dir / "log.gz";
  writeGzip(path, goodFlaser(1) + "\n");
  EXPECT_EQ(errorOf([&] { openLaserDataset(carmenSpec(dir / "missing.log")); }),
            (dir / "missing.log") + ": does not exist");
  fs::create_directory(dir / "folder.log");
  EXPECT_EQ(errorOf([&] { openLaserDataset(carmenSpec(dir / "folder.log")); }),
            (dir / "folder.log") + ": is a directory");
  const UnprivilegedOutcome o = errorWithPermissionDenied(dir, path, [&] { openLaserDataset(carmenSpec(path)); });
  SKIP_UNLESS_RAN(o);
  EXPECT_EQ(o.error, path + ": cannot open for reading: Permission denied");
}

// zlib notices corruption only as it decompresses: the garbage before may fail to parse first, and
// the error must still say that the data is corrupt.
TEST(BadInputCarmen, CorruptOrTruncatedGzipSaysSo) {
  TempDir dir("carmen");
  std::string text;
  for (int i = 0; i < 200; ++i) text += goodFlaser(i) + "\n";
  const std::string path = dir / "log.gz";
  writeGzip(path, text);
  const std::string bytes = readText(path);
  std::string corrupt = bytes;
  for (size_t i = bytes.size() / 2; i < bytes.size() / 2 + 8; ++i) corrupt[i] = char(~corrupt[i]);
  writeText(path, corrupt);
  expectErrorContaining([&] { openLaserDataset(carmenSpec(path)); }, {path + ": corrupt gzip data"});
  writeText(path, bytes.substr(0, bytes.size() - 12));
  expectErrorContaining([&] { openLaserDataset(carmenSpec(path)); },
                        {path + ": corrupt gzip data after line ", ": unexpected end of file"});
}

}  // namespace
}  // namespace slamperf
