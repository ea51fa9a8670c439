// carmen:<file>[,odometry_noise=F,seed=S]: a CARMEN log (http://carmen.sourceforge.net/
// logger_playback.html) of the "laser" kind, plain text or gzip-compressed (told apart by the gzip
// magic bytes, not by the name), read line by line (twice: once when it opens, to check every line
// and collect the reference trajectory, once as scans are delivered), never whole into memory.
//
// Lines (whitespace-separated fields; blank lines, '#' comments and every other message, ODOM,
// NEFF, SYNC, RAWLASER*, ..., are skipped):
//   FLASER n r1 .. rn x y theta odom_x odom_y odom_theta timestamp host logger_timestamp
//     n readings (metres) over 180 degrees starting at -90 degrees (the laser's right), beam i at
//     -90 deg + i * step with step = 180 deg / n for even n and 180 deg / (n - 1) for odd n, so that
//     180 and 181 readings are 1 degree apart and 360 and 361 half a degree, as GMapping reads
//     these logs (a SICK LMS sweeps 181 beams; some logs drop the last one). x y theta is the
//     laser's pose. Max range: the value of a `PARAM robot_front_laser_max <m>` line before the
//     first scan, else 50 m: SICK scanners write 81.91 or 81.92 m for no hit, the Intel log
//     81.83 m, the ACES log 50 m, and neither has that PARAM.
//   ROBOTLASER1 laser_type start_angle fov angular_res max_range accuracy remission_mode
//     num_readings r... num_remissions rem... laser_x laser_y laser_theta robot_x robot_y
//     robot_theta tv rv forward_safety_dist side_safety_dist turn_axis timestamp host
//     logger_timestamp
//     beam i at start_angle + i * angular_res (radians), max range max_range; the laser's pose.
// A log's scans are the lines of the first of the two kinds it holds (CARMEN writes both for one
// laser; the other kind's lines are skipped), and every scan must have the first one's geometry.
//
// The logs this reads are corrected logs (Radish's *-corrected.log: the poses are those of a SLAM
// system's solution and odometry equals them), so the laser poses are the reference trajectory
// (referenceKind "reference", not ground truth), and odometry is rebuilt from consecutive
// reference poses' increments with the seeded noise of datasets/laser_odometry.h: fraction
// odometry_noise (default 0.05; 0 gives the reference itself), seed (default 1).
//
// Time: a scan's timestamp field. A scan stamped at or before the previous scan's time, by at most
// 1 s, is stamped 1 ms after it, so that times increase and estimated poses pair one to one with
// the reference (the Intel log has four scans up to 0.86 s early; the CSAIL log prints times to
// six significant digits, ten seconds apart, so its times say little); one more than 1 s early is
// an Error (lines out of order, or logs joined).
//
// Errors name the file and line: too few fields, a field that is not a number or not finite, a
// reading count that is not a whole number in [1, 100000] or does not match the line's fields, a
// negative reading, a geometry other than the first scan's, time going backwards, a log without
// scans; the system's reason when the file cannot be opened or read; zlib's for corrupt gzip data.
#include <fmt/format.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string_view>

#include "common/error.h"
#include "datasets/laser.h"
#include "datasets/laser_odometry.h"
#include "datasets/list_file.h"
#include "input_file.h"

namespace slamperf {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDefaultMaxRange = 50;  // m
constexpr double kMaxReadings = 100000;
constexpr double kTimeTolerance = 1;                        // s a scan may be stamped before the previous one
constexpr double kRestampStep = 1e-3;                       // s after the previous scan such a scan is stamped
constexpr const char* kValidKeys = "odometry_noise, seed";  // carmenOptionKeys' too

// ---- reading lines, plain or gzip --------------------------------------------------------------

class LogLines {
 public:
  explicit LogLines(const std::string& path) : path_(path) {
    FilePtr file = openInputFile(path);  // the system's reason for a missing or unreadable file
    const int fd = ::dup(::fileno(file.get()));
    if (fd < 0) throw Error(fmt::format("{}: cannot open for reading: {}", path, std::strerror(errno)));
    gz_ = ::gzdopen(fd, "rb");
    if (!gz_) {
      ::close(fd);
      throw Error(fmt::format("{}: cannot open for reading: out of memory", path));
    }
    ::gzbuffer(gz_, 1 << 17);
  }
  ~LogLines() {
    if (gz_) ::gzclose(gz_);
  }
  LogLines(const LogLines&) = delete;
  LogLines& operator=(const LogLines&) = delete;

  // The next line without its line end; false at the end of the file.
  bool next(std::string& line) {
    line.clear();
    char chunk[1 << 14];
    bool got = false;
    while (true) {
      if (!::gzgets(gz_, chunk, sizeof chunk)) {
        checkStream();  // before a last line without its line end: it may be cut short by corruption
        break;
      }
      line += chunk;
      got = true;
      if (line.back() == '\n') break;
    }
    if (!got) return false;
    ++number_;
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    return true;
  }

