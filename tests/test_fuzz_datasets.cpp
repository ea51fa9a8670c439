// Seeded random corruption of a small TUM folder and a small .raw file. Every mutant either reads
// to its end or stops with a one-line slamperf::Error that names a file of the dataset; none
// crashes, hangs or throws anything else. A few mutants also run through the slamperf binary:
// exit code 0 or 2, and a run folder that is complete or whose summary.json records the failure,
// with no temporary file left behind. Fixed seeds: every run tries the same mutants.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <typeinfo>
#include <vector>

#include "common/error.h"
#include "dataset_test_files.h"
#include "datasets/dataset.h"

namespace slamperf {
namespace {

// std::mt19937's output is fixed by the standard (its distributions are not), so the mutants are
// the same with every standard library.
class Rng {
 public:
  explicit Rng(uint32_t seed) : engine_(seed) {}
  size_t below(size_t n) { return n ? size_t(engine_()) % n : 0; }
  bool oneIn(size_t n) { return below(n) == 0; }
  uint32_t word() { return engine_(); }
  template <class T>
  const T& pick(const std::vector<T>& values) {
    return values[below(values.size())];
  }

 private:
  std::mt19937 engine_;
};

// Ends the test program when one case runs longer than the limit: a hang must fail, not stall CI.
class HangGuard {
 public:
  explicit HangGuard(std::chrono::seconds limit) : limit_(limit), thread_([this] { watch(); }) {}
  ~HangGuard() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  void beginCase(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    case_ = name;
    started_ = std::chrono::steady_clock::now();
  }

 private:
  void watch() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!wake_.wait_for(lock, std::chrono::milliseconds(100), [this] { return done_; })) {
      if (!case_.empty() && std::chrono::steady_clock::now() - started_ > limit_) {
        std::fprintf(stderr, "fuzz case %s ran longer than %lld s: a hang\n", case_.c_str(),
                     static_cast<long long>(limit_.count()));
        std::abort();
      }
    }
  }

  const std::chrono::seconds limit_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool done_ = false;
  std::string case_;
  std::chrono::steady_clock::time_point started_;
  std::thread thread_;  // last: starts once the rest is initialised
};

// ---- mutations ---------------------------------------------------------------------------------

const std::vector<std::string> kOddTokens = {
    "",     "x",           "nan",       "inf", "-1", "0",  "1e308", "100.05",
    "99.9", "depth/0.png", "rgb/9.png", "/",   ".",  "..", "#",     std::string(300, '9')};

