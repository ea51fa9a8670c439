// What tests of the slamperf program share: a temporary folder, small file helpers, running the
// real binary (SLAMPERF_BINARY, or a peer program on the harness) and checking that bad input ends
// as one line on stderr with exit 2.
#pragma once

#include <stdlib.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "image_io.h"

namespace slamperf::test {

// Text contains part (gmock's HasSubstr, without linking gmock).
inline ::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << part << "' not in: " << text;
}
#define EXPECT_CONTAINS(text, part) EXPECT_TRUE(::slamperf::test::contains(text, part))

// A fresh folder under the system's temporary folder, removed with everything in it. With a
// name, the folder of that name inside it (datasets take the camera from their folder's name).
class TempDir {
 public:
  explicit TempDir(const std::string& name = "") {
    std::string pattern = (std::filesystem::temp_directory_path() / "slamperf_test_XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
    root_ = pattern;
    path_ = name.empty() ? root_ : root_ / name;
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(root_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path root_, path_;
};

inline std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> result;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) result.push_back(line);
  return result;
}

inline std::vector<std::string> split(const std::string& line, char separator) {
  std::vector<std::string> fields;
  std::istringstream in(line);
  for (std::string field; std::getline(in, field, separator);) fields.push_back(field);
  return fields;
}

inline std::vector<std::string> readLines(const std::string& path) { return lines(readText(path)); }

// One shell word: single quotes, with any single quote inside escaped.
inline std::string quoted(const std::string& s) {
  std::string word = "'";
  for (char c : s) word += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return word + "'";
}

struct Outcome {
  int exitCode = -1;  // -1: killed by a signal (a crash, or the timeout)
  std::string out, err;
};

// Runs `binary` (slamperf or a peer program on the harness) with `args` (shell words, already
// quoted where needed), in `cwd` if given, killed after `timeoutS` seconds; stdout and stderr go
// to files in `dir`.
inline Outcome runBinary(const std::string& binary, const std::string& args, const TempDir& dir,
                         const std::string& cwd = "", int timeoutS = 120) {
  const std::string out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string command = (cwd.empty() ? "" : "cd " + quoted(cwd) + " && ") +
                              fmt::format("timeout -s KILL {} ", timeoutS) + quoted(binary) + " " + args + " >" +
                              quoted(out) + " 2>" + quoted(err);
  const int status = std::system(command.c_str());
  Outcome o;
  // timeout(1) reports a killed command as 128 + 9.
  o.exitCode = WIFEXITED(status) && WEXITSTATUS(status) != 137 ? WEXITSTATUS(status) : -1;
  o.out = readText(out);
  o.err = readText(err);
  return o;
}

// runBinary for the slamperf binary (SLAMPERF_BINARY).
inline Outcome runSlamperf(const std::string& args, const TempDir& dir, const std::string& cwd = "",
                           int timeoutS = 120) {
  return runBinary(SLAMPERF_BINARY, args, dir, cwd, timeoutS);
}

// A bad-input run: exit code 2 and exactly one line on stderr, `<program>: error: ...`.
inline void expectUserError(const Outcome& o, const std::string& program = "slamperf") {
  EXPECT_EQ(o.exitCode, 2) << o.err;
  EXPECT_EQ(o.err.rfind(program + ": error: ", 0), 0u) << o.err;
  EXPECT_EQ(lines(o.err).size(), 1u) << o.err;
}

inline std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// A small, fast run: 160x120 synthetic frames, a 64^3 volume.
inline const char* const kSmallRun = "--dataset synthetic:room,width=160,height=120 --param volume.resolution=64";

// A small TUM folder: 64x48 depth of a tilted plane, frames at 30 Hz; returns the folder.
inline std::string writeTumFolder(const TempDir& dir, int frames) {
  const std::string tum = dir / "tum";
  std::filesystem::create_directories(tum + "/depth");
  std::filesystem::create_directories(tum + "/rgb");
  std::ofstream depthList(tum + "/depth.txt"), rgbList(tum + "/rgb.txt");
  depthList << "# depth maps\n# file: 'test'\n# timestamp filename\n";
  rgbList << "# color images\n# file: 'test'\n# timestamp filename\n";
  const uint2 size = {64, 48};
  std::vector<uint16_t> depth(size.x * size.y);
  std::vector<uint8_t> rgb(size.x * size.y * 3, 128);
  for (int f = 0; f < frames; ++f) {
    for (unsigned y = 0; y < size.y; ++y)
      for (unsigned x = 0; x < size.x; ++x)
        depth[y * size.x + x] = uint16_t(5000 + 20 * x + 10 * y);  // 1 m + tilt
    const std::string t = fmt::format("{:.6f}", 1000 + f / 30.0);
    writeDepthPng(fmt::format("{}/depth/{}.png", tum, t), depth.data(), size);
    writePng(fmt::format("{}/rgb/{}.png", tum, t), rgb.data(), size, 3);
    depthList << t << " depth/" << t << ".png\n";
    rgbList << t << " rgb/" << t << ".png\n";
  }
  return tum;
}

// The camera of writeTumFolder's images (and a small volume) as --param arguments.
inline const char* const kTumCamera = " --param camera=52.5,52.5,31.5,23.5 --param volume.resolution=32";

}  // namespace slamperf::test