  // Reads on to the end: a corrupt gzip stream (whose garbage may have failed to parse before
  // zlib noticed) throws its own Error here.
  void checkToTheEnd() {
    char chunk[1 << 16];
    while (::gzread(gz_, chunk, sizeof chunk) > 0) {
    }
    checkStream();
  }

  size_t number() const { return number_; }
  bool compressed() const { return ::gzdirect(gz_) == 0; }

 private:
  void checkStream() {
    int code = Z_OK;
    const char* message = ::gzerror(gz_, &code);
    if (code == Z_ERRNO) {
      throw Error(fmt::format("{}: cannot read: {}", path_, std::strerror(errno)));
    }
    if (code != Z_OK && code != Z_STREAM_END) {
      // zlib's message starts with the name it was opened by ("<fd:4>: "), which says nothing here.
      std::string_view reason = message;
      if (const size_t colon = reason.find(": "); reason.rfind("<fd:", 0) == 0 && colon != std::string_view::npos) {
        reason.remove_prefix(colon + 2);
      }
      throw Error(fmt::format("{}: corrupt gzip data{}: {}", path_,
                              number_ ? fmt::format(" after line {}", number_) : "", reason));
    }
  }

  std::string path_;
  gzFile gz_ = nullptr;
  size_t number_ = 0;
};

// ---- parsing scans -----------------------------------------------------------------------------

enum class ScanKind { none, flaser, robotlaser1 };

struct Scan {
  double timestamp = 0;  // as restamped
  Pose2 pose;            // the laser's
};

// The state that reading a log in order carries from line to line; the two passes over a log run
// one each, so they deliver the same scans.
class ScanParser {
 public:
  explicit ScanParser(std::string file) : file_(std::move(file)) {}

  // Whether the line is a scan; if so `scan` (and `ranges`, when given) are filled.
  bool parse(std::string_view line, size_t number, Scan& scan, std::vector<float>* ranges) {
    fields_ = splitFields(line);
    if (fields_.empty()) return false;
    number_ = number;
    const std::string_view type = fields_[0];
    if (type == "PARAM") {
      if (kind_ == ScanKind::none && fields_.size() >= 3 && fields_[1] == "robot_front_laser_max") {
        paramMaxRange_ = value(2, "the parameter's value");
        if (paramMaxRange_ <= 0) fail(fmt::format("robot_front_laser_max {} is not positive", fields_[2]));
        paramLine_ = number;
      }
      return false;
    }
    ScanKind kind = type == "FLASER"        ? ScanKind::flaser
                    : type == "ROBOTLASER1" ? ScanKind::robotlaser1
                                            : ScanKind::none;
    if (kind == ScanKind::none || (kind_ != ScanKind::none && kind != kind_)) return false;
    LaserGeometry geometry;
    size_t first = 0, poseAt = 0, timeAt = 0;  // fields of the first reading, the pose, the timestamp
    if (kind == ScanKind::flaser) {
      atLeast(11);
      geometry.beams = count(1, "n (the number of readings)");
      expectFields(geometry.beams + 11,
                   fmt::format("n = {} readings need n + 11 = {} fields", geometry.beams, geometry.beams + 11));
      const size_t even = geometry.beams % 2 == 0 ? geometry.beams : geometry.beams - 1;
      geometry.angleMin = -kPi / 2;
      geometry.angleStep = kPi / double(even == 0 ? 1 : even);
      geometry.maxRange = paramMaxRange_ ? paramMaxRange_ : kDefaultMaxRange;
      first = 2, poseAt = geometry.beams + 2, timeAt = geometry.beams + 8;
    } else {
      atLeast(24);
      geometry.angleMin = value(2, "start_angle");
      geometry.angleStep = value(4, "angular_res");
      geometry.maxRange = value(5, "max_range");
      geometry.beams = count(8, "num_readings");
      atLeast(geometry.beams + 24);
      const size_t remissions = count(9 + geometry.beams, "num_remissions", true);
      expectFields(
          geometry.beams + remissions + 24,
          fmt::format("num_readings = {} and num_remissions = {} need 24 + {} + {} = {} fields", geometry.beams,
                      remissions, geometry.beams, remissions, geometry.beams + remissions + 24));
      first = 9, poseAt = 10 + geometry.beams + remissions, timeAt = poseAt + 11;
    }
    if (kind_ == ScanKind::none) {
      kind_ = kind, geometry_ = geometry, firstScanLine_ = number;
    } else if (geometry.beams != geometry_.beams || geometry.angleMin != geometry_.angleMin ||
               geometry.angleStep != geometry_.angleStep || geometry.maxRange != geometry_.maxRange) {
      fail(
          fmt::format("{} readings from {:g} rad, {:g} rad apart, max range {:g} m differ from the first scan's "
                      "(line {}: {} readings from {:g} rad, {:g} rad apart, {:g} m): a log holds one laser",
                      geometry.beams, geometry.angleMin, geometry.angleStep, geometry.maxRange, firstScanLine_,
                      geometry_.beams, geometry_.angleMin, geometry_.angleStep, geometry_.maxRange));
    }
    if (ranges) ranges->resize(geometry.beams);
    for (size_t i = 0; i < geometry.beams; ++i) {
      const double r = value(first + i, "a reading");
      if (r < 0) fail(fmt::format("reading {} is negative ({})", i + 1, fields_[first + i]));
      if (ranges) (*ranges)[i] = float(std::min(r, 1e30));  // beyond any max range, and within float's
    }
    scan.pose = {value(poseAt, "x"), value(poseAt + 1, "y"), wrapAngle(value(poseAt + 2, "theta"))};
    stamp(value(timeAt, "timestamp"), fields_[timeAt], scan);
    return true;
  }