// One edit of a line-based text file: lines deleted, duplicated, swapped, fields replaced.
void mutateText(std::string& text, Rng& rng) {
  std::vector<std::string> lines;
  for (size_t start = 0; start < text.size();) {
    const size_t end = std::min(text.find('\n', start), text.size());
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  if (lines.empty()) lines.emplace_back();
  const size_t a = rng.below(lines.size()), b = rng.below(lines.size());
  switch (rng.below(5)) {
    case 0:
      lines.erase(lines.begin() + long(a));
      break;
    case 1:
      lines.insert(lines.begin() + long(a), lines[a]);
      break;
    case 2:
      std::swap(lines[a], lines[b]);
      break;
    case 3: {  // one whitespace-separated field replaced
      std::vector<std::string> fields;
      for (size_t i = 0, j; i < lines[a].size(); i = j + 1) {
        j = std::min(lines[a].find(' ', i), lines[a].size());
        fields.push_back(lines[a].substr(i, j - i));
      }
      if (fields.empty()) fields.emplace_back();
      fields[rng.below(fields.size())] = rng.pick(kOddTokens);
      lines[a].clear();
      for (size_t i = 0; i < fields.size(); ++i) lines[a] += (i ? " " : "") + fields[i];
      break;
    }
    default:
      lines.insert(lines.begin() + long(a), rng.pick(kOddTokens));
      break;
  }
  text.clear();
  for (const std::string& line : lines) text += line + "\n";
}

// One edit of a binary file: a byte flipped, a 32-bit word overwritten, the file cut short, or
// bytes appended. Half the edits fall within 8 bytes after one of the `headers` offsets (where the
// sizes are), as most bytes are pixels that any value suits.
void mutateBytes(std::string& bytes, const std::vector<size_t>& headers, Rng& rng) {
  if (bytes.empty()) {
    bytes = std::string(1 + rng.below(64), char(rng.word()));
    return;
  }
  const size_t at =
      std::min(rng.oneIn(2) ? rng.pick(headers) + rng.below(8) : rng.below(bytes.size()), bytes.size() - 1);
  switch (rng.below(4)) {
    case 0:
      bytes[at] = char(bytes[at] ^ (1 << rng.below(8)));
      break;
    case 1: {
      const uint32_t word = rng.oneIn(2) ? rng.word() : uint32_t(rng.below(20000));
      for (size_t i = 0; i < 4 && at + i < bytes.size(); ++i) bytes[at + i] = char(word >> (8 * i));
      break;
    }
    case 2:
      bytes.resize(at);
      break;
    default:
      bytes += std::string(1 + rng.below(64), char(rng.word()));
      break;
  }
}

// One mutation of the file `path` (relative to `root`): an edit of its content as text or bytes,
// or the file replaced (by nothing, an empty file, a directory, or another of the files).
void mutateFile(const fs::path& root, const std::vector<std::string>& files, const std::string& path,
                Rng& rng) {
  const fs::path file = root / path;
  if (!fs::is_regular_file(file)) return;  // an earlier mutation removed it
  const bool text = file.extension() == ".txt";
  switch (rng.below(text ? 12 : 14)) {
    case 0:
      fs::remove(file);
      return;
    case 1:
      fs::remove(file);
      fs::create_directory(file);
      return;
    case 2:
      fs::resize_file(file, 0);
      return;
    case 3: {
      const fs::path other = root / rng.pick(files);
      if (other != file && fs::is_regular_file(other)) {
        fs::copy_file(other, file, fs::copy_options::overwrite_existing);
      }
      return;
    }
    case 4:
      if (!text) {  // a PNG claiming another size, CRC intact (a header check's work, not libpng's)
        claimPngSize(file.string(), rng.oneIn(2) ? rng.word() : uint32_t(rng.below(100)),
                     rng.oneIn(2) ? rng.word() : uint32_t(rng.below(100)));
        return;
      }
      break;
    default:
      break;
  }
  std::string content = readText(file.string());
  // A PNG's signature, then its IHDR: length, type, width, height, bit depth and colour type.
  text ? mutateText(content, rng) : mutateBytes(content, {0, 8, 16, 24}, rng);
  writeText(file.string(), content);
}

// ---- checks ------------------------------------------------------------------------------------

struct Tally {
  size_t cases = 0, readToTheEnd = 0, failedCleanly = 0;
};

// Reads `spec` to its end (at most `maxFrames`: a reader must not invent frames). An Error must be
// one line naming `named` (the dataset's folder or file); any other exception is a failure.
void expectReadsOrFailsCleanly(const std::string& spec, const std::string& named, const std::string& caseName,
                               size_t maxFrames, Tally& tally) {
  ++tally.cases;
  try {
    std::unique_ptr<RgbdDataset> dataset = openRgbdDataset(spec);
    RgbdFrame frame;
    size_t frames = 0;
    while (dataset->next(frame)) {
      ASSERT_LE(++frames, maxFrames) << caseName;
      ASSERT_EQ(frame.depthMm.size(), size_t(frame.depthSize.x) * frame.depthSize.y) << caseName;
    }
    ++tally.readToTheEnd;
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(named), std::string::npos)
        << caseName << ": the message names no file: " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << caseName << ": not one line: " << message;
    ++tally.failedCleanly;
  } catch (const std::exception& e) {
    ADD_FAILURE() << caseName << ": " << typeid(e).name() << " instead of slamperf::Error: " << e.what();
  }
}

// A run folder after `slamperf run`: complete, or a summary.json recording the failure; never a
// temporary file.
void expectRunFolderWhole(const Outcome& o, const fs::path& runDir, const std::string& caseName) {
  ASSERT_TRUE(o.exitCode == 0 || o.exitCode == 2) << caseName << ": exit code " << o.exitCode << "\n"
                                                  << o.err;
  if (o.exitCode == 2) {
    EXPECT_EQ(o.err.rfind("slamperf: error: ", 0), 0u) << caseName << ": " << o.err;
    EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << caseName << ": not one line: " << o.err;
  }
  ASSERT_TRUE(fs::exists(runDir / "summary.json")) << caseName;
  const nlohmann::json summary = nlohmann::json::parse(readText((runDir / "summary.json").string()));
  if (o.exitCode == 0) {
    EXPECT_EQ(summary["status"], "complete") << caseName;
    EXPECT_TRUE(fs::exists(runDir / "frames.csv")) << caseName;
    EXPECT_TRUE(fs::exists(runDir / "trajectory.txt")) << caseName;
  } else {
    EXPECT_EQ(summary["status"], "failed") << caseName;
    EXPECT_EQ("slamperf: error: " + summary["error"].get<std::string>() + "\n", o.err) << caseName;
  }
  for (const fs::directory_entry& entry : fs::recursive_directory_iterator(runDir)) {
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << caseName << ": left " << entry.path();
  }
}

// ---- the fuzz test -----------------------------------------------------------------------------

constexpr uint2 kTumSize{64, 48}, kRawSize{32, 24};  // KinectFusion's pyramid must fit (binary runs)
constexpr size_t kTumCases = 240, kRawCases = 120, kBinaryEvery = 40;
constexpr uint32_t kSeed = 20240612;

