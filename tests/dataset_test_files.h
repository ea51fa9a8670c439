// Small datasets that dataset tests write for themselves (a five-frame TUM folder, .raw files, PNGs
// whose headers lie); the folders they live in and the binary runner are run_support.h's.
#pragma once

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common/error.h"
#include "datasets/dataset.h"
#include "image_io.h"
#include "run_support.h"

namespace slamperf {

namespace fs = std::filesystem;
using namespace slamperf::test;  // NOLINT: the temporary folders, files and the binary runner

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

inline void writeLines(const std::string& path, const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  writeText(path, text);
}

// A gzip file of `text` (zlib's own writer, as CARMEN's logs are compressed).
inline void writeGzip(const std::string& path, const std::string& text) {
  gzFile file = gzopen(path.c_str(), "wb");
  ASSERT_NE(file, nullptr) << path;
  ASSERT_EQ(gzwrite(file, text.data(), unsigned(text.size())), int(text.size()));
  ASSERT_EQ(gzclose(file), Z_OK);
}

// A CARMEN FLASER line: the readings, the laser's pose (odometry the same, as in corrected logs),
// the timestamp.
inline std::string flaserLine(const std::vector<std::string>& ranges, double x, double y, double theta, double time) {
  return fmt::format("FLASER {} {} {} {} {} {} {} {} {} host {}", ranges.size(), fmt::join(ranges, " "), x, y, theta,
                     x, y, theta, time, time);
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

}  // namespace slamperf