  ScanKind kind() const { return kind_; }
  const LaserGeometry& geometry() const { return geometry_; }
  size_t restamped() const { return restamped_; }
  // Where the max range came from, for the description.
  std::string maxRangeSource() const {
    if (kind_ == ScanKind::robotlaser1) return "from the scans";
    return paramLine_ ? fmt::format("PARAM robot_front_laser_max, line {}", paramLine_) : "default";
  }

 private:
  [[noreturn]] void fail(const std::string& reason) const {
    throw Error(fmt::format("{}:{}: {}: {}", file_, number_, fields_[0], reason));
  }

  // A field fit for a one-line message: at most 40 characters, other bytes than printable ASCII as
  // \xNN (a binary file must not garble the terminal).
  static std::string printable(std::string_view token) {
    std::string shown;
    for (size_t i = 0; i < token.size() && i < 40; ++i) {
      const unsigned char c = static_cast<unsigned char>(token[i]);
      shown += c >= 0x20 && c < 0x7f ? std::string(1, char(c)) : fmt::format("\\x{:02x}", c);
    }
    return token.size() > 40 ? shown + "..." : shown;
  }

  void atLeast(size_t n) const {
    if (fields_.size() < n) fail(fmt::format("too few fields ({}; at least {} expected)", fields_.size(), n));
  }

  void expectFields(size_t n, const std::string& rule) const {
    if (fields_.size() != n)
      fail(fmt::format("the count does not match the line: {}, the line has {}", rule, fields_.size()));
  }

  double value(size_t i, const char* what) const {
    const std::string_view token = fields_[i];
    double v = 0;
    const char* end = token.data() + token.size();
    auto [ptr, ec] = std::from_chars(token.data(), end, v);
    if (ptr != end || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
      fail(fmt::format("field {} ({}) '{}' is not a number", i + 1, what, printable(token)));
    }
    if (ec == std::errc::result_out_of_range || !std::isfinite(v)) {
      fail(fmt::format("field {} ({}) '{}' is not finite", i + 1, what, printable(token)));
    }
    return v;
  }

  // A count of readings: a whole number in [1, 100000] ([0, ...] where `zeroAllowed`).
  size_t count(size_t i, const char* what, bool zeroAllowed = false) const {
    const double v = value(i, what);
    if (v != std::floor(v) || v < (zeroAllowed ? 0 : 1) || v > kMaxReadings) {
      fail(fmt::format("field {} ({}) '{}' is not a whole number in [{}, {:g}]", i + 1, what, fields_[i],
                       zeroAllowed ? 0 : 1, kMaxReadings));
    }
    return size_t(v);
  }

  void stamp(double time, std::string_view written, Scan& scan) {
    if (previousLine_ && time < previousTime_ - kTimeTolerance) {
      fail(
          fmt::format("time goes backwards: timestamp {} is {:.3f} s before line {}'s {} (more than {:g} s: lines "
                      "out of order, or logs joined?)",
                      written, previousTime_ - time, previousLine_, previousWritten_, kTimeTolerance));
    }
    scan.timestamp = time;
    if (previousLine_ && time <= previousStamp_) {
      scan.timestamp = previousStamp_ + kRestampStep;
      ++restamped_;
    }
    previousTime_ = time, previousStamp_ = scan.timestamp, previousLine_ = number_;
    previousWritten_ = written;
  }