// Where a .raw file's sizes are: each frame's depth header and colour header.
std::vector<size_t> rawHeaderOffsets(size_t frames, uint2 size) {
  const size_t pixels = size_t(size.x) * size.y, frameBytes = 16 + pixels * 5;
  std::vector<size_t> offsets;
  for (size_t f = 0; f < frames; ++f) {
    offsets.push_back(f * frameBytes);
    offsets.push_back(f * frameBytes + 8 + pixels * 2);
  }
  return offsets;
}

std::vector<std::string> tumFiles() {
  std::vector<std::string> files = {"rgb.txt", "depth.txt", "groundtruth.txt", "camera.txt"};
  for (int i = 0; i < 5; ++i) {
    files.push_back(fmt::format("depth/{}.png", i));
    files.push_back(fmt::format("rgb/{}.png", i));
  }
  return files;
}

TEST(DatasetsFuzz, MutatedTumFoldersAndRawFilesReadOrFailWithOneLineNamingTheFile) {
  HangGuard guard(std::chrono::seconds(60));
  TempDir base("fr1_base"), work("cases");
  writeTinyTum(base, kTumSize);
  writeText(base / "camera.txt", "# fx fy cx cy\n60 60 31.5 23.5\n");
  const std::string baseRaw = work / "base.raw";
  writeRaw(baseRaw, 3, kRawSize);
  const std::vector<size_t> rawHeaders = rawHeaderOffsets(3, kRawSize);
  const std::vector<std::string> files = tumFiles();
  Tally tum, raw;
  size_t binaryRuns = 0;
  const auto start = std::chrono::steady_clock::now();

  for (size_t c = 0; c < kTumCases; ++c) {
    Rng rng(kSeed + uint32_t(c));
    const std::string name = fmt::format("fr1_case_{:03d}", c);
    const fs::path folder = work.path() / name;
    fs::copy(base.path(), folder, fs::copy_options::recursive);
    const size_t mutations = 1 + rng.below(3);
    for (size_t m = 0; m < mutations; ++m) mutateFile(folder, files, rng.pick(files), rng);
    guard.beginCase(name);
    expectReadsOrFailsCleanly("tum:" + folder.string(), folder.string(), name, 10, tum);
    if (c % kBinaryEvery == 0) {
      TempDir runDir("run_" + name);
      const fs::path run = runDir.path() / "run";
      const Outcome o = runSlamperf(
          fmt::format("run kfusion --backend cpp --quiet --param volume.resolution=32 --dataset {} --out {}",
                      quoted("tum:" + folder.string()), quoted(run.string())),
          runDir, "", 50);
      expectRunFolderWhole(o, run, name);
      ++binaryRuns;
    }
    fs::remove_all(folder);
  }

  for (size_t c = 0; c < kRawCases; ++c) {
    Rng rng(kSeed + 100000 + uint32_t(c));
    const std::string name = fmt::format("raw_case_{:03d}", c);
    const std::string path = (work.path() / (name + ".raw")).string();
    std::string bytes = readText(baseRaw);
    const size_t mutations = 1 + rng.below(3);
    for (size_t m = 0; m < mutations; ++m) mutateBytes(bytes, rawHeaders, rng);
    writeText(path, bytes);
    guard.beginCase(name);
    expectReadsOrFailsCleanly("raw:" + path, path, name, 10, raw);
    if (c % kBinaryEvery == 0) {
      TempDir runDir("run_" + name);
      const fs::path run = runDir.path() / "run";
      const Outcome o = runSlamperf(
          fmt::format(
              "run kfusion --backend cpp --quiet --param volume.resolution=32 --param camera=30,30,15.5,11.5 "
              "--dataset {} --out {}",
              quoted("raw:" + path), quoted(run.string())),
          runDir, "", 50);
      expectRunFolderWhole(o, run, name);
      ++binaryRuns;
    }
    fs::remove(path);
  }

  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "fuzz: %zu TUM mutants (%zu read to the end, %zu errors), %zu .raw mutants (%zu, %zu), %zu through "
      "the binary, %.1f s\n",
      tum.cases, tum.readToTheEnd, tum.failedCleanly, raw.cases, raw.readToTheEnd, raw.failedCleanly,
      binaryRuns, seconds);
  // Both outcomes occur, so the mutations neither miss the readers nor only break the first step.
  EXPECT_GT(tum.readToTheEnd, 0u);
  EXPECT_GT(tum.failedCleanly, kTumCases / 4);
  EXPECT_GT(raw.readToTheEnd, 0u);
  EXPECT_GT(raw.failedCleanly, kRawCases / 4);
}

}  // namespace
}  // namespace slamperf
