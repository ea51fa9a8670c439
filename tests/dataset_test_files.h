// Small datasets that dataset tests write for themselves (a five-frame TUM folder, .raw files),
// the temporary folders they live in, and running the slamperf binary on them.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common/device.h"
#include "datasets/dataset.h"
#include "image_io.h"

namespace slamperf {

namespace fs = std::filesystem;

// A fresh directory under the system's temporary directory, removed with everything in it.
class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    static std::atomic<int> counter{0};
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("slamperf_" + std::string(test ? test->name() : "test") + "_" + std::to_string(::getpid()) +
             "_" + std::to_string(counter++)) /
            name;
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_.parent_path(), ec);
  }
  const fs::path& path() const { return path_; }
  std::string operator/(const std::string& child) const { return (path_ / child).string(); }

 private:
  fs::path path_;
};

// Runs `action`, expecting an Error whose message contains every one of `parts`.
inline void expectErrorContaining(const std::function<void()>& action,
                                  const std::vector<std::string>& parts) {
  try {
    action();
    ADD_FAILURE() << "expected slamperf::Error containing '" << parts.front() << "'";
  } catch (const Error& e) {
    const std::string message = e.what();
    for (const std::string& part : parts) EXPECT_NE(message.find(part), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one-line message expected: " << message;
  }
}

inline void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

inline constexpr uint2 kTinySize{8, 6};

// Depth frame `index`: every value 5000 * (1 + index / 10) (i.e. 1000 + 100 index mm), except
// pixels 0..2 that test the conversion: 0 -> 0, 5003 -> 1001 (rounded), 65535 -> 13107.
inline void writeTinyDepth(const std::string& path, int index, uint2 size = kTinySize) {
  std::vector<uint16_t> depth(size_t(size.x) * size.y, uint16_t(5000 + 500 * index));
  depth[0] = 0;
  depth[1] = 5003;
  depth[2] = 65535;
  writeDepthPng(path, depth.data(), size);
}

// Colour image `index`: every pixel (index, 2 index, 3 index).
inline void writeTinyRgb(const std::string& path, int index, uint2 size = kTinySize) {
  std::vector<uint8_t> rgb(size_t(size.x) * size.y * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = uint8_t((i % 3 + 1) * index);
  writePng(path, rgb.data(), size, 3);
}

inline const char* const kListHeader =
    "# images\n# file: 'tiny.bag'\n# timestamp filename\n";  // data starts at line 4

// Five depth frames at 30 Hz from t = 100; rgb 10 ms later, except rgb 2 which is 50 ms late, so
// depth 2 has no partner. Ground truth at 100 Hz from 99.90 to 100.10 with x = t - 100, so depth 4
// (t = 100.133) has no pose within 20 ms. Images are `size` (the binary's runs need more than 8x6).
inline void writeTinyTum(const TempDir& dir, uint2 size = kTinySize) {
  fs::create_directories(dir.path() / "rgb");
  fs::create_directories(dir.path() / "depth");
  std::string rgbList = kListHeader, depthList = kListHeader;
  std::vector<std::pair<double, std::string>> rgbLines;  // listed in time order, as TUM's are
  for (int i = 0; i < 5; ++i) {
    const double t = 100 + i / 30.0;
    const std::string depthName = "depth/" + std::to_string(i) + ".png",
                      rgbName = "rgb/" + std::to_string(i) + ".png";
    writeTinyDepth(dir / depthName, i, size);
    writeTinyRgb(dir / rgbName, i, size);
    depthList += fmt::format("{:.6f} {}\n", t, depthName);
    rgbLines.emplace_back(t + (i == 2 ? 0.05 : 0.01), rgbName);
  }
  std::sort(rgbLines.begin(), rgbLines.end());
  for (const auto& [t, name] : rgbLines) rgbList += fmt::format("{:.6f} {}\n", t, name);
  std::string truth = "# ground truth\n";
  for (int i = 0; i <= 20; ++i) {
    const double t = 99.9 + i * 0.01;
    truth += fmt::format("{:.4f} {:.4f} 0 0 0 0 0 1\n", t, t - 100);
  }
  writeText(dir / "rgb.txt", rgbList);
  writeText(dir / "depth.txt", depthList + "\n");
  writeText(dir / "groundtruth.txt", truth);
}

inline RgbdFrame rawTestFrame(size_t index, uint2 size) {
  RgbdFrame frame;
  frame.index = index;
  frame.depthSize = frame.rgbSize = size;
  frame.depthMm.resize(size_t(size.x) * size.y);
  frame.rgb.resize(frame.depthMm.size() * 3);
  for (size_t i = 0; i < frame.depthMm.size(); ++i) frame.depthMm[i] = uint16_t(1000 * index + 257 * i);
  for (size_t i = 0; i < frame.rgb.size(); ++i) frame.rgb[i] = uint8_t(index * 50 + i);
  return frame;
}

inline void writeRaw(const std::string& path, size_t frames, uint2 size) {
  std::ofstream out(path, std::ios::binary);
  for (size_t i = 0; i < frames; ++i) appendRawFrame(out, rawTestFrame(i, size));
}

inline std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline std::string shellQuoted(const std::string& s) {
  std::string quoted = "'";
  for (char c : s) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

inline std::vector<std::string> readLines(const std::string& path) {
  std::vector<std::string> lines;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

inline void writeLines(const std::string& path, const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  writeText(path, text);
}

inline uint32_t crc32(const uint8_t* bytes, size_t count) {
  uint32_t crc = 0xffffffffu;
  for (size_t i = 0; i < count; ++i) {
    crc ^= bytes[i];
    for (int bit = 0; bit < 8; ++bit) crc = crc & 1 ? (crc >> 1) ^ 0xedb88320u : crc >> 1;
  }
  return ~crc;
}

inline void putBigEndian32(std::string& bytes, size_t at, uint32_t value) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = char(value >> (24 - 8 * i) & 0xff);
}

// Rewrites a PNG's IHDR to claim width x height, with a valid CRC, so that only a check of the
// size (not libpng's CRC check) stops a reader from allocating the claimed image.
inline void claimPngSize(const std::string& path, uint32_t width, uint32_t height) {
  std::string bytes = readText(path);
  ASSERT_GT(bytes.size(), 33u);
  ASSERT_EQ(bytes.substr(12, 4), "IHDR");
  putBigEndian32(bytes, 16, width);
  putBigEndian32(bytes, 20, height);
  putBigEndian32(bytes, 29, crc32(reinterpret_cast<const uint8_t*>(bytes.data()) + 12, 17));
  writeText(path, bytes);
}

struct BinaryOutcome {
  int exitCode = -1;  // -1: killed by a signal (a crash, or the timeout)
  std::string out, err;
};

// Runs the slamperf binary with `args` (shell words, quoted where needed), killed after
// `timeoutS` seconds; stdout and stderr go to files in `dir`.
inline BinaryOutcome runSlamperfBinary(const std::string& args, const TempDir& dir, int timeoutS = 60) {
  const std::string out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string command =
      fmt::format("timeout -s KILL {} {} {} >{} 2>{}", timeoutS, shellQuoted(SLAMPERF_BINARY), args,
                  shellQuoted(out), shellQuoted(err));
  const int status = std::system(command.c_str());
  BinaryOutcome outcome;
  // timeout(1) reports a killed command as 128 + 9.
  outcome.exitCode = WIFEXITED(status) && WEXITSTATUS(status) != 137 ? WEXITSTATUS(status) : -1;
  outcome.out = readText(out);
  outcome.err = readText(err);
  return outcome;
}

}  // namespace slamperf