  std::string file_;
  std::vector<std::string_view> fields_;
  size_t number_ = 0;
  ScanKind kind_ = ScanKind::none;
  LaserGeometry geometry_;
  size_t firstScanLine_ = 0;
  double paramMaxRange_ = 0;
  size_t paramLine_ = 0;
  double previousTime_ = 0, previousStamp_ = 0;
  std::string previousWritten_;
  size_t previousLine_ = 0;
  size_t restamped_ = 0;
};

// ---- options -----------------------------------------------------------------------------------

struct Options {
  std::string file;
  double odometryNoise = 0.05;
  uint32_t seed = 1;
};

Options parseOptions(const std::string& spec) {
  Options options;
  for (const DatasetOption& o : splitTrailingOptions(spec, options.file)) {
    const char* end = o.value.data() + o.value.size();
    if (o.key == "odometry_noise") {
      double v = 0;
      auto [ptr, ec] = std::from_chars(o.value.data(), end, v);
      if (o.value.empty() || ec != std::errc() || ptr != end || !(v >= 0 && v <= 1)) {
        throw Error(fmt::format("carmen:{}: odometry_noise must be a number in [0, 1], got '{}'", spec, o.value));
      }
      options.odometryNoise = v;
    } else if (o.key == "seed") {
      unsigned long long v = 0;
      auto [ptr, ec] = std::from_chars(o.value.data(), end, v);
      if (o.value.empty() || ec != std::errc() || ptr != end || v > 4294967295ull) {
        throw Error(fmt::format("carmen:{}: seed must be a whole number in [0, 4294967295], got '{}'", spec, o.value));
      }
      options.seed = uint32_t(v);
    } else {
      throw Error(fmt::format("carmen:{}: unknown option '{}'; valid keys: {}", spec, o.key, kValidKeys));
    }
  }
  if (options.file.empty()) throw Error(fmt::format("carmen:{}: names no file before its options", spec));
  return options;
}

// ---- the dataset -------------------------------------------------------------------------------

class CarmenDataset : public LaserDataset {
 public:
  explicit CarmenDataset(Options options)
      : options_(std::move(options)), odometry_(options_.odometryNoise, options_.seed) {
    LogLines lines(options_.file);
    ScanParser parser(options_.file);
    std::string line;
    Scan scan;
    try {
      while (lines.next(line)) {
        if (parser.parse(line, lines.number(), scan, nullptr))
          reference_.push_back({scan.timestamp, toIsometry(scan.pose)});
      }
    } catch (const Error&) {
      lines.checkToTheEnd();
      throw;
    }
    if (reference_.empty()) {
      throw Error(fmt::format("{}: no FLASER or ROBOTLASER1 lines in {} lines (not a CARMEN log?)", options_.file,
                              lines.number()));
    }
    geometry_ = parser.geometry();
    compressed_ = lines.compressed();
    description_ = fmt::format(
        "carmen:{} ({}, {} {} scans, {} beams over {:.1f} deg, max range {:g} m ({}); reference: the log's "
        "corrected poses; odometry from them with noise {:g}, seed {}{})",
        options_.file, compressed_ ? "gzip" : "plain", reference_.size(),
        parser.kind() == ScanKind::flaser ? "FLASER" : "ROBOTLASER1", geometry_.beams,
        double(geometry_.beams - 1) * geometry_.angleStep * 180 / kPi, geometry_.maxRange, parser.maxRangeSource(),
        options_.odometryNoise, options_.seed,
        parser.restamped() ? fmt::format("; {} scans restamped after their predecessor", parser.restamped()) : "");
  }

  std::string description() const override { return description_; }
  std::optional<size_t> frameCount() const override { return reference_.size(); }
  const Trajectory& groundTruth() const override { return reference_; }
  const LaserGeometry& geometry() const override { return geometry_; }
  std::string referenceKind() const override { return "reference"; }

  bool next(LaserFrame& frame) override {
    if (!lines_) {
      lines_ = std::make_unique<LogLines>(options_.file);
      parser_ = std::make_unique<ScanParser>(options_.file);
    }
    Scan scan;
    while (lines_->next(line_)) {
      if (!parser_->parse(line_, lines_->number(), scan, &frame.ranges)) continue;
      frame.index = index_++;
      frame.timestamp = scan.timestamp;
      frame.reference = scan.pose;
      frame.odometry = odometry_.next(scan.pose);
      return true;
    }
    return false;
  }

 private:
  Options options_;
  Trajectory reference_;
  LaserGeometry geometry_;
  bool compressed_ = false;
  std::string description_;
  std::unique_ptr<LogLines> lines_;
  std::unique_ptr<ScanParser> parser_;
  std::string line_;
  DriftingOdometry odometry_;
  size_t index_ = 0;
};

}  // namespace

std::vector<std::string> carmenOptionKeys() { return {"odometry_noise", "seed"}; }

std::unique_ptr<LaserDataset> openCarmenDataset(const std::string& fileAndOptions) {
  return std::make_unique<CarmenDataset>(parseOptions(fileAndOptions));
}

}  // namespace slamperf
