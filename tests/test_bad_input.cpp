// Issue 12, "every bad input handled", for run, eval and report: each case of the issue (numbered as
// there) runs the real binary, or the function that decides, and checks the exit code, the one-line
// message (file, line or key, and the system's reason) and what the run folder holds afterwards.
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "files.h"
#include "host_memory.h"
#include "memory_fit.h"
#include "run.h"
#include "run_support.h"
#include "trajectory.h"

extern char** environ;

namespace slamperf {
namespace {
namespace fs = std::filesystem;
using namespace slamperf::test;
using json = nlohmann::json;

// A run of a few frames into a 32^3 volume on the serial backend: a second or two under the sanitizers.
std::string tinyRun(const std::string& dataset = "synthetic:room,width=160,height=120", int frames = 3) {
  return fmt::format("run kfusion --backend cpp --dataset {} --param volume.resolution=32 --frames {}",
                     quoted(dataset), frames);
}
const std::string kTinyRun = tinyRun();

json summaryOf(const std::string& runDir) { return json::parse(readText(runDir + "/summary.json")); }

// Every file in the folder, by name, with its contents: to show that a folder was left untouched.
std::vector<std::pair<std::string, std::string>> snapshot(const std::string& dir) {
  std::vector<std::pair<std::string, std::string>> files;
  for (const auto& entry : fs::directory_iterator(dir))
    files.emplace_back(entry.path().filename().string(), readText(entry.path().string()));
  std::sort(files.begin(), files.end());
  return files;
}

bool hasTemporaryFile(const std::string& dir) {
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().extension() == ".tmp") return true;
  return false;
}

// ---- 5: camera intrinsics and runs that never track --------------------------------------------------

TEST(BadInputCamera, ZeroNegativeOrNonFiniteFocalLengthsAreRejectedNamingTheKey) {
  TempDir dir;
  for (const char* camera : {"0,0,0,0", "-525,525,80,60", "525,0,80,60"}) {
    const Outcome o = runSlamperf(kTinyRun + " --param camera=" + camera + " --out " + quoted(dir / "run"), dir);
    expectUserError(o);
    EXPECT_CONTAINS(o.err, fmt::format("--param: parameter 'camera' = '{}': the focal lengths fx and fy", camera));
    EXPECT_FALSE(fs::exists(dir / "run"));  // found before anything was written
  }
  Outcome o = runSlamperf(kTinyRun + " --param camera=inf,525,80,60 --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "parameter 'camera' = 'inf,525,80,60': 'inf' is not a number");
  writeText(dir / "camera.yaml", "params:\n  mu: 0.1\n  camera: [0, 0, 80, 60]\n");
  o = runSlamperf(kTinyRun + " --config " + quoted(dir / "camera.yaml") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "camera.yaml:3: parameter 'camera'");
}

TEST(BadInputTracking, RunThatNeverTracksSaysSoOnTheConsoleAndInTheSummary) {
  TempDir dir;
  const Outcome o = runSlamperf(kTinyRun + " --param icp.iterations=0,0,0 --out " + quoted(dir / "run"), dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_CONTAINS(o.err, "slamperf: warning: tracking failed on most frames: 0 of the 2 frames after the first");
  const json s = summaryOf(dir / "run");
  EXPECT_EQ(s["tracking_failed"], true);
  ASSERT_EQ(s["warnings"].size(), 1u);
  EXPECT_CONTAINS(s["warnings"][0].get<std::string>(), "tracking failed on most frames");
}

// ---- 6: --config that is a directory or cannot be read -----------------------------------------------

TEST(BadInputConfig, DirectoryOrUnreadableConfigIsAnErrorWithTheReason) {
  TempDir dir;
  fs::create_directories(dir / "configs");
  Outcome o = runSlamperf(kTinyRun + " --config " + quoted(dir / "configs") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "configs: is a directory");
  // Root reads any file whatever its mode; a symlink loop and /proc/self/mem (whose first page is
  // unmapped) fail for everyone, in open() and in read().
  fs::create_symlink("loop.yaml", dir / "loop.yaml");
  o = runSlamperf(kTinyRun + " --config " + quoted(dir / "loop.yaml") + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "loop.yaml: cannot open for reading: Too many levels of symbolic links");
  o = runSlamperf(kTinyRun + " --config /proc/self/mem --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "/proc/self/mem: cannot read: Input/output error");
  EXPECT_FALSE(fs::exists(dir / "run"));
}

// ---- 7: an --out folder that cannot be written -------------------------------------------------------

TEST(BadInputOut, UnwritableFolderFailsBeforeComputingWithTheReason) {
  TempDir dir;
  writeText(dir / "file", "a regular file\n");
  // Tests run as root, which chmod does not stop: a path under a regular file fails for anyone
  // (ENOTDIR), and sysfs refuses new files even to root (EACCES).
  Outcome o = runSlamperf(kTinyRun + " --out " + quoted(dir / "file/run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "file/run: cannot create the run folder: Not a directory");
  EXPECT_EQ(o.out, "");  // nothing ran
  // sysfs says EACCES, or EROFS where a container mounts it read-only: whatever this test is told.
  if (!fs::is_directory("/sys/kernel")) GTEST_SKIP() << "no /sys/kernel here";
  const int probe = open("/sys/kernel/slamperf-test", O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (probe >= 0) {
    close(probe);
    unlink("/sys/kernel/slamperf-test");
    GTEST_SKIP() << "/sys/kernel is writable here";
  }
  const std::string reason = std::strerror(errno);
  o = runSlamperf(kTinyRun + " --out /sys/kernel", dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, "/sys/kernel: cannot write in the run folder: " + reason);
}

// ---- 8: a full disk ------------------------------------------------------------------------------------

// A temporary file that is a link to /dev/full: every write to it fails with ENOSPC.
void makeTemporaryFileOfAFullDisk(const std::string& path) { fs::create_symlink("/dev/full", path + ".tmp"); }

TEST(BadInputFullDisk, AtomicWriteSaysWhyAndLeavesNoTemporaryFile) {
  TempDir dir;
  writeText(dir / "summary.json", "previous\n");
  makeTemporaryFileOfAFullDisk(dir / "summary.json");
  EXPECT_EQ(errorOf([&] { writeFileAtomic(dir / "summary.json", std::string(100000, 'x')); }),
            dir / "summary.json: cannot write: No space left on device");
  EXPECT_FALSE(fs::exists(fs::symlink_status(dir / "summary.json.tmp")));
  EXPECT_EQ(readText(dir / "summary.json"), "previous\n");  // the old file is as it was
}

TEST(BadInputFullDisk, RunSaysWhySummaryFailedAndKeepsTheRest) {
  TempDir dir;
  fs::create_directories(dir / "run");
  makeTemporaryFileOfAFullDisk(dir / "run/summary.json");
  const Outcome o = runSlamperf(kTinyRun + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "run/summary.json: cannot write: No space left on device");
  EXPECT_FALSE(fs::exists(dir / "run/summary.json"));
  EXPECT_FALSE(hasTemporaryFile(dir / "run"));
  EXPECT_EQ(readTumTrajectory(dir / "run/trajectory.txt").size(), 3u);  // what could be written, was
  EXPECT_EQ(lines(readText(dir / "run/frames.csv")).size(), 1u + 3);
}

// ---- 9: interrupts, early and mid-run -----------------------------------------------------------------

// The binary started without a shell (so that signals reach it, not a shell), output to files.
class SlamperfProcess {
 public:
  SlamperfProcess(const std::vector<std::string>& args, const TempDir& dir)
      : out_(dir / "stdout.txt"), err_(dir / "stderr.txt") {
    std::vector<std::string> words = {SLAMPERF_BINARY};
    words.insert(words.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(w.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&files, STDERR_FILENO, err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    // The signals under test at their default, even where this test inherited them ignored (`&`).
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    sigset_t defaults;
    sigemptyset(&defaults);
    for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&defaults, s);
    posix_spawnattr_setsigdefault(&attributes, &defaults);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGDEF);
    const int failed = posix_spawn(&pid_, SLAMPERF_BINARY, &files, &attributes, argv.data(), environ);
    posix_spawnattr_destroy(&attributes);
    posix_spawn_file_actions_destroy(&files);
    if (failed) throw std::runtime_error("posix_spawn failed");
  }
  ~SlamperfProcess() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  void signal(int s) const { kill(pid_, s); }
  // Exit code; a death by a signal reads as minus the signal.
  Outcome wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    Outcome o;
    o.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? -WTERMSIG(status) : -1000;
    o.out = readText(out_);
    o.err = readText(err_);
    return o;
  }

 private:
  std::string out_, err_;
  pid_t pid_ = -1;
};

// Polls until `done` (a minute at most: sanitizer builds on busy machines are slow).
bool waitUntil(const std::function<bool()>& done) {
  for (int i = 0; i < 6000; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// Longer than any test waits: it ends only by the signal.
const std::vector<std::string> kLongRun = {"run",       "kfusion", "--backend", "cpp", "--dataset",
                                           "synthetic:room,width=64,height=48,frames=100000",
                                           "--param",   "volume.resolution=32", "--quiet"};

// The run stopped where the signal found it, with a complete folder and exit 128 + signal.
void expectInterrupted(const Outcome& o, const std::string& runDir, int signal, const char* name) {
  EXPECT_EQ(o.exitCode, 128 + signal) << o.err;
  EXPECT_EQ(o.err, fmt::format("slamperf: interrupted by {} (signal {})\n", name, signal));
  const json s = summaryOf(runDir);
  EXPECT_EQ(s["status"], "failed");
  EXPECT_EQ(s["error"], fmt::format("interrupted by {} (signal {})", name, signal));
  const size_t processed = s["frames"]["processed"];
  EXPECT_EQ(lines(readText(runDir + "/frames.csv")).size(), 1 + processed);
  EXPECT_EQ(readTumTrajectory(runDir + "/trajectory.txt").size(), processed);
  EXPECT_FALSE(hasTemporaryFile(runDir));
}

TEST(BadInputInterrupt, SignalWhileTheRunSetsUpEndsItLikeCtrlCLater) {
  const std::pair<int, const char*> signals[] = {{SIGINT, "SIGINT"}, {SIGTERM, "SIGTERM"}, {SIGHUP, "SIGHUP"}};
  for (const auto& [signal, name] : signals) {
    SCOPED_TRACE(name);
    TempDir dir;
    std::vector<std::string> args = kLongRun;
    // A 256^3 volume takes a while to allocate and clear: the signal comes while the run sets up.
    args.insert(args.end(), {"--param", "volume.resolution=256", "--out", dir / "run"});
    SlamperfProcess process(args, dir);
    ASSERT_TRUE(waitUntil([&] { return fs::exists(dir / "run/frames.csv"); }));
    process.signal(signal);
    expectInterrupted(process.wait(), dir / "run", signal, name);
  }
}

TEST(BadInputInterrupt, SignalMidRunKeepsEveryFrameProcessed) {
  TempDir dir;
  std::vector<std::string> args = kLongRun;
  args.insert(args.end(), {"--out", dir / "run"});
  SlamperfProcess process(args, dir);
  ASSERT_TRUE(waitUntil([&] { return lines(readText(dir / "run/frames.csv")).size() >= 4; }));
  process.signal(SIGHUP);
  const Outcome o = process.wait();
  expectInterrupted(o, dir / "run", SIGHUP, "SIGHUP");
  EXPECT_GE(summaryOf(dir / "run")["frames"]["processed"].get<int>(), 3);
}

// ---- 10, 11, 12: eval ------------------------------------------------------------------------------------

// `count` poses at 30 Hz moving along x.
std::string writeTrajectory(const TempDir& dir, const std::string& name, int count) {
  Trajectory t;
  for (int i = 0; i < count; ++i) {
    StampedPose p;
    p.time = i / 30.0;
    p.pose.translation() = Eigen::Vector3d(0.01 * i, 0, 0);
    t.push_back(p);
  }
  writeTumTrajectory(dir / name, t);
  return dir / name;
}

TEST(BadInputEval, TrajectoryShorterThanTheRpeIntervalReportsRpeUnavailable) {
  TempDir dir;
  const std::string trajectory = writeTrajectory(dir, "short.txt", 10);  // 0.3 s
  const Outcome o = runSlamperf("eval --gt " + quoted(trajectory) + " --est " + quoted(trajectory), dir);
  EXPECT_EQ(o.exitCode, 0) << o.err;
  EXPECT_EQ(o.err, "");
  EXPECT_CONTAINS(o.out, "absolute_translational_error.rmse 0.000000 m");
  EXPECT_CONTAINS(o.out, "rpe not available: relative pose error: no pose pair 1 s apart");
  EXPECT_CONTAINS(o.out, "a --delta shorter than that span");
}

TEST(BadInputEval, EmptyCommentOnlyOrDevNullTrajectoryHasNoPoses) {
  TempDir dir;
  const std::string good = writeTrajectory(dir, "good.txt", 10);
  writeText(dir / "empty.txt", "");
  writeText(dir / "comments.txt", "# timestamp tx ty tz qx qy qz qw\n\n# nothing else\n");
  for (const std::string& bad : {dir / "empty.txt", dir / "comments.txt", std::string("/dev/null")}) {
    SCOPED_TRACE(bad);
    Outcome o = runSlamperf("eval --gt " + quoted(bad) + " --est " + quoted(good), dir);
    expectUserError(o);
    EXPECT_CONTAINS(o.err, bad + ": no poses");
    o = runSlamperf("eval --gt " + quoted(good) + " --est " + quoted(bad), dir);
    expectUserError(o);
    EXPECT_CONTAINS(o.err, bad + ": no poses");
  }
}

TEST(BadInputEval, OptionErrorsNameTheOption) {
  TempDir dir;
  const std::string good = writeTrajectory(dir, "good.txt", 40);
  const std::string files = " --gt " + quoted(good) + " --est " + quoted(good);
  const std::pair<const char*, const char*> cases[] = {
      {"--max-dt inf", "--max-dt inf: expected a finite number of seconds >= 0"},
      {"--max-dt nan", "--max-dt nan: expected a finite number of seconds >= 0"},
      {"--max-dt -0.5", "--max-dt -0.5: expected a finite number of seconds >= 0"},
      {"--delta inf", "--delta inf: expected a finite number of seconds > 0"},
      {"--delta 0", "--delta 0: expected a finite number of seconds > 0"},
      {"--delta abc", "--delta"}};
  for (const auto& [option, message] : cases) {
    SCOPED_TRACE(option);
    const Outcome o = runSlamperf(std::string("eval ") + option + files, dir);
    expectUserError(o);
    EXPECT_CONTAINS(o.err, message);
  }
}

// ---- 13: report ----------------------------------------------------------------------------------------

TEST(BadInputReport, SummaryThatIsADirectoryOrUnreadableGivesTheReason) {
  TempDir dir;
  fs::create_directories(dir / "a/summary.json");
  Outcome o = runSlamperf("report " + quoted(dir / "a"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "a/summary.json: is a directory");
  fs::create_directories(dir / "b");
  fs::create_symlink("summary.json", dir / "b/summary.json");
  o = runSlamperf("report " + quoted(dir / "b"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "b/summary.json: cannot open for reading: Too many levels of symbolic links");
  o = runSlamperf("report " + quoted(dir / "nothing"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, dir / "nothing: no summary.json here");
}

// ---- 14: why a failed run has no accuracy ------------------------------------------------------------

TEST(BadInputAccuracy, RunThatFailedOnItsGroundTruthDoesNotClaimThereIsNone) {
  TempDir dir;
  const std::string tum = writeTumFolder(dir, 3);
  writeText(tum + "/groundtruth.txt", "# timestamp tx ty tz qx qy qz qw\n1000.0 0 0 0 0 0 0\n");
  const Outcome o =
      runSlamperf("run --backend cpp --dataset tum:" + quoted(tum) + kTumCamera + " --out " + quoted(dir / "run"), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, tum + "/groundtruth.txt:2");
  const json accuracy = summaryOf(dir / "run")["accuracy"];
  const std::string why = accuracy["ate_unavailable"];
  EXPECT_CONTAINS(why, "not evaluated: the run stopped before its dataset and ground truth were read");
  EXPECT_EQ(why.find("no ground truth"), std::string::npos) << why;
}

// ---- 15: a folder holding a previous run -------------------------------------------------------------

TEST(BadInputPreviousRun, IsKeptUnlessForcedAndReplacedOnlyOnceTheNewRunHasResults) {
  TempDir dir;
  const std::string run = dir / "run";
  ASSERT_EQ(runSlamperf(kTinyRun + " --out " + quoted(run), dir).exitCode, 0);
  const auto previous = snapshot(run);

  Outcome o = runSlamperf(kTinyRun + " --out " + quoted(run), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.err, run + " holds a previous run; use --force to replace it, or another --out");
  EXPECT_EQ(snapshot(run), previous);

  // A typo in --dataset with --force: the new run never had results, so the old one stays whole.
  o = runSlamperf(tinyRun("tum:" + dir / "typo") + " --force --out " + quoted(run), dir);
  expectUserError(o);
  EXPECT_CONTAINS(o.out, "unchanged: it still holds the previous run");
  EXPECT_EQ(snapshot(run), previous);

  o = runSlamperf(tinyRun("synthetic:room,width=160,height=120", 2) + " --force --out " + quoted(run), dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_EQ(summaryOf(run)["frames"]["processed"], 2);
  EXPECT_EQ(lines(readText(run + "/frames.csv")).size(), 1u + 2);
}

// ---- 16: a configuration too big for the memory --------------------------------------------------------

// In a child process (fork, no exec: an exec'd sanitizer build could not even start under the
// limit) with 1 GB of address space left, a 1024^3 volume (4.3 GB) must fail before allocating.
TEST(BadInputMemory, VolumeBeyondTheMemoryLimitNamesTheParameterBeforeAllocating) {
  TempDir dir;
  int pipeFds[2];
  ASSERT_EQ(pipe(pipeFds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(pipeFds[0]);
    std::string message = "(no error)";
    try {
      std::ifstream status("/proc/self/status");
      uint64_t vmKb = 0;
      for (std::string line; std::getline(status, line);)
        if (line.rfind("VmSize:", 0) == 0) vmKb = std::stoull(line.substr(7));
      const rlimit limit = {rlim_t(vmKb * 1024 + 2000000000ull), RLIM_INFINITY};  // "1.9 GB", not "1000 MB"
      setrlimit(RLIMIT_AS, &limit);
      RunOptions options;
      options.backend = "cpp";
      options.dataset = "synthetic:room,width=160,height=120";
      options.params = {"volume.resolution=1024"};
      options.frames = 1;
      options.out = dir / "run";
      options.quiet = true;
      std::ostringstream console;
      runBenchmark(options, console);
    } catch (const std::exception& e) {
      message = e.what();
    }
    const ssize_t written = write(pipeFds[1], message.data(), message.size());
    _exit(written == ssize_t(message.size()) ? 0 : 1);
  }
  close(pipeFds[1]);
  std::string message;
  char chunk[512];
  for (ssize_t n; (n = read(pipeFds[0], chunk, sizeof chunk)) > 0;) message.append(chunk, size_t(n));
  close(pipeFds[0]);
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_CONTAINS(message, "volume.resolution=1024 needs 4.3 GB of host memory for the TSDF volume and ");
  EXPECT_CONTAINS(message, "GB are available (under the address-space limit, RLIMIT_AS)");
  EXPECT_EQ(summaryOf(dir / "run")["error"], message);
}

// A GPU's memory cannot be exhausted here; the check it gets is tested on made-up figures.
TEST(BadInputMemory, VolumeBeyondADevicesMemoryOrLargestBufferNamesTheParameter) {
  const MemoryUse needs{"TSDF volume", 4294967296, "images", 2000000};
  EXPECT_NO_THROW(checkFitsDevice("volume.resolution=1024", needs, {80000000000, 80000000000, "test"}, "GPU"));
  EXPECT_EQ(errorOf([&] { checkFitsDevice("volume.resolution=1024", needs, {3000000000, 6000000000, "free (test)"}, "GPU"); }),
            "volume.resolution=1024 needs 4.3 GB of device memory for the TSDF volume and 2 MB for images; GPU has "
            "3.0 GB (free (test))");
  EXPECT_EQ(errorOf([&] {
              checkFitsDevice("volume.resolution=1024", needs, {16000000000, 2000000000, "max alloc (test)"}, "GPU");
            }),
            "volume.resolution=1024 needs one buffer of 4.3 GB for the TSDF volume; the largest GPU allocates is "
            "2.0 GB (max alloc (test))");
}

TEST(BadInputMemory, BytesReadAsPeopleWriteThem) {
  EXPECT_EQ(formatBytes(4294967296), "4.3 GB");
  EXPECT_EQ(formatBytes(120000000), "120 MB");
  EXPECT_EQ(formatBytes(15000), "15 kB");
}

// ---- 17: ground truth in the run folder ----------------------------------------------------------------

TEST(BadInputGroundTruth, SyntheticRunWritesItsGroundTruthForOtherTools) {
  TempDir dir;
  const Outcome o = runSlamperf(kTinyRun + " --out " + quoted(dir / "run"), dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_EQ(o.err, "");  // a tracked run: no warnings
  const Trajectory truth = readTumTrajectory(dir / "run/groundtruth.txt");
  const Trajectory estimate = readTumTrajectory(dir / "run/trajectory.txt");
  ASSERT_EQ(truth.size(), 3u);
  for (size_t i = 0; i < truth.size(); ++i) EXPECT_EQ(truth[i].time, estimate[i].time);
  const json s = summaryOf(dir / "run");
  EXPECT_EQ(s["tracking_failed"], false);
  EXPECT_TRUE(s["warnings"].empty());
  const Outcome eval = runSlamperf(
      "eval --gt " + quoted(dir / "run/groundtruth.txt") + " --est " + quoted(dir / "run/trajectory.txt"), dir);
  ASSERT_EQ(eval.exitCode, 0) << eval.err;
  EXPECT_CONTAINS(eval.out, fmt::format("absolute_translational_error.rmse {:.6f} m",
                                        s["accuracy"]["ate"]["rmse_m"].get<double>()));
}

// ---- no measured frames ----------------------------------------------------------------------------------

TEST(BadInputWarmup, RunWithOnlyWarmupFramesPrintsNoMadeUpTimes) {
  TempDir dir;
  const Outcome o = runSlamperf(kTinyRun + " --warmup 5 --out " + quoted(dir / "run"), dir);
  ASSERT_EQ(o.exitCode, 0) << o.err;
  EXPECT_CONTAINS(o.out, "no frames measured: all 3 processed frames were warm-up (--warmup 5)");
  EXPECT_EQ(o.out.find("0.000"), std::string::npos) << o.out;
  const json s = summaryOf(dir / "run");
  EXPECT_EQ(s["frames"]["measured"], 0);
  for (const char* field : {"mean_ms", "median_ms", "min_ms", "max_ms", "total_ms"}) {
    EXPECT_TRUE(s["computation"][field].is_null()) << field;
    EXPECT_TRUE(s["kernels"]["integrate"][field].is_null()) << field;
  }
  EXPECT_TRUE(s["fps"]["computation"].is_null());
  EXPECT_EQ(s["warmup"]["computation"]["frames"], 3);
}

}  // namespace
}  // namespace slamperf
