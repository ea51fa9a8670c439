#include "trajectory.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <string_view>

#include <fmt/format.h>

#include "common/error.h"
#include "files.h"
#include "input_file.h"

namespace slamperf {
namespace {

constexpr int kFieldCount = 8;
constexpr std::array<const char*, kFieldCount> kFieldNames = {"timestamp", "tx", "ty", "tz",
                                                              "qx",        "qy", "qz", "qw"};
// Quaternions in files are rounded (4 decimals in TUM's ground truth: norm off 1 by ~1e-4), so
// they are normalised; a norm further off than this means the line is not a pose.
constexpr double kQuaternionNormTolerance = 1e-2;

bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits on spaces and tabs; '\r' counts as space so CRLF files read as they are.
std::vector<std::string_view> splitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isSpace(line[i])) ++i;
    size_t start = i;
    while (i < line.size() && !isSpace(line[i])) ++i;
    if (i > start) fields.push_back(line.substr(start, i - start));
  }
  return fields;
}

// Whole-token, locale-independent number parsing (strtod would follow the C locale's decimal
// point and accept trailing garbage unless checked).
std::errc parseNumber(std::string_view token, double& value) {
  std::string_view digits = token;
  // from_chars rejects a leading '+', which some writers emit; "+-1" must still fail.
  if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-') digits.remove_prefix(1);
  const char* end = digits.data() + digits.size();
  auto [ptr, ec] = std::from_chars(digits.data(), end, value);
  if (ec == std::errc() && ptr != end) return std::errc::invalid_argument;
  return ec;
}

StampedPose parsePoseLine(std::string_view line, const std::string& where) {
  std::vector<std::string_view> fields = splitFields(line);
  if (fields.size() != kFieldCount) {
    throw Error(fmt::format("{}: expected 8 numbers (timestamp tx ty tz qx qy qz qw), found {}", where,
                            fields.size()));
  }
  std::array<double, kFieldCount> values{};
  for (int i = 0; i < kFieldCount; ++i) {
    std::errc ec = parseNumber(fields[i], values[i]);
    if (ec == std::errc::result_out_of_range) {
      throw Error(
          fmt::format("{}: {} '{}' is out of the range of a double", where, kFieldNames[i], fields[i]));
    }
    if (ec != std::errc()) {
      throw Error(fmt::format("{}: {} '{}' is not a number", where, kFieldNames[i], fields[i]));
    }
    if (!std::isfinite(values[i])) {
      throw Error(fmt::format("{}: {} '{}' is not finite", where, kFieldNames[i], fields[i]));
    }
  }
  Eigen::Quaterniond rotation(values[7], values[4], values[5], values[6]);  // (w, x, y, z)
  double norm = rotation.norm();
  if (norm == 0) throw Error(fmt::format("{}: quaternion (qx qy qz qw) is zero", where));
  if (std::abs(norm - 1) > kQuaternionNormTolerance) {
    throw Error(fmt::format("{}: quaternion (qx qy qz qw) has norm {:.6g}, expected 1", where, norm));
  }
  StampedPose pose;
  pose.time = values[0];
  pose.pose.setIdentity();
  pose.pose.linear() = Eigen::Quaterniond(rotation.coeffs() / norm).toRotationMatrix();
  pose.pose.translation() = Eigen::Vector3d(values[1], values[2], values[3]);
  return pose;
}

}  // namespace

Trajectory readTumTrajectory(const std::string& path) {
  const std::string text = readInputFile(path);
  Trajectory trajectory;
  size_t lineNumber = 1;
  for (size_t start = 0; start < text.size(); ++lineNumber) {
    const size_t end = std::min(text.find('\n', start), text.size());
    const std::string_view line(text.data() + start, end - start);
    start = end + 1;
    size_t first = 0;
    while (first < line.size() && isSpace(line[first])) ++first;
    if (first == line.size() || line[first] == '#') continue;
    trajectory.push_back(parsePoseLine(line, fmt::format("{}:{}", path, lineNumber)));
  }
  return trajectory;
}

std::string formatTumPose(const StampedPose& pose) {
  Eigen::Quaterniond q(pose.pose.rotation());
  q.normalize();
  // q and -q are the same rotation; a fixed sign keeps files diffable.
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d t = pose.pose.translation();
  return fmt::format("{:.6f} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g}", pose.time, t.x(), t.y(),
                     t.z(), q.x(), q.y(), q.z(), q.w());
}

void writeTumTrajectory(const std::string& path, const Trajectory& trajectory) {
  std::string text = "# timestamp tx ty tz qx qy qz qw\n";
  for (const StampedPose& pose : trajectory) text += formatTumPose(pose) + '\n';
  writeFileAtomic(path, text);
}

}  // namespace slamperf
